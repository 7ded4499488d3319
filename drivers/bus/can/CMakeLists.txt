# gonio::can — the CAN encoder (pure), its DBC generator, and two transports:
# candump-format log file and SocketCAN (kernel headers only; no CAN is
# needed at build time or by the code paths the host-side tests use).
add_library(gonio_can STATIC
  src/encoder.cpp
  src/dbc.cpp
  src/candump_log.cpp
  src/socketcan.cpp)
add_library(gonio::can ALIAS gonio_can)
target_include_directories(gonio_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gonio_can PUBLIC gonio::base gonio::bus)
target_compile_features(gonio_can PUBLIC cxx_std_20)

add_executable(gonio-can-dbc tools/can_dbc_main.cpp)
target_link_libraries(gonio-can-dbc PRIVATE gonio::can)
install(TARGETS gonio-can-dbc RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
