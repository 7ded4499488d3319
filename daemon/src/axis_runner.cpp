#include "gonio/daemon/axis_runner.h"

#include <time.h>

#include <cmath>
#include <limits>

#include "gonio/base/clock.h"
#include "gonio/base/units.h"
#include "gonio/vision/frame_measurer.h"
#include "gonio/vision/rate_filter.h"

namespace gonio::daemon {
namespace {

using gonio::base::kDeg;

std::uint16_t statusBits(vision::AngleStatus s) {
  using vision::AngleStatus;
  switch (s) {
    case AngleStatus::kOk:
      return bus::kStatusOk;
    case AngleStatus::kNoTarget:
    case AngleStatus::kTooFewPoints:
      return bus::kStatusNoTarget;
    case AngleStatus::kIneligible:
      return bus::kStatusIneligible;
    case AngleStatus::kAmbiguous:
    case AngleStatus::kResidual:
    case AngleStatus::kUncertain:
    case AngleStatus::kInconsistent:
    case AngleStatus::kCalibrationMismatch:
      return bus::kStatusUncertain;
  }
  return bus::kStatusUncertain;
}

}  // namespace

const char* cameraStateName(CameraState s) {
  switch (s) {
    case CameraState::kStarting:
      return "starting";
    case CameraState::kStreaming:
      return "streaming";
    case CameraState::kTimeout:
      return "no frames";
    case CameraState::kEnded:
      return "ended";
    case CameraState::kFailed:
      return "failed";
  }
  return "?";
}

AxisRunner::AxisRunner(int index, AxisConfig config, std::unique_ptr<camera::Camera> camera,
                       Sink sink)
    : index_(index),
      config_(std::move(config)),
      camera_(std::move(camera)),
      sink_(std::move(sink)) {
  tare_.direction = config_.direction;
}

AxisRunner::~AxisRunner() { stop(); }

// A camera that does not start (absent, unplugged, still booting) leaves the
// axis in camera fault while the acquisition thread retries every second; it
// comes up when the camera appears, without restarting goniod.
bool AxisRunner::start(std::string* why) {
  const bool started = camera_->start();
  if (!started) {
    if (why) *why = camera_->error();
    camera_state_ = CameraState::kFailed;
    std::lock_guard lock(mu_);
    camera_error_ = camera_->error();
  }
  acq_thread_ = std::thread([this, started] {
    if (started || startCamera()) acquire();
  });
  meas_thread_ = std::thread([this] { measure(); });
  return started;
}

bool AxisRunner::startCamera() {
  std::unique_lock lock(mu_);
  while (!cv_.wait_for(lock, std::chrono::seconds(1), [this] { return stop_.load(); })) {
    lock.unlock();
    const bool started = camera_->start();
    lock.lock();
    if (started) return true;
    camera_error_ = camera_->error();
  }
  return false;
}

void AxisRunner::stop() {
  if (stop_.exchange(true)) return;
  cv_.notify_all();
  if (acq_thread_.joinable()) acq_thread_.join();
  if (meas_thread_.joinable()) meas_thread_.join();
  camera_->stop();
}

void AxisRunner::setCalibration(std::shared_ptr<const vision::AxisCalibration> c) {
  std::lock_guard lock(mu_);
  calibration_ = std::move(c);
  ++calibration_generation_;
}

bool AxisRunner::hasCalibration() const {
  std::lock_guard lock(mu_);
  return calibration_ != nullptr;
}

void AxisRunner::setTare(double tare_deg, int direction) {
  std::lock_guard lock(tare_mu_);
  tare_ = {tare_deg, direction >= 0 ? 1 : -1};
}

void AxisRunner::setEnabled(bool e) { enabled_ = e; }

std::string AxisRunner::cameraError() const {
  std::lock_guard lock(mu_);
  return camera_error_;
}

AxisStats AxisRunner::stats() const {
  return {frames_.load(), dropped_.load(), measured_.load(),
          ok_.load(),     tracked_.load(), heartbeat_.load()};
}

void AxisRunner::acquire() {
  const bool backpressure = config_.camera.as_fast_as_possible;
  while (!stop_) {
    if (backpressure) {
      // A source that runs as fast as it can (files, benchmarks) is paced by
      // the measurement: take a frame only when the queue has room, instead
      // of making frames only to drop them.
      std::unique_lock lock(mu_);
      cv_.wait_for(lock, std::chrono::milliseconds(100),
                   [this] { return stop_.load() || queue_.size() < kQueueDepth; });
      if (stop_) return;
      if (queue_.size() >= kQueueDepth) continue;
    }
    camera::Frame f;
    const camera::FrameStatus st = camera_->next(&f, std::chrono::milliseconds(50));
    switch (st) {
      case camera::FrameStatus::kOk: {
        camera_state_ = CameraState::kStreaming;
        ++frames_;
        std::lock_guard lock(mu_);
        if (queue_.size() >= kQueueDepth) {  // the bench wants the newest frame, not a backlog
          queue_.pop_front();
          ++dropped_;
        }
        queue_.push_back({std::move(f), base::monotonicNs()});
        cv_.notify_all();
        break;
      }
      case camera::FrameStatus::kTimeout:
        if (camera_state_ == CameraState::kStreaming) camera_state_ = CameraState::kTimeout;
        break;
      case camera::FrameStatus::kEnd: {
        camera_state_ = CameraState::kEnded;
        {
          std::lock_guard lock(mu_);
          camera_error_ = "the camera source has ended";
        }
        // Nothing more will come; wait for stop without spinning.
        std::unique_lock lock(mu_);
        cv_.wait(lock, [this] { return stop_.load(); });
        return;
      }
      case camera::FrameStatus::kError: {
        camera_state_ = CameraState::kFailed;
        std::unique_lock lock(mu_);
        camera_error_ = camera_->error();
        // Try again in a second (a camera that comes back is used again).
        cv_.wait_for(lock, std::chrono::seconds(1), [this] { return stop_.load(); });
        break;
      }
    }
  }
}

// The measure thread's state: what a calibration change resets.
struct AxisRunner::MeasureState {
  std::unique_ptr<vision::FrameMeasurer> measurer;
  std::shared_ptr<const vision::AxisCalibration> calib;
  std::uint64_t generation = ~std::uint64_t{0};
  vision::RateFilter filter;
  vision::MismatchAlarm alarm;
  std::uint32_t counter = 0;
};

// Waits for the next frame; picks up a new calibration. False: none (yet).
bool AxisRunner::nextFrame(MeasureState* st, Arrived* a) {
  std::unique_lock lock(mu_);
  cv_.wait_for(lock, std::chrono::milliseconds(100), [this] { return stop_ || !queue_.empty(); });
  ++heartbeat_;
  if (stop_ || queue_.empty()) return false;
  *a = std::move(queue_.front());
  queue_.pop_front();
  cv_.notify_all();  // room in the queue (see acquire's backpressure)
  if (calibration_generation_ != st->generation) {
    st->generation = calibration_generation_;
    st->calib = calibration_;
    st->measurer =
        st->calib ? std::make_unique<vision::FrameMeasurer>(*st->calib, config_.measurerOptions())
                  : nullptr;
    st->filter.reset();
    st->alarm.reset();
    last_raw_deg_ = std::numeric_limits<double>::quiet_NaN();  // of the old calibration
  }
  return true;
}

// One frame through the FrameMeasurer, the rate filter and the alarm.
void AxisRunner::measureFrame(MeasureState* st, const camera::Frame& f, bus::Measurement* m) {
  const double t_s = f.t_capture_mono_ns * 1e-9;
  std::optional<double> expected;
  if (st->filter.initialised()) expected = st->filter.angle(t_s);
  const vision::FrameMeasurer::Output out = st->measurer->measure(f.image, expected);
  const vision::AngleResult& r = out.result;
  m->points = static_cast<std::uint16_t>(std::clamp(r.points, 0, 65535));
  m->status = statusBits(r.status);
  st->alarm.update(r.status);
  if (!r.ok()) return;
  st->filter.update(t_s, r.theta_rad, r.sigma_rad);
  if (st->alarm.raised()) {  // a fit, but the alarm stands: no angle yet
    m->status &= ~bus::kStatusOk;
    return;
  }
  const double raw_deg = r.theta_rad / kDeg;
  last_raw_deg_ = raw_deg;  // "tare here" uses only angles that went out valid
  const TareSetting t = tare();
  const int dir = t.direction;
  m->valid = true;
  m->angle_deg = vision::wrapAngle(dir * (raw_deg - t.tare_deg) * kDeg) / kDeg;
  if (m->angle_deg == -180.0) m->angle_deg = 180.0;
  m->rate_valid = m->valid && st->filter.converged();  // not at start, after a reload or a jump
  m->rate_deg_s = m->rate_valid ? dir * st->filter.rate() / kDeg : 0.0;
  if (m->rate_valid) m->rate_sigma_deg_s = st->filter.rateSigma() / kDeg;  // NaN otherwise
  m->sigma_deg = r.sigma_rad / kDeg;
  ++ok_;
  if (out.tracked) ++tracked_;
}

void AxisRunner::measure() {
  MeasureState st;
  st.filter = vision::RateFilter(config_.rate);
  st.alarm = vision::MismatchAlarm(config_.mismatch_alarm_frames);
  while (!stop_) {
    Arrived a;
    if (!nextFrame(&st, &a)) continue;
    const camera::Frame& f = a.frame;
    bus::Measurement m;
    m.axis = index_;
    m.sequence = f.sequence;
    m.counter = ++st.counter;
    m.t_capture_mono_ns = f.t_capture_mono_ns;
    m.t_capture_wall_ns = f.t_capture_wall_ns;
    m.t_arrival_mono_ns = a.t_arrival_mono_ns;
    m.truth_angle_deg = f.truth_angle_deg;
    if (!st.measurer) {
      m.status = bus::kStatusCalibrationMissing;
    } else if (st.calib->camera.width != f.image.cols || st.calib->camera.height != f.image.rows) {
      m.status =
          bus::kStatusCalibrationMissing;  // wrong image size: this calibration does not apply
    } else if (!enabled_) {
      m.status = bus::kStatusDisabled;
    } else {
      measureFrame(&st, f, &m);
    }
    // The alarm rides on every message of the axis while it stands.
    if (st.alarm.raised()) m.status |= bus::kStatusCalibrationMismatch;
    m.t_result_mono_ns = base::monotonicNs();
    ++measured_;
    sink_(m);
  }
}

}  // namespace gonio::daemon
