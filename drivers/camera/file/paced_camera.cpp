#include "paced_camera.h"

#include <cmath>
#include <limits>
#include <utility>

#include "gonio/base/clock.h"

namespace gonio::camera {

namespace {

// steady_clock is CLOCK_MONOTONIC in libstdc++: waits and stamps share one clock.
std::chrono::steady_clock::time_point steadyAt(std::int64_t t_mono_ns) {
  return std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t_mono_ns));
}

constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

}  // namespace

PacedCamera::PacedCamera(const CameraConfig& config) : config_(config) {}

PacedCamera::~PacedCamera() { stop(); }

bool PacedCamera::start() {
  stop();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    buffer_.clear();
    stats_ = {};
    error_.clear();
    stopping_ = false;
    started_ = false;
  }
  std::string why;
  if (!open(&why)) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = why;
    return false;
  }
  start_mono_ns_ = base::monotonicNs();
  start_wall_ns_ = base::realtimeNs();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    running_ = true;
    started_ = true;
  }
  thread_ = std::thread(&PacedCamera::captureLoop, this);
  return true;
}

void PacedCamera::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  frame_ready_.notify_all();
  room_or_stop_.notify_all();
  if (thread_.joinable()) thread_.join();
  bool was_running;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    was_running = running_;
    running_ = false;
  }
  if (was_running) close();
}

void PacedCamera::noteSkippedFile() {
  std::lock_guard<std::mutex> lock(mutex_);
  ++stats_.files_skipped;
}

std::string PacedCamera::error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}

CameraStats PacedCamera::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

bool PacedCamera::waitUntil(std::unique_lock<std::mutex>& lock, std::int64_t t_mono_ns) {
  room_or_stop_.wait_until(lock, steadyAt(t_mono_ns), [&] { return stopping_; });
  return !stopping_;
}

void PacedCamera::push(std::unique_lock<std::mutex>&, Entry entry) {
  if (entry.status == FrameStatus::kOk) {
    while (static_cast<int>(buffer_.size()) >= config_.buffer_frames) {
      buffer_.pop_front();  // paced only: as fast as possible waits for room first
      ++stats_.frames_dropped;
    }
  }
  buffer_.push_back(std::move(entry));
  frame_ready_.notify_one();
}

// When frames are due and when the injected stall (if any) keeps the camera dark.
struct PacedCamera::Schedule {
  bool paced = false;
  double period_ns = 0.0;
  std::int64_t start_ns = 0;
  std::int64_t stall_begin = kNever, stall_end = kNever;

  Schedule(const CameraConfig& config, std::int64_t start_mono_ns)
      : paced(!config.as_fast_as_possible),
        period_ns(paced ? 1e9 / config.fps : 0.0),
        start_ns(start_mono_ns) {
    const FaultInjection& faults = config.faults;
    if (faults.stall_at_s) {
      stall_begin = start_ns + std::llround(*faults.stall_at_s * 1e9);
      stall_end = stall_begin + std::llround(faults.stall_for_s * 1e9);
    }
  }
  std::int64_t due(std::int64_t k) const {
    return start_ns + static_cast<std::int64_t>(std::llround(static_cast<double>(k) * period_ns));
  }
  // The first frame index due at or after t.
  std::int64_t firstAtOrAfter(std::int64_t t) const {
    std::int64_t k = static_cast<std::int64_t>(std::ceil((t - start_ns) / period_ns));
    while (k > 0 && due(k - 1) >= t) --k;  // rounding of the division
    while (due(k) < t) ++k;
    return k;
  }
  bool stalled(std::int64_t t) const { return t >= stall_begin && t < stall_end; }
};

std::int64_t PacedCamera::nextPacedFrame(const Schedule& schedule, std::int64_t k) {
  // A frame time less than half a period past is still served (late);
  // the thread is never exactly on time, not even for frame 0.
  const std::int64_t first = schedule.firstAtOrAfter(
      base::monotonicNs() - static_cast<std::int64_t>(schedule.period_ns / 2));
  if (first > k) {  // making the last frame took longer than a period
    stats_.frames_missed += static_cast<std::uint64_t>(first - k);
    k = first;
  }
  if (schedule.stalled(schedule.due(k))) {
    const std::int64_t after = schedule.firstAtOrAfter(schedule.stall_end);
    stats_.frames_missed += static_cast<std::uint64_t>(after - k);
    k = after;
  }
  return k;
}

