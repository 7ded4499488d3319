# drivers/: one interface per device class, one folder per backend.
# gonio::bus — what every publisher sees (header only).
add_library(gonio_bus INTERFACE)
add_library(gonio::bus ALIAS gonio_bus)
target_include_directories(gonio_bus INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/bus/include)
target_compile_features(gonio_bus INTERFACE cxx_std_20)

foreach(sub camera bus/can bus/modbus)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
