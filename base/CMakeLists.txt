# gonio::base — header only, below every other library: the clocks (clock.h) and
# the unit constants (units.h). gonio::vision uses only units.h: it reads no clock.
add_library(gonio_base INTERFACE)
add_library(gonio::base ALIAS gonio_base)
target_include_directories(gonio_base INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(gonio_base INTERFACE cxx_std_20)
