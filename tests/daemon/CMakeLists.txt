# goniod end to end: the real process, real peers (cantools, pymodbus, mbpoll).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
foreach(t goniod_config goniod_e2e goniod_buses_faults goniod_tare)
  add_test(NAME daemon_${t} COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py)
  set_tests_properties(daemon_${t} PROPERTIES
    ENVIRONMENT "GONIO_SOURCE_DIR=${PROJECT_SOURCE_DIR};GONIO_BINARY_DIR=${PROJECT_BINARY_DIR}"
    TIMEOUT 120 SKIP_RETURN_CODE 77)
endforeach()
