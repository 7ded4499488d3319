// Staleness of one axis: no fresh (valid) measurement within the timeout.
// A stale axis is said so at once and then every `repeat` interval, so no
// bus keeps showing an old angle as ok. Time is passed in (monotonic ns), so
// the tracker runs on any clock (base::monotonicNs() in goniod, a counter in tests).
#pragma once

#include <cstdint>

#include "gonio/bus/measurement.h"

namespace gonio::daemon {

class StalenessTracker {
 public:
  static constexpr std::int64_t kDefaultRepeatNs = 50'000'000;  // 50 ms

  explicit StalenessTracker(std::int64_t timeout_ns, std::int64_t repeat_ns = kDefaultRepeatNs)
      : timeout_ns_(timeout_ns), repeat_ns_(repeat_ns) {}

  // An axis that never measures goes stale `timeout` after this.
  void start(std::int64_t now_ns) { last_fresh_ns_ = now_ns; }

  // A valid measurement captured at `capture_ns` makes the axis fresh.
  // Returns true when that ends a stale spell (worth a log line).
  bool onMeasurement(bool valid, std::int64_t capture_ns);

  enum class Verdict {
    kFresh,        // nothing to say
    kBecameStale,  // just went stale: publish a stale message and log it
    kStillStale,   // stale for a while and `repeat` has passed: publish again
    kQuiet,        // stale, but the last stale message is recent
  };
  Verdict check(std::int64_t now_ns);

  bool stale() const { return stale_; }

 private:
  std::int64_t timeout_ns_, repeat_ns_;
  std::int64_t last_fresh_ns_ = 0;
  std::int64_t last_stale_pub_ns_ = 0;
  bool stale_ = false;
};

// The message that says an axis is stale: the last measurement's identity and
// capture time (so readers see how old it is), no angle, Stale plus the
// faults that explain it.
bus::Measurement staleMeasurement(const bus::Measurement& last, int axis, std::int64_t now_ns,
                                  bool camera_streaming, bool has_calibration);

}  // namespace gonio::daemon
