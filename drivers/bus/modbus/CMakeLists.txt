# gonio::modbus — Modbus TCP / RTU server publishing the measurements
# (register map: config/modbus-map.md). libmodbus does the RTU framing and
# builds the responses; the TCP framing and the socket handling are ours so
# that one slow or malformed client never holds up the others.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET GLOBAL libmodbus)
find_package(Threads REQUIRED)

add_library(gonio_modbus STATIC
  src/register_map.cpp
  src/request.cpp
  src/modbus_server.cpp
  src/server_config.cpp)
add_library(gonio::modbus ALIAS gonio_modbus)
target_include_directories(gonio_modbus PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gonio_modbus PUBLIC gonio::base gonio::bus Threads::Threads PRIVATE PkgConfig::LIBMODBUS)
