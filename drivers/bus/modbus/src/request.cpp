#include "gonio/bus/modbus/request.h"

namespace gonio::bus::modbus {
namespace {

int u16At(const std::uint8_t* p) { return (p[0] << 8) | p[1]; }

PduCheck fail(int code) {
  PduCheck c;
  c.exception = code;
  return c;
}

// A read of `count` registers from `address`, with the limits of the spec.
int checkRead(int address, int count, int max_count, int nb_registers) {
  if (count < 1 || count > max_count) return kExIllegalValue;
  if (address + count > nb_registers) return kExIllegalAddress;
  return 0;
}

std::vector<std::uint16_t> wordsAt(const std::uint8_t* p, int count) {
  std::vector<std::uint16_t> w(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i)
    w[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>(u16At(p + 2 * i));
  return w;
}

}  // namespace

PduCheck checkPdu(const std::uint8_t* pdu, int pdu_len, int num_axes, WordOrder order) {
  if (pdu_len < 1) return fail(kExIllegalFunction);
  const int nb_registers = num_axes * reg::kStride;
  const int fc = pdu[0];
  PduCheck c;
  switch (fc) {
    case kFcReadHolding:
    case kFcReadInput:
      if (pdu_len != 5) return fail(kExIllegalValue);
      c.exception = checkRead(u16At(pdu + 1), u16At(pdu + 3), 125, nb_registers);
      c.reads = true;
      return c;
    case kFcWriteSingle: {
      if (pdu_len != 5) return fail(kExIllegalValue);
      const std::uint16_t v = static_cast<std::uint16_t>(u16At(pdu + 3));
      c.exception = decodeHoldingWrite(u16At(pdu + 1), &v, 1, num_axes, order, &c.commands);
      return c;
    }
    case kFcWriteMultiple: {
      if (pdu_len < 6) return fail(kExIllegalValue);
      const int count = u16At(pdu + 3), bytes = pdu[5];
      if (count < 1 || count > 123 || bytes != 2 * count || pdu_len != 6 + bytes)
        return fail(kExIllegalValue);
      const auto w = wordsAt(pdu + 6, count);
      c.exception =
          decodeHoldingWrite(u16At(pdu + 1), w.data(), count, num_axes, order, &c.commands);
      return c;
    }
    case kFcWriteRead: {
      if (pdu_len < 10) return fail(kExIllegalValue);
      const int read_count = u16At(pdu + 3), write_count = u16At(pdu + 7), bytes = pdu[9];
      if (write_count < 1 || write_count > 121 || bytes != 2 * write_count || pdu_len != 10 + bytes)
        return fail(kExIllegalValue);
      if (int e = checkRead(u16At(pdu + 1), read_count, 125, nb_registers)) return fail(e);
      const auto w = wordsAt(pdu + 10, write_count);
      c.exception =
          decodeHoldingWrite(u16At(pdu + 5), w.data(), write_count, num_axes, order, &c.commands);
      c.reads = true;
      return c;
    }
    case kFcReportServerId:
      if (pdu_len != 1) return fail(kExIllegalValue);
      return c;
    default:
      return fail(kExIllegalFunction);
  }
}

}  // namespace gonio::bus::modbus