bool PacedCamera::waitForRoom(std::unique_lock<std::mutex>& lock, const Schedule& schedule,
                              std::int64_t* t) {
  room_or_stop_.wait(
      lock, [&] { return stopping_ || static_cast<int>(buffer_.size()) < config_.buffer_frames; });
  if (stopping_) return false;
  *t = base::monotonicNs();
  if (schedule.stalled(*t)) {
    if (!waitUntil(lock, schedule.stall_end)) return false;
    *t = base::monotonicNs();
  }
  return true;
}

PacedCamera::Entry PacedCamera::stamped(Shot shot) const {
  Entry e;
  e.frame.image = std::move(shot.image);
  e.frame.truth_angle_deg = shot.truth_angle_deg;
  if (shot.capture_mono_ns) {
    e.frame.t_capture_mono_ns = *shot.capture_mono_ns;
    e.frame.t_capture_wall_ns = start_wall_ns_ + (*shot.capture_mono_ns - start_mono_ns_);
  } else {
    e.frame.t_capture_mono_ns = base::monotonicNs();
    e.frame.t_capture_wall_ns = base::realtimeNs();
  }
  return e;
}

void PacedCamera::captureLoop() {
  const Schedule schedule(config_, start_mono_ns_);
  std::int64_t k = 0;  // next frame index (paced)
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stopping_) {
    std::int64_t t;
    if (schedule.paced) {
      k = nextPacedFrame(schedule, k);
      t = schedule.due(k);
    } else if (!waitForRoom(lock, schedule, &t)) {
      break;
    }

    Shot shot;
    std::string why;
    lock.unlock();
    const Made made = make(t, &shot, &why);
    lock.lock();
    if (stopping_) break;
    if (made != Made::kFrame) {
      Entry marker;
      marker.status = made == Made::kEnd ? FrameStatus::kEnd : FrameStatus::kError;
      marker.error = why;
      push(lock, std::move(marker));
      break;
    }
    if (schedule.paced && !waitUntil(lock, t)) break;
    // Late wake-ups (a loaded machine) can land in a stall: nothing is captured
    // during it. A frame of a past instant is lost; any other waits for the end.
    if (schedule.stalled(base::monotonicNs())) {
      if (shot.capture_mono_ns) {
        ++stats_.frames_missed;
        ++k;
        continue;
      }
      if (!waitUntil(lock, schedule.stall_end)) break;
    }
    push(lock, stamped(std::move(shot)));
    ++k;
  }
}

FrameStatus PacedCamera::next(Frame* frame, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::unique_lock<std::mutex> lock(mutex_);
  if (!running_) {
    if (started_) return FrameStatus::kEnd;
    if (error_.empty()) error_ = "camera " + config_.id + " is not started";  // else start()'s
    return FrameStatus::kError;
  }
  const FaultInjection& faults = config_.faults;
  if (faults.end_after_frames && stats_.frames_delivered >= *faults.end_after_frames) {
    stopping_ = true;  // the capture thread has nothing more to do
    room_or_stop_.notify_all();
    return FrameStatus::kEnd;
  }
  if (faults.error_after_frames && stats_.frames_delivered >= *faults.error_after_frames) {
    stopping_ = true;
    room_or_stop_.notify_all();
    error_ = "camera " + config_.id + ": injected fault: error after " +
             std::to_string(*faults.error_after_frames) + " frames";
    return FrameStatus::kError;
  }
  frame_ready_.wait_until(lock, deadline, [&] { return !buffer_.empty() || stopping_; });
  if (buffer_.empty()) return stopping_ ? FrameStatus::kEnd : FrameStatus::kTimeout;
  Entry& e = buffer_.front();
  if (e.status != FrameStatus::kOk) {  // a marker stays: the source has ended or failed
    if (e.status == FrameStatus::kError) error_ = e.error;
    return e.status;
  }
  *frame = std::move(e.frame);
  buffer_.pop_front();
  frame->sequence = stats_.frames_delivered++;
  frame->camera_id = config_.id;
  room_or_stop_.notify_one();
  return FrameStatus::kOk;
}

}  // namespace gonio::camera
