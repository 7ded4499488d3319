#include "gonio/bus/modbus/register_map.h"

#include <algorithm>
#include <bit>
#include <climits>
#include <cmath>
#include <cstring>
#include <limits>

namespace gonio::bus::modbus {

std::string toString(CommandKind kind) {
  switch (kind) {
    case CommandKind::kTare:
      return "tare";
    case CommandKind::kSetTareOffset:
      return "tare_offset";
    case CommandKind::kSetDirection:
      return "direction";
    case CommandKind::kSetEnabled:
      return "enable";
  }
  return "?";
}

void putU32(std::uint16_t* out, std::uint32_t v, WordOrder order) {
  const auto hi = static_cast<std::uint16_t>(v >> 16);
  const auto lo = static_cast<std::uint16_t>(v & 0xFFFFu);
  out[0] = order == WordOrder::kHighFirst ? hi : lo;
  out[1] = order == WordOrder::kHighFirst ? lo : hi;
}

std::uint32_t getU32(const std::uint16_t* in, WordOrder order) {
  const std::uint32_t a = in[0], b = in[1];
  return order == WordOrder::kHighFirst ? (a << 16) | b : (b << 16) | a;
}

void putF32(std::uint16_t* out, float v, WordOrder order) {
  putU32(out, std::bit_cast<std::uint32_t>(v), order);
}

float getF32(const std::uint16_t* in, WordOrder order) {
  return std::bit_cast<float>(getU32(in, order));
}

void putU64(std::uint16_t* out, std::uint64_t v, WordOrder order) {
  for (int i = 0; i < 4; ++i) {
    const auto w = static_cast<std::uint16_t>(v >> (16 * (3 - i)));  // i = 0: high word
    out[order == WordOrder::kHighFirst ? i : 3 - i] = w;
  }
}

std::uint64_t getU64(const std::uint16_t* in, WordOrder order) {
  std::uint64_t v = 0;
  for (int i = 0; i < 4; ++i) v = (v << 16) | in[order == WordOrder::kHighFirst ? i : 3 - i];
  return v;
}

std::uint32_t ageMs(const AxisSnapshot& a, std::int64_t now_mono_ns) {
  if (!a.has_measurement) return kAgeNever;
  std::int64_t t = a.m.t_capture_mono_ns;
  if (t == 0) t = a.m.t_result_mono_ns;
  if (t == 0) t = a.t_update_mono_ns;
  const std::int64_t age_ns = std::max<std::int64_t>(0, now_mono_ns - t);
  const std::int64_t age_ms = age_ns / 1000000;
  return age_ms >= static_cast<std::int64_t>(kAgeNever) ? kAgeNever - 1
                                                        : static_cast<std::uint32_t>(age_ms);
}

void encodeAxisBlock(const AxisSnapshot& a, int axis, std::int64_t now_mono_ns,
                     int stale_timeout_ms, WordOrder order, std::uint16_t* block) {
  std::fill(block, block + reg::kStride, 0);
  const Measurement& m = a.m;
  const std::uint32_t age = ageMs(a, now_mono_ns);
  std::uint16_t status = m.status;
  const bool stale = !a.has_measurement || age > static_cast<std::uint32_t>(stale_timeout_ms) ||
                     (status & kStatusStale) != 0;
  if (stale) status = static_cast<std::uint16_t>((status | kStatusStale) & ~kStatusOk);
  // Never published as ok without the flag the daemon set on a valid angle,
  // nor together with a fault bit (the same rule as on CAN).
  if (!m.valid || (status & kStatusFaultBits) != 0)
    status = static_cast<std::uint16_t>(status & ~kStatusOk);
  const bool ok = (status & kStatusOk) != 0;
  // A PLC reads the flag; a client that ignores it gets NaN, which compares
  // unequal to everything and so never passes for a standstill.
  const bool rate_ok = ok && m.rate_valid && std::isfinite(m.rate_deg_s);

  putF32(block + reg::kAngleF32, static_cast<float>(m.angle_deg), order);
  std::int32_t milli = kNoMilliAngle;
  if (std::isfinite(m.angle_deg)) {
    const double x = std::round(m.angle_deg * 1000.0);
    // INT32_MIN is kept for "no value".
    milli = x >= INT32_MAX         ? INT32_MAX
            : x <= INT32_MIN + 1.0 ? INT32_MIN + 1
                                   : static_cast<std::int32_t>(x);
  }
  putU32(block + reg::kAngleMilliI32, static_cast<std::uint32_t>(milli), order);
  putF32(block + reg::kRateF32,
         rate_ok ? static_cast<float>(m.rate_deg_s) : std::numeric_limits<float>::quiet_NaN(),
         order);
  putF32(block + reg::kSigmaF32, static_cast<float>(m.sigma_deg), order);
  block[reg::kStatus] = status;
  block[reg::kPoints] = m.points;
  putU32(block + reg::kCounterU32, m.counter, order);
  putU64(block + reg::kSequenceU64, m.sequence, order);
  putU32(block + reg::kAgeMsU32, age, order);
  block[reg::kStale] = stale ? 1 : 0;
  block[reg::kValid] = ok ? 1 : 0;
  putU64(block + reg::kCaptureWallUsU64,
         static_cast<std::uint64_t>(std::max<std::int64_t>(0, m.t_capture_wall_ns / 1000)), order);
  block[reg::kAxis] = static_cast<std::uint16_t>(axis);
  block[reg::kStaleTimeoutMs] = static_cast<std::uint16_t>(std::clamp(stale_timeout_ms, 0, 65535));
  block[reg::kCommandsAccepted] = a.commands_accepted;
  block[reg::kRateValid] = rate_ok ? 1 : 0;
  putF32(block + reg::kRateSigmaF32,
         rate_ok ? static_cast<float>(m.rate_sigma_deg_s) : std::numeric_limits<float>::quiet_NaN(),
         order);
  block[reg::kTareCommand] = 0;
  block[reg::kDirection] =
      static_cast<std::uint16_t>(static_cast<std::int16_t>(a.settings.direction));
  putF32(block + reg::kTareOffsetF32, static_cast<float>(a.settings.tare_offset_deg), order);
  block[reg::kEnable] = a.settings.enabled ? 1 : 0;
}

int decodeHoldingWrite(int address, const std::uint16_t* values, int count, int num_axes,
                       WordOrder order, std::vector<ModbusCommand>* out) {
  constexpr int kIllegalAddress = 2, kIllegalValue = 3;
  if (count < 1 || address < 0 || address + count > num_axes * reg::kStride) return kIllegalAddress;
  std::vector<ModbusCommand> cmds;
  for (int i = 0; i < count; ++i) {
    const int axis = (address + i) / reg::kStride;
    const int off = (address + i) % reg::kStride;
    const std::uint16_t v = values[i];
    switch (off) {
      case reg::kTareCommand:
        if (v > 1) return kIllegalValue;
        if (v == 1) cmds.push_back({axis, CommandKind::kTare, 0});
        break;
      case reg::kDirection: {
        const auto d = static_cast<std::int16_t>(v);
        if (d != 1 && d != -1) return kIllegalValue;
        cmds.push_back({axis, CommandKind::kSetDirection, static_cast<double>(d)});
        break;
      }
      case reg::kTareOffsetF32: {
        if (i + 1 >= count) return kIllegalAddress;  // half a float
        const float f = getF32(values + i, order);
        if (!std::isfinite(f) || std::fabs(f) > 360.0f) return kIllegalValue;
        cmds.push_back({axis, CommandKind::kSetTareOffset, static_cast<double>(f)});
        ++i;  // both words consumed
        break;
      }
      case reg::kEnable:
        if (v > 1) return kIllegalValue;
        cmds.push_back({axis, CommandKind::kSetEnabled, static_cast<double>(v)});
        break;
      default:
        return kIllegalAddress;  // read-only mirror, reserved, or the second word of a float alone
    }
  }
  out->insert(out->end(), cmds.begin(), cmds.end());
  return 0;
}

}  // namespace gonio::bus::modbus
