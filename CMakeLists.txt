cmake_minimum_required(VERSION 3.25)
project(gonio VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

include(GNUInstallDirs)
include(CTest)

option(GONIO_WERROR "Treat warnings as errors" OFF)
option(GONIO_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(GONIO_BUILD_BENCH "Build the benchmarks in bench/" ON)

add_compile_options(-Wall -Wextra -Wpedantic)
# GCC 12's -Wrestrict fires inside libstdc++'s char_traits when std::string
# concatenations are inlined at -O3 (GCC bug 105329, a false positive in a
# system header), on nearly every file that builds a message.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-restrict)
endif()
if(GONIO_WERROR)
  add_compile_options(-Werror)
endif()
if(GONIO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(Ceres 2 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(base)
add_subdirectory(vision)
add_subdirectory(io)
add_subdirectory(cli)
add_subdirectory(drivers)
add_subdirectory(daemon)
add_subdirectory(systemd)

# Installed files and the Debian package (cpack): packaging/CMakeLists.txt.
add_subdirectory(packaging)

if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(GONIO_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
