# Modbus server speed (plain main printing tables); see modbus_bench.cpp.
if(TARGET gonio::modbus)
  add_executable(modbus_bench modbus_bench.cpp)
  target_link_libraries(modbus_bench PRIVATE gonio::modbus)
endif()
