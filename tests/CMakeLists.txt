# One GoogleTest executable per *_test.cpp file; tests that need hardware the
# machine lacks exit 77 (reported as skipped, with the reason on stdout).
include(GoogleTest)

# PREFIX (optional) is put before every discovered test name, so that
# `ctest -R <area>` selects an area's tests (e.g. PREFIX modbus.).
function(gonio_add_test name)
  cmake_parse_arguments(ARG "" "PREFIX" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    GONIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GONIO_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${ARG_PREFIX}"
                       PROPERTIES SKIP_RETURN_CODE 77)
endfunction()

file(GLOB GONIO_VISION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vision/*_test.cpp)
foreach(src ${GONIO_VISION_TESTS})
  get_filename_component(n ${src} NAME_WE)
  gonio_add_test(vision_${n} SOURCES ${src} LIBS gonio::vision opencv_imgcodecs)
  # The *_stages_test.cpp files test a library's internal stages (vision/src/*_stages.h).
  target_include_directories(vision_${n} PRIVATE ${PROJECT_SOURCE_DIR}/vision/src)
endforeach()

file(GLOB GONIO_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*_test.cpp)
# cli/*_aravis_test.cpp run Aravis' fake GigE Vision camera: only WITH_ARAVIS.
if(NOT GONIO_HAVE_ARAVIS)
  list(FILTER GONIO_CLI_TESTS EXCLUDE REGEX "_aravis_test\\.cpp$")
endif()
# cli/*_daemon_test.cpp check the cli against goniod's config reader.
if(NOT TARGET gonio::daemon)
  list(FILTER GONIO_CLI_TESTS EXCLUDE REGEX "_daemon_test\\.cpp$")
endif()
foreach(src ${GONIO_CLI_TESTS})
  get_filename_component(n ${src} NAME_WE)
  gonio_add_test(cli_${n} SOURCES ${src} LIBS gonio::vision gonio::cli opencv_imgcodecs)
  add_dependencies(cli_${n} gonio)
  # the tests of the commands' stages include their private headers (cli/src/*.h)
  target_include_directories(cli_${n} PRIVATE ${PROJECT_SOURCE_DIR}/cli/src)
  if(n MATCHES "_aravis_test$")
    target_link_libraries(cli_${n} PRIVATE PkgConfig::ARAVIS)
  endif()
  if(n MATCHES "_daemon_test$")
    target_link_libraries(cli_${n} PRIVATE gonio::daemon)
  endif()
endforeach()

# The project's own QEMU test VM (tests/vm/README.md) for the tests that need
# kernel drivers (vcan, later V4L2). A plain variable: it shadows the cache
# entry that older build directories hold (a runner outside the repository).
set(GONIO_RUN_IN_VM "${PROJECT_SOURCE_DIR}/tests/vm/run-in-vm.sh")
add_test(NAME vm_runner COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vm/runner_test.sh ${GONIO_RUN_IN_VM})
set_tests_properties(vm_runner PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)

# Driver and daemon tests: each area owns its CMakeLists.txt.
foreach(sub tools camera v4l2 can modbus daemon adversarial libcamera package)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
