#include "gonio/bus/can/encoder.h"

#include <cmath>
#include <sstream>

namespace gonio::bus::can {
namespace {

void putLe(CanFrame& f, int byte, int bytes, std::uint64_t value) {
  for (int i = 0; i < bytes; ++i) f.data[byte + i] = static_cast<std::uint8_t>(value >> (8 * i));
}

std::uint64_t getLe(const CanFrame& f, int byte, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<std::uint64_t>(f.data[byte + i]) << (8 * i);
  return v;
}

CanFrame makeFrame(std::uint32_t id, bool extended) {
  CanFrame f;
  f.id = id;
  f.extended = extended;
  f.dlc = 8;
  return f;
}

}  // namespace

std::int32_t angleToRaw(double angle_deg) {
  if (!std::isfinite(angle_deg)) return kAngleInvalidRaw;
  double a = std::fmod(angle_deg, 360.0);  // (-360, 360)
  double raw = std::round(a / kAngleLsbDeg);
  // Wrap the rounded value so that -180 and 179.99996 both land on +180.
  if (raw > 1800000) raw -= 3600000;
  if (raw <= -1800000) raw += 3600000;
  return static_cast<std::int32_t>(raw);
}

std::int32_t rateToRaw(double rate_deg_s) {
  if (!std::isfinite(rate_deg_s)) return kRateInvalidRaw;
  double raw = std::round(rate_deg_s / kRateLsbDegS);
  if (raw > kRateMaxRaw) return kRateMaxRaw;
  if (raw < -kRateMaxRaw) return -kRateMaxRaw;  // -8388608 is reserved for invalid
  return static_cast<std::int32_t>(raw);
}

std::uint16_t sigmaToRaw(double sigma_deg) {
  if (!std::isfinite(sigma_deg) || sigma_deg < 0) return kSigmaUnknownRaw;
  double raw = std::round(sigma_deg / kSigmaLsbDeg);
  return raw >= kSigmaUnknownRaw ? kSigmaUnknownRaw : static_cast<std::uint16_t>(raw);
}

std::uint16_t rateSigmaToRaw(double sigma_deg_s) {
  if (!std::isfinite(sigma_deg_s) || sigma_deg_s < 0) return kSigmaUnknownRaw;
  double raw = std::round(sigma_deg_s / kRateSigmaLsbDegS);
  return raw >= kSigmaUnknownRaw ? kSigmaUnknownRaw : static_cast<std::uint16_t>(raw);
}

std::string CanEncoderConfig::validate() const {
  std::ostringstream err;
  const std::uint32_t max_id = extended_ids ? kMaxExtendedId : kMaxStandardId;
  const char* width = extended_ids ? "29-bit extended" : "11-bit standard";
  if (axis_count < 1 || axis_count > kMaxAxes) {
    err << "axis_count is " << axis_count << ", must be 1.." << kMaxAxes << "; ";
  }
  if (axis_stride < kMinAxisStride) {
    err << "axis_stride is " << axis_stride << ", must be at least " << kMinAxisStride
        << " (each axis uses ids base+0..3 for data and base+8 for commands); ";
  }
  if (base_id > max_id) {
    err << "base_id 0x" << std::hex << std::uppercase << base_id << " does not fit an " << width
        << " id (max 0x" << max_id << ")" << std::dec << "; ";
  } else if (axis_count >= 1 && axis_count <= kMaxAxes) {
    const std::uint64_t last =
        std::uint64_t{base_id} + std::uint64_t(axis_count - 1) * axis_stride + kCommandOffset;
    if (last > max_id) {
      err << "the ids of " << axis_count << " axes run from 0x" << std::hex << std::uppercase
          << base_id << " to 0x" << last << ", past the largest " << width << " id 0x" << max_id
          << std::dec << " (lower base_id or axis_stride, or set extended_ids); ";
    }
  }
  if (publish_period_ms < 0 || publish_period_ms > 60000) {
    err << "publish_period_ms is " << publish_period_ms
        << ", must be 0 (every measurement) or 1..60000; ";
  }
  std::string s = err.str();
  if (s.size() >= 2) s.resize(s.size() - 2);
  return s;
}

CanFrames CanEncoder::encode(const Measurement& m) const {
  CanFrames out;
  if (m.axis < 0 || m.axis >= config_.axis_count) return out;
  const bool ext = config_.extended_ids;
  const auto counter = static_cast<std::uint8_t>(m.counter & 0xFF);

  std::uint16_t status = m.status;
  const bool ok = (status & kStatusOk) && m.valid && std::isfinite(m.angle_deg) &&
                  (status & kStatusFaultBits) == 0;
  status = ok ? (status | kStatusOk) : (status & ~std::uint16_t{kStatusOk});
  // A rate goes out only with an ok angle and a converged filter: never the
  // filter's placeholder 0 as a measured standstill.
  const bool rate_ok = ok && m.rate_valid;

  CanFrame angle = makeFrame(frameId(m.axis, kAngleOffset), ext);
  putLe(angle, 0, 4, static_cast<std::uint32_t>(angleToRaw(m.angle_deg)));
  putLe(angle, 4, 2, status);
  angle.data[6] = counter;
  angle.data[7] = static_cast<std::uint8_t>(m.points > 255 ? 255 : m.points);
  out.frame[out.count++] = angle;

  if (config_.send_rate_frame) {
    CanFrame rate = makeFrame(frameId(m.axis, kRateOffset), ext);
    const std::int32_t rate_raw = rate_ok ? rateToRaw(m.rate_deg_s) : kRateInvalidRaw;
    putLe(rate, 0, 3, static_cast<std::uint32_t>(rate_raw) & 0xFFFFFF);
    putLe(rate, 3, 2, sigmaToRaw(m.sigma_deg));
    std::int64_t latency_ns = m.t_result_mono_ns - m.t_capture_mono_ns;
    std::int64_t latency_raw = latency_ns <= 0 ? 0 : (latency_ns + 5000) / 10000;
    putLe(rate, 5, 2, static_cast<std::uint16_t>(latency_raw > 0xFFFF ? 0xFFFF : latency_raw));
    rate.data[7] = counter;
    out.frame[out.count++] = rate;
  }
  if (config_.send_time_frame) {
    CanFrame time = makeFrame(frameId(m.axis, kTimeOffset), ext);
    std::uint64_t us = m.t_capture_wall_ns <= 0 ? 0 : std::uint64_t(m.t_capture_wall_ns) / 1000;
    putLe(time, 0, 7, us & ((std::uint64_t{1} << 56) - 1));
    time.data[7] = counter;
    out.frame[out.count++] = time;
  }
  if (config_.send_rate_frame) {  // after TIME: the first three frames keep their order
    CanFrame sig = makeFrame(frameId(m.axis, kRateSigmaOffset), ext);
    const bool known = rate_ok && std::isfinite(m.rate_deg_s);  // exactly when Rate is valid
    putLe(sig, 0, 2, known ? rateSigmaToRaw(m.rate_sigma_deg_s) : kSigmaUnknownRaw);
    sig.data[7] = counter;
    out.frame[out.count++] = sig;
  }
  return out;
}

std::vector<std::uint32_t> CanEncoder::commandIds() const {
  std::vector<std::uint32_t> ids;
  if (!config_.commands_enabled) return ids;
  for (int a = 0; a < config_.axis_count; ++a) ids.push_back(frameId(a, kCommandOffset));
  return ids;
}

std::optional<CanCommand> CanEncoder::decodeCommand(const CanFrame& f) const {
  if (!config_.commands_enabled || f.extended != config_.extended_ids) return std::nullopt;
  if (config_.axis_stride < kMinAxisStride)
    return std::nullopt;  // invalid config: no division by 0
  if (f.id < config_.base_id) return std::nullopt;
  const std::uint32_t rel = f.id - config_.base_id;
  if (rel % config_.axis_stride != kCommandOffset) return std::nullopt;
  const std::uint32_t axis = rel / config_.axis_stride;
  if (axis >= static_cast<std::uint32_t>(config_.axis_count)) return std::nullopt;
  if (f.dlc != 2 && (f.dlc < 6 || f.dlc > 8)) return std::nullopt;
  const std::uint8_t code = f.data[0];
  if (f.data[1] != static_cast<std::uint8_t>(~code)) return std::nullopt;
  if (code < 1 || code > 4) return std::nullopt;
  for (int i = 6; i < f.dlc; ++i)
    if (f.data[i] != 0) return std::nullopt;
  CanCommand cmd;
  cmd.axis = static_cast<int>(axis);
  cmd.code = static_cast<CanCommand::Code>(code);
  if (f.dlc >= 6) {
    const auto raw = static_cast<std::int32_t>(static_cast<std::uint32_t>(getLe(f, 2, 4)));
    if (raw < -1800000 || raw > 1800000) return std::nullopt;
    if (raw != 0 && cmd.code != CanCommand::Code::kTare) return std::nullopt;
    cmd.reference_deg = raw * kAngleLsbDeg;
  }
  return cmd;
}

CanFrame CanEncoder::encodeCommand(const CanCommand& c) const {
  CanFrame f = makeFrame(frameId(c.axis, kCommandOffset), config_.extended_ids);
  f.data[0] = static_cast<std::uint8_t>(c.code);
  f.data[1] = static_cast<std::uint8_t>(~f.data[0]);
  const std::int32_t raw =
      c.code == CanCommand::Code::kTare
          ? static_cast<std::int32_t>(std::round(c.reference_deg / kAngleLsbDeg))
          : 0;
  putLe(f, 2, 4, static_cast<std::uint32_t>(raw));
  return f;
}

}  // namespace gonio::bus::can
