// Measurement -> CAN frames, and the command frame back. Pure: no I/O, no
// clocks; both transports (SocketCAN, candump log) write what this produces.
//
// Frame layout (config/gonio.dbc is generated from this code by makeDbc() and
// a test checks the shipped file is identical). All multi-byte signals are
// little-endian (Intel, DBC "@1"); bit n is bit (n % 8) of byte n / 8.
// Ids per axis a: base_id + a * axis_stride + offset.
//
//  offset 0  ANGLE  (DLC 8, every publish)
//    bits  0..31  Angle       int32   0.0001 deg, (-180, 180]; INT32_MIN = invalid (NaN/inf)
//    bits 32..39  status bits Ok, NoTarget, Ineligible, CalibrationMissing, CameraFault,
//                             Stale, Uncertain, Disabled (measurement.h StatusBit 0..7)
//    bit  40      CalibrationMismatch  status bit 8: the calibration no longer fits the
//                             images (camera moved, zoomed or rolled since calibration)
//    bit  41      StateRefused  status bit 9: the stored tare/direction/enable was refused at
//                             start-up and no earlier good copy exists
//    bits 42..47  StatusReserved  status bits 10..15 (reserved, 0)
//    bits 48..55  Counter     uint8   Measurement::counter mod 256 (same in all frames of one
//                                     publish)
//    bits 56..63  Points      uint8   corners used, saturates at 255
//  offset 1  RATE   (DLC 8, optional: send_rate_frame)
//    bits  0..23  Rate        int24   0.001 deg/s, saturates at +-8388.607; -8388608 = invalid:
//                                     not finite, the angle not Ok, or the rate not known
//                                     (Measurement::rate_valid: at start, after a reload
//                                     or a jump, until the rate filter has converged)
//    bits 24..39  Sigma       uint16  0.0001 deg, 65535 = >= 6.5535 deg or unknown
//    bits 40..55  Latency     uint16  0.01 ms, capture -> result ready, saturates at 655.35 ms
//    bits 56..63  Counter     uint8
//  offset 3  RATESIGMA (DLC 8, sent with RATE: send_rate_frame; issue 12)
//    bits  0..15  RateSigma   uint16  0.001 deg/s, 1-sigma of Rate (the rate filter's
//                                     covariance); 65535 = >= 65.535 deg/s or unknown
//                                     (whenever Rate is invalid)
//    bits 16..55  Reserved    0
//    bits 56..63  Counter     uint8
//  offset 2  TIME   (DLC 8, optional: send_time_frame)
//    bits  0..55  CaptureTime uint56  us since the Unix epoch (CLOCK_REALTIME at capture),
//                                     0 = unknown
//    bits 56..63  Counter     uint8
//  offset 8  CMD    (received; DLC 2 or 8; accepted only when commands_enabled)
//    bits  0..7   Code        uint8   1 tare, 2 clear tare, 3 enable, 4 disable
//    bits  8..15  CodeCheck   uint8   bitwise NOT of Code (rejects stray frames)
//    bits 16..47  RefAngle    int32   0.0001 deg, tare only: what the current position
//                                     shall read (DLC 2: 0); bytes 6..7 must be 0
//
// Ok is published only when the measurement says ok, the angle is finite and
// no fault bit (kStatusFaultBits: NoTarget .. Disabled, CalibrationMismatch)
// is set: an old or NaN angle never goes out as ok.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gonio/bus/can/frame.h"
#include "gonio/bus/measurement.h"

namespace gonio::bus::can {

inline constexpr std::uint32_t kAngleOffset = 0;
inline constexpr std::uint32_t kRateOffset = 1;
inline constexpr std::uint32_t kTimeOffset = 2;
inline constexpr std::uint32_t kRateSigmaOffset = 3;
inline constexpr std::uint32_t kCommandOffset = 8;
inline constexpr std::uint32_t kMinAxisStride = kCommandOffset + 1;
inline constexpr int kMaxAxes = 16;

inline constexpr double kAngleLsbDeg = 1e-4;
inline constexpr double kRateLsbDegS = 1e-3;
inline constexpr double kSigmaLsbDeg = 1e-4;
inline constexpr double kLatencyLsbMs = 1e-2;
inline constexpr std::int32_t kAngleInvalidRaw = INT32_MIN;
inline constexpr std::int32_t kRateInvalidRaw = -(1 << 23);
inline constexpr std::int32_t kRateMaxRaw = (1 << 23) - 1;
inline constexpr std::uint16_t kSigmaUnknownRaw = 0xFFFF;
inline constexpr double kRateSigmaLsbDegS = 1e-3;

struct CanEncoderConfig {
  std::uint32_t base_id = 0x120;     // id of axis 0's ANGLE frame
  bool extended_ids = false;         // 29-bit ids instead of 11-bit
  std::uint32_t axis_stride = 0x10;  // id distance between axes (>= 9: ids +0..3 and +8 per axis)
  int axis_count = 1;                // axes published (1..kMaxAxes); ids of all must fit
  // 0: publish on every measurement; else the daemon publishes each axis'
  // latest measurement (stale-flagged when old) on a timer of this period.
  int publish_period_ms = 0;
  bool send_rate_frame = true;   // offsets 1 and 3 (the rate and its sigma)
  bool send_time_frame = true;   // offset 2
  bool commands_enabled = true;  // accept CMD frames (tare, enable/disable)

  // Empty when valid, otherwise what is wrong, in words.
  std::string validate() const;
};

struct CanCommand {
  enum class Code : std::uint8_t { kTare = 1, kClearTare = 2, kEnable = 3, kDisable = 4 };
  int axis = 0;
  Code code = Code::kTare;
  double reference_deg = 0;  // kTare: what the current position shall read
};

class CanEncoder {
 public:
  // `config` must pass validate(); the encoder keeps a copy.
  explicit CanEncoder(const CanEncoderConfig& config) : config_(config) {}
  const CanEncoderConfig& config() const { return config_; }

  // The frames for one measurement (ANGLE, then RATE, TIME and RATESIGMA if
  // enabled).
  // Empty if m.axis is outside [0, axis_count).
  CanFrames encode(const Measurement& m) const;

  // A command addressed to one of our axes, or nullopt for anything else
  // (other ids, wrong id width, bad check byte, unknown code, bad length,
  // non-zero reserved bytes, reference angle outside [-180, 180]).
  std::optional<CanCommand> decodeCommand(const CanFrame& frame) const;
  // The frame a bench would send for `command` (tests, tools).
  CanFrame encodeCommand(const CanCommand& command) const;

  std::uint32_t frameId(int axis, std::uint32_t offset) const {
    return config_.base_id + static_cast<std::uint32_t>(axis) * config_.axis_stride + offset;
  }
  // The command ids of every axis (for the transport's receive filter);
  // empty when commands are disabled.
  std::vector<std::uint32_t> commandIds() const;

 private:
  CanEncoderConfig config_;
};

// Signal-level helpers, exposed for tests and the DBC generator.
std::int32_t angleToRaw(double angle_deg);         // wraps into (-180, 180]; non-finite -> invalid
std::int32_t rateToRaw(double rate_deg_s);         // saturates; non-finite -> invalid
std::uint16_t sigmaToRaw(double sigma_deg);        // saturates; negative or non-finite -> unknown
std::uint16_t rateSigmaToRaw(double sigma_deg_s);  // the same at kRateSigmaLsbDegS

// The DBC text describing every frame of `config` (all axes). config/gonio.dbc
// is makeDbc() of the default config with axis_count = 4.
std::string makeDbc(const CanEncoderConfig& config);

}  // namespace gonio::bus::can
