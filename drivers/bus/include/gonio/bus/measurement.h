// What the measure loop hands to every publisher (CAN, Modbus, logs): one
// axis' latest answer with its timestamps. Plain data, no vision types, so
// drivers/bus knows nothing of cameras or vision (ARCHITECTURE.md).
#pragma once

#include <cstdint>
#include <limits>
#include <string>

namespace gonio::bus {

// Status bits, the same on every bus (config/gonio.dbc, config/modbus-map.md).
// kOk is set only when angle_deg is a valid, fresh measurement; no bus
// publishes it together with a fault bit (kStatusFaultBits).
enum StatusBit : std::uint16_t {
  kStatusOk = 1u << 0,                  // angle valid and fresh
  kStatusNoTarget = 1u << 1,            // no board / too few corners in the frame
  kStatusIneligible = 1u << 2,          // view too oblique (Dong sec. 5.B.1)
  kStatusCalibrationMissing = 1u << 3,  // no valid calibration loaded
  kStatusCameraFault = 1u << 4,         // camera stopped, errored or disconnected
  kStatusStale = 1u << 5,               // no fresh measurement within the stale timeout
  kStatusUncertain = 1u << 6,           // sigma, residual or ambiguity gate refused the angle
  kStatusDisabled = 1u << 7,            // measurement disabled by command
  // The calibration no longer fits the images: camera moved, zoomed or rolled
  // since calibration. An alarm goniod raises after a configurable number of
  // consecutive frames whose residuals the calibration cannot explain.
  kStatusCalibrationMismatch = 1u << 8,
  // The axis's stored state (tare, direction, enable) was refused at start-up
  // and goniod had no earlier good copy: no angle until a command or a
  // reload (SIGHUP) sets a state it can trust (a tare of 0 could be wrong).
  kStatusStateRefused = 1u << 9,
};

// Every bit that makes the angle untrustworthy: Ok never goes out with one.
inline constexpr std::uint16_t kStatusFaultBits =
    kStatusNoTarget | kStatusIneligible | kStatusCalibrationMissing | kStatusCameraFault |
    kStatusStale | kStatusUncertain | kStatusDisabled | kStatusCalibrationMismatch |
    kStatusStateRefused;

struct Measurement {
  int axis = 0;                        // index of the axis in the config (0-based)
  std::uint64_t sequence = 0;          // camera frame sequence number
  std::uint32_t counter = 0;           // published-measurement counter (wraps; monotone mod 2^32)
  std::int64_t t_capture_mono_ns = 0;  // CLOCK_MONOTONIC at frame capture
  std::int64_t t_capture_wall_ns = 0;  // CLOCK_REALTIME at frame capture
  std::int64_t t_arrival_mono_ns =
      0;  // CLOCK_MONOTONIC when goniod received the frame from the camera
  std::int64_t t_result_mono_ns = 0;  // CLOCK_MONOTONIC when the result was ready
  bool valid = false;                 // angle_deg meaningful (== status & kStatusOk)
  // rate_deg_s is a known rate (the rate filter has converged: not at start,
  // after a reload or after a jump). Published only together with valid;
  // otherwise the buses send their "rate invalid" value.
  bool rate_valid = false;
  double angle_deg = 0;   // tare and direction applied, (-180, 180]
  double rate_deg_s = 0;  // filtered angular rate (see rate_valid)
  // 1-sigma of rate_deg_s from the rate filter's covariance (noise and the
  // filter's own uncertainty about lag; bench/README.md "Issue 12"); NaN
  // when the rate is not valid.
  double rate_sigma_deg_s = std::numeric_limits<double>::quiet_NaN();
  double sigma_deg = 0;      // 1-sigma of angle_deg
  std::uint16_t points = 0;  // corners used
  std::uint16_t status = 0;  // StatusBit mask
  // Synthetic cameras only: the true (raw, untared) angle of the frame, for
  // the session log and the benchmarks; NaN otherwise. Never put on a bus.
  double truth_angle_deg = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace gonio::bus
