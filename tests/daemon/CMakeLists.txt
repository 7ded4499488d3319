# goniod end to end: the real process, real peers (cantools, pymodbus, mbpoll).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
foreach(t goniod_config goniod_e2e goniod_buses_faults goniod_tare goniod_two_axes goniod_rate
          goniod_mismatch goniod_reload_cut goniod_sigterm_writes goniod_camera_retry)
  add_test(NAME daemon_${t} COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py)
  set_tests_properties(daemon_${t} PROPERTIES
    ENVIRONMENT "GONIO_SOURCE_DIR=${PROJECT_SOURCE_DIR};GONIO_BINARY_DIR=${PROJECT_BINARY_DIR}"
    TIMEOUT 120 SKIP_RETURN_CODE 77)
endforeach()

# goniod on a real SocketCAN bus in a QEMU VM (Debian kernel, vcan0); skips when the VM cannot run.
add_test(NAME daemon_goniod_socketcan_vm
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_goniod_socketcan_vm.py)
set_tests_properties(daemon_goniod_socketcan_vm PROPERTIES
  ENVIRONMENT "GONIO_SOURCE_DIR=${PROJECT_SOURCE_DIR};GONIO_BINARY_DIR=${PROJECT_BINARY_DIR};GONIO_RUN_IN_VM=${GONIO_RUN_IN_VM}"
  TIMEOUT 300 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

# Unit tests of goniod's parts (state store, session log, staleness, command
# dispatch, config checks): one GoogleTest executable per *_test.cpp file.
if(TARGET gonio::daemon)
  file(GLOB GONIO_DAEMON_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
  foreach(src ${GONIO_DAEMON_TESTS})
    get_filename_component(n ${src} NAME_WE)
    gonio_add_test(daemon_${n} SOURCES ${src} LIBS gonio::daemon PREFIX daemon.)
  endforeach()
endif()

# goniod through Aravis' fake GigE Vision camera (tests/tools/fake_gige_camera), in a private
# network namespace when unshare is permitted; skips when Aravis is not built.
add_test(NAME daemon_goniod_aravis_e2e
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_goniod_aravis_e2e.py)
set_tests_properties(daemon_goniod_aravis_e2e PROPERTIES
  ENVIRONMENT "GONIO_SOURCE_DIR=${PROJECT_SOURCE_DIR};GONIO_BINARY_DIR=${PROJECT_BINARY_DIR};GONIO_HAVE_ARAVIS=${GONIO_HAVE_ARAVIS}"
  TIMEOUT 180 SKIP_RETURN_CODE 77 RESOURCE_LOCK aravis_gvcp_port)
