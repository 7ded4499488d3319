# Modbus server: unit tests of the register map, in-process tests with real
# libmodbus clients and raw sockets, and Python tests with pymodbus, mbpoll
# and an RTU link over a socat pty pair against modbus_test_server.
gonio_add_test(modbus_register_map_test PREFIX modbus. SOURCES register_map_test.cpp LIBS gonio::modbus)
gonio_add_test(modbus_server_test PREFIX modbus. SOURCES server_test.cpp LIBS gonio::modbus PkgConfig::LIBMODBUS)

add_executable(modbus_test_server modbus_test_server.cpp)
target_link_libraries(modbus_test_server PRIVATE gonio::modbus)

find_program(GONIO_PYTHON3 python3)
if(GONIO_PYTHON3)
  foreach(t pymodbus mbpoll rtu)
    add_test(NAME modbus.py_${t}
             COMMAND ${GONIO_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py
                     $<TARGET_FILE:modbus_test_server>)
    set_tests_properties(modbus.py_${t} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
  endforeach()
endif()
