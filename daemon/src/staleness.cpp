#include "gonio/daemon/staleness.h"

namespace gonio::daemon {

bool StalenessTracker::onMeasurement(bool valid, std::int64_t capture_ns) {
  if (!valid) return false;
  last_fresh_ns_ = capture_ns;
  const bool was_stale = stale_;
  stale_ = false;
  return was_stale;
}

StalenessTracker::Verdict StalenessTracker::check(std::int64_t now_ns) {
  if (now_ns - last_fresh_ns_ <= timeout_ns_) return Verdict::kFresh;
  if (!stale_) {
    stale_ = true;
    last_stale_pub_ns_ = now_ns;
    return Verdict::kBecameStale;
  }
  if (now_ns - last_stale_pub_ns_ <= repeat_ns_) return Verdict::kQuiet;
  last_stale_pub_ns_ = now_ns;
  return Verdict::kStillStale;
}

bus::Measurement staleMeasurement(const bus::Measurement& last, int axis, std::int64_t now_ns,
                                  bool camera_streaming, bool has_calibration) {
  bus::Measurement m;
  m.axis = axis;
  m.sequence = last.sequence;
  m.counter = last.counter;
  m.t_capture_mono_ns = last.t_capture_mono_ns;
  m.t_capture_wall_ns = last.t_capture_wall_ns;
  m.t_result_mono_ns = now_ns;
  m.status = bus::kStatusStale | (last.status & ~bus::kStatusOk);
  if (!camera_streaming) m.status |= bus::kStatusCameraFault;
  if (!has_calibration) m.status |= bus::kStatusCalibrationMissing;
  return m;
}

}  // namespace gonio::daemon
