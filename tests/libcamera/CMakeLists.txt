# LibcameraCamera against libcamera itself (only WITH_LIBCAMERA).
#   libcamera.host  the config and the no-camera error paths, on this machine
#                   (skipped, 77, where libcamera sees a camera);
#   libcamera.vimc  streaming, grey conversion, timestamps, buffer reuse,
#                   restart, refusals and removal, and goniod on a libcamera
#                   axis, against the vimc virtual camera in the project's QEMU
#                   VM (run_in_vm.sh + vm_cases.sh: one boot, 45-90 s under
#                   emulation); skipped when the VM, vimc.ko or libcamera-ipa
#                   is missing.
if(NOT GONIO_HAVE_LIBCAMERA)
  return()
endif()
add_executable(libcamera_camera_test libcamera_camera_test.cpp)
target_link_libraries(libcamera_camera_test PRIVATE gonio::camera gonio::daemon GTest::gtest)
target_include_directories(libcamera_camera_test PRIVATE ${PROJECT_SOURCE_DIR}/drivers/camera)
add_test(NAME libcamera.host
  COMMAND libcamera_camera_test --gtest_filter=LibcameraHost.*:LibcameraConfigTest.*)
set_tests_properties(libcamera.host PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
add_test(NAME libcamera.vimc
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_in_vm.sh ${GONIO_RUN_IN_VM}
    ${CMAKE_CURRENT_SOURCE_DIR}/vm_cases.sh $<TARGET_FILE:libcamera_camera_test>
    $<TARGET_FILE:goniod> ${PROJECT_SOURCE_DIR})
set_tests_properties(libcamera.vimc PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 RUN_SERIAL TRUE)
