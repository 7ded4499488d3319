// ModbusServerConfig::validate(): every value checked, in words.
#include <arpa/inet.h>

#include <algorithm>
#include <iterator>
#include <string>

#include "gonio/bus/modbus/modbus_server.h"

namespace gonio::bus::modbus {
namespace {

constexpr int kBaudRates[] = {1200,  2400,   4800,   9600,   19200, 38400,
                              57600, 115200, 230400, 460800, 921600};

}  // namespace

std::string ModbusServerConfig::validate() const {
  if (transport != "tcp" && transport != "rtu")
    return "modbus transport must be \"tcp\" or \"rtu\", not \"" + transport + "\"";
  if (word_order != "ABCD" && word_order != "CDAB")
    return "modbus word_order must be \"ABCD\" (high word first) or \"CDAB\", not \"" + word_order +
           "\"";
  if (num_axes < 1 || num_axes > 16)
    return "modbus serves 1..16 axes, not " + std::to_string(num_axes);
  if (stale_timeout_ms < 1 || stale_timeout_ms > 60000)
    return "modbus stale_timeout_ms must be in 1..60000 ms";
  if (unit_id < 1 || unit_id > 247)
    return "modbus unit_id must be in 1..247 (0 is broadcast), not " + std::to_string(unit_id);
  if (transport == "tcp") {
    in_addr a{};
    if (inet_pton(AF_INET, tcp_address.c_str(), &a) != 1)
      return "modbus tcp address \"" + tcp_address + "\" is not an IPv4 address like 127.0.0.1";
    if (tcp_port < 0 || tcp_port > 65535)
      return "modbus tcp port must be in 0..65535 (502 is the standard, 0 = any free port)";
    if (max_clients < 1 || max_clients > 256) return "modbus max_clients must be in 1..256";
    if (idle_timeout_ms < 0) return "modbus idle_timeout_ms must be >= 0 (0 = never)";
    if (request_timeout_ms < 10 || request_timeout_ms > 60000)
      return "modbus request_timeout_ms must be in 10..60000 ms";
  } else {
    if (rtu_device.empty()) return "modbus rtu device is empty (e.g. /dev/ttyUSB0)";
    if (std::find(std::begin(kBaudRates), std::end(kBaudRates), rtu_baud) == std::end(kBaudRates))
      return "modbus rtu baud " + std::to_string(rtu_baud) +
             " is not a standard rate (1200 .. 921600, e.g. 9600, 19200, 115200)";
    if (rtu_parity != 'N' && rtu_parity != 'E' && rtu_parity != 'O')
      return std::string("modbus rtu parity must be N, E or O, not ") + rtu_parity;
    if (rtu_data_bits != 8) return "modbus rtu needs 8 data bits (Modbus RTU is 8-bit)";
    if (rtu_stop_bits != 1 && rtu_stop_bits != 2) return "modbus rtu stop bits must be 1 or 2";
  }
  return {};
}

}  // namespace gonio::bus::modbus
