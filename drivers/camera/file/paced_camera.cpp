#include "paced_camera.h"

#include <time.h>

#include <cmath>
#include <limits>

namespace gonio::camera {

namespace {

std::int64_t clockNs(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// steady_clock is CLOCK_MONOTONIC in libstdc++: waits and stamps share one clock.
std::chrono::steady_clock::time_point steadyAt(std::int64_t t_mono_ns) {
  return std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t_mono_ns));
}

constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

}  // namespace

std::int64_t monotonicNowNs() { return clockNs(CLOCK_MONOTONIC); }
std::int64_t wallNowNs() { return clockNs(CLOCK_REALTIME); }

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
  start_mono_ns_ = monotonicNowNs();
  start_wall_ns_ = wallNowNs();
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

void PacedCamera::captureLoop() {
  const bool paced = !config_.as_fast_as_possible;
  const double period_ns = paced ? 1e9 / config_.fps : 0.0;
  const FaultInjection& faults = config_.faults;
  const std::int64_t stall_begin =
      faults.stall_at_s ? start_mono_ns_ + std::llround(*faults.stall_at_s * 1e9) : kNever;
  const std::int64_t stall_end =
      faults.stall_at_s ? stall_begin + std::llround(faults.stall_for_s * 1e9) : kNever;
  auto due = [&](std::int64_t k) {
    return start_mono_ns_ +
           static_cast<std::int64_t>(std::llround(static_cast<double>(k) * period_ns));
  };
  // The first frame index due at or after t.
  auto firstAtOrAfter = [&](std::int64_t t) {
    std::int64_t k = static_cast<std::int64_t>(std::ceil((t - start_mono_ns_) / period_ns));
    while (k > 0 && due(k - 1) >= t) --k;  // rounding of the division
    while (due(k) < t) ++k;
    return k;
  };

  std::int64_t k = 0;  // next frame index (paced)
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stopping_) {
    std::int64_t t;
    if (paced) {
      // A frame time less than half a period past is still served (late);
      // the thread is never exactly on time, not even for frame 0.
      const std::int64_t first =
          firstAtOrAfter(monotonicNowNs() - static_cast<std::int64_t>(period_ns / 2));
      if (first > k) {  // making the last frame took longer than a period
        stats_.frames_missed += static_cast<std::uint64_t>(first - k);
        k = first;
      }
      if (due(k) >= stall_begin && due(k) < stall_end) {
        const std::int64_t after = firstAtOrAfter(stall_end);
        stats_.frames_missed += static_cast<std::uint64_t>(after - k);
        k = after;
      }
      t = due(k);
    } else {
      room_or_stop_.wait(lock, [&] {
        return stopping_ || static_cast<int>(buffer_.size()) < config_.buffer_frames;
      });
      if (stopping_) break;
      t = monotonicNowNs();
      if (t >= stall_begin && t < stall_end) {
        if (!waitUntil(lock, stall_end)) break;
        t = monotonicNowNs();
      }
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
    if (paced && !waitUntil(lock, t)) break;
    // Late wake-ups (a loaded machine) can land in a stall: nothing is captured
    // during it. A frame of a past instant is lost; any other waits for the end.
    const std::int64_t now = monotonicNowNs();
    if (now >= stall_begin && now < stall_end) {
      if (shot.capture_mono_ns) {
        ++stats_.frames_missed;
        ++k;
        continue;
      }
      if (!waitUntil(lock, stall_end)) break;
    }

    Entry e;
    e.frame.image = std::move(shot.image);
    e.frame.truth_angle_deg = shot.truth_angle_deg;
    if (shot.capture_mono_ns) {
      e.frame.t_capture_mono_ns = *shot.capture_mono_ns;
      e.frame.t_capture_wall_ns = start_wall_ns_ + (*shot.capture_mono_ns - start_mono_ns_);
    } else {
      e.frame.t_capture_mono_ns = monotonicNowNs();
      e.frame.t_capture_wall_ns = wallNowNs();
    }
    push(lock, std::move(e));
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
