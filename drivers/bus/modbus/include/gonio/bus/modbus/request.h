// Checks one Modbus request PDU before libmodbus answers it. libmodbus 3.1.6's
// modbus_reply() trusts the frame length its own receiver computed and, on a
// bad quantity or an unknown function, sleeps the response timeout and
// flushes the link: both wrong for a server whose TCP framing is its own and
// whose thread serves every client. So every request is checked here first;
// modbus_reply() only sees requests it answers without an exception.
#pragma once

#include <cstdint>
#include <vector>

#include "gonio/bus/modbus/register_map.h"

namespace gonio::bus::modbus {

// Function codes gonio serves (everything else: exception 1).
inline constexpr int kFcReadHolding = 0x03;
inline constexpr int kFcReadInput = 0x04;
inline constexpr int kFcWriteSingle = 0x06;
inline constexpr int kFcWriteMultiple = 0x10;
inline constexpr int kFcReportServerId = 0x11;
inline constexpr int kFcWriteRead = 0x17;

inline constexpr int kExIllegalFunction = 0x01;
inline constexpr int kExIllegalAddress = 0x02;
inline constexpr int kExIllegalValue = 0x03;
inline constexpr int kExServerBusy = 0x06;

struct PduCheck {
  int exception = 0;                    // 0: answer normally; else the exception code to send
  bool reads = false;                   // the answer needs a fresh register image
  std::vector<ModbusCommand> commands;  // decoded writes (empty unless exception == 0)
};

// pdu: function code and data (no MBAP header / slave address / CRC), pdu_len
// bytes. num_axes * reg::kStride registers exist in both tables.
PduCheck checkPdu(const std::uint8_t* pdu, int pdu_len, int num_axes, WordOrder order);

}  // namespace gonio::bus::modbus
