# gonio::cli — the `gonio` command line (calibrate, measure, simulate, report,
# check, cameras, capture), linked by its tests and the benches; gonio — its
# thin main. gonio::camera gives `cameras` and `capture` the camera backends.
file(GLOB GONIO_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(gonio_cli STATIC ${GONIO_CLI_SOURCES})
add_library(gonio::cli ALIAS gonio_cli)
target_include_directories(gonio_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gonio_cli PUBLIC gonio::io gonio::vision gonio::camera CLI11::CLI11)
target_compile_definitions(gonio_cli PRIVATE GONIO_VERSION="${PROJECT_VERSION}")
add_executable(gonio main.cpp)
target_link_libraries(gonio PRIVATE gonio::cli)
install(TARGETS gonio RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
