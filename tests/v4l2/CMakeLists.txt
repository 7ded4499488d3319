# V4L2 backend tests. v4l2_config_test runs on the host (options, errors
# without a device). v4l2_vm_test needs vivid and v4l2loopback: ctest runs it
# in the project's QEMU VM (run_in_vm.sh, one boot for all its cases, frames
# rendered on the host by v4l2_render_frames) and skips (77) when that VM or
# its v4l2loopback module cannot run.
if(NOT GONIO_HAVE_V4L2)
  return()
endif()
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)

gonio_add_test(v4l2_config_test PREFIX v4l2. SOURCES config_test.cpp
  LIBS gonio::camera gonio::daemon)
target_include_directories(v4l2_config_test PRIVATE ${PROJECT_SOURCE_DIR}/drivers/camera
  ${PROJECT_SOURCE_DIR}/tests/daemon)

gonio_add_test(v4l2_jpeg_grey_test PREFIX v4l2. SOURCES jpeg_grey_test.cpp
  LIBS gonio::camera opencv_imgcodecs opencv_imgproc)
target_include_directories(v4l2_jpeg_grey_test PRIVATE ${PROJECT_SOURCE_DIR}/drivers/camera)

add_executable(v4l2_render_frames render_frames.cpp)
target_link_libraries(v4l2_render_frames PRIVATE gonio::vision opencv_imgcodecs)
target_include_directories(v4l2_render_frames PRIVATE ${PROJECT_SOURCE_DIR}/tests/vision)

add_executable(v4l2_vm_test vm_main.cpp loopback_test.cpp vivid_test.cpp)
target_link_libraries(v4l2_vm_test PRIVATE gonio::camera gonio::vision opencv_imgcodecs
  GTest::gtest Threads::Threads)
target_include_directories(v4l2_vm_test PRIVATE ${PROJECT_SOURCE_DIR}/drivers/camera
  ${PROJECT_SOURCE_DIR}/tests/vision)
add_test(NAME v4l2_vm
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_in_vm.sh ${GONIO_RUN_IN_VM}
    $<TARGET_FILE:v4l2_render_frames> $<TARGET_FILE:v4l2_vm_test>)
set_tests_properties(v4l2_vm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 RUN_SERIAL TRUE)
