# CAN publisher tests. Host-side tests need no CAN in the kernel; the
# SocketCAN test runs inside a QEMU VM with vcan0 (tests/vm/run-in-vm.sh)
# and is skipped (77) when that VM cannot run.

# `ctest -R can` selects them through the prefix "can." (ctest -R is case-sensitive).
gonio_add_test(can_encoder_test PREFIX can. SOURCES encoder_test.cpp LIBS gonio::can)
gonio_add_test(can_candump_log_test PREFIX can. SOURCES candump_log_test.cpp LIBS gonio::can)
gonio_add_test(can_socketcan_config_test PREFIX can. SOURCES socketcan_config_test.cpp LIBS gonio::can)

add_executable(can_log_helper can_log_helper.cpp)
target_link_libraries(can_log_helper PRIVATE gonio::can)

find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME can_candump_dbc_py
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/candump_dbc_test.py
      $<TARGET_FILE:can_log_helper> ${PROJECT_SOURCE_DIR}/config/gonio.dbc
      $<TARGET_FILE:gonio-can-dbc>)
  set_tests_properties(can_candump_dbc_py PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()

# SocketCAN against a real kernel stack. Run directly it skips (77) where the
# kernel has no CAN or no vcan0 (this host); can_socketcan_vm runs the same
# binary in a QEMU VM with vcan0 (~4 s boot, more under load) and skips when
# the VM cannot run.
add_executable(can_socketcan_test socketcan_test.cpp)
target_link_libraries(can_socketcan_test PRIVATE gonio::can GTest::gtest)
add_test(NAME can_socketcan_host COMMAND can_socketcan_test)
set_tests_properties(can_socketcan_host PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
add_test(NAME can_socketcan_vm
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_in_vm.sh ${GONIO_RUN_IN_VM} $<TARGET_FILE:can_socketcan_test>)
set_tests_properties(can_socketcan_vm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
