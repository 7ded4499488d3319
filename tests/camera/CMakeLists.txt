# tests/camera: the file-backed cameras (folder, video, synthetic), their
# config, pacing and fault injection. Timing tests keep to ~1 s each.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
file(GLOB GONIO_CAMERA_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
# aravis_camera_test talks to Aravis' fake GigE Vision camera: only WITH_ARAVIS,
# added below.
list(FILTER GONIO_CAMERA_TESTS EXCLUDE REGEX "aravis_[a-z]+_test\\.cpp$")
foreach(src ${GONIO_CAMERA_TESTS})
  get_filename_component(n ${src} NAME_WE)
  gonio_add_test(camera_${n} PREFIX camera. SOURCES ${src}
    LIBS gonio::camera gonio::vision opencv_imgcodecs opencv_videoio)
  # the vision tests' scenes (tests/vision/synthetic.h), used read-only
  target_include_directories(camera_${n} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
    ${PROJECT_SOURCE_DIR}/tests/vision)
endforeach()
# Each test process takes a private network namespace where permitted; where
# not, the fake cameras share GVCP port 3956 on the host's loopback, so ctest
# runs these tests one at a time (RESOURCE_LOCK; goniod's Aravis test too).
if(GONIO_HAVE_ARAVIS)
  foreach(n aravis_camera_test aravis_options_test)
    add_executable(camera_${n} ${n}.cpp)
    target_link_libraries(camera_${n} PRIVATE gonio::camera gonio::vision PkgConfig::ARAVIS
      GTest::gtest GTest::gtest_main)
    target_compile_definitions(camera_${n} PRIVATE
      GONIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" GONIO_BINARY_DIR="${PROJECT_BINARY_DIR}")
    target_include_directories(camera_${n} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
      ${PROJECT_SOURCE_DIR}/tests/vision ${PROJECT_SOURCE_DIR}/tests/tools)
    gtest_discover_tests(camera_${n} DISCOVERY_TIMEOUT 60 TEST_PREFIX camera.
      PROPERTIES SKIP_RETURN_CODE 77 RESOURCE_LOCK aravis_gvcp_port)
  endforeach()
endif()
