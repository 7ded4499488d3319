// One axis at run time: an acquisition thread (Camera::next into a bounded
// drop-oldest queue) and a measure thread (tracker + rate filter), handing
// every Measurement to a callback. Calibration, tare and direction can be
// changed while it runs; the measure thread picks them up at the next frame.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "gonio/bus/measurement.h"
#include "gonio/camera/camera.h"
#include "gonio/daemon/config.h"
#include "gonio/vision/axis_model.h"

namespace gonio::daemon {

enum class CameraState { kStarting, kStreaming, kTimeout, kEnded, kFailed };
const char* cameraStateName(CameraState s);

struct AxisStats {
  std::uint64_t frames = 0;          // delivered by the camera
  std::uint64_t frames_dropped = 0;  // dropped by the queue (measurement slower than the camera)
  std::uint64_t measured = 0;        // processed by the measure thread
  std::uint64_t ok = 0;              // with a valid angle (published as ok)
  std::uint64_t tracked = 0;         // answered by tracking
  std::uint64_t heartbeat = 0;       // measure-loop iterations (watchdog progress)
};

class AxisRunner {
 public:
  using Sink = std::function<void(const bus::Measurement&)>;
  static constexpr size_t kQueueDepth = 2;  // frames between acquisition and measurement

  AxisRunner(int index, AxisConfig config, std::unique_ptr<camera::Camera> camera, Sink sink);
  ~AxisRunner();  // stop()s

  // False (with *why) if the camera did not start; the axis then runs in
  // camera fault and retries the camera every second until it starts.
  bool start(std::string* why);
  void stop();

  // Thread-safe setters (take effect at the next frame).
  void setCalibration(std::shared_ptr<const vision::AxisCalibration> c);
  void setTare(double tare_deg, int direction);  // output = direction * (raw - tare)
  void setEnabled(bool enabled);
  // The last raw (calibration-frame) angle, for "tare here" commands; NaN if none.
  double lastRawAngleDeg() const { return last_raw_deg_.load(); }
  // Tare and direction are set and read as one pair (a command that changes
  // both never meets a frame half-way).
  struct TareSetting {
    double tare_deg = 0;
    int direction = 1;
  };
  TareSetting tare() const {
    std::lock_guard lock(tare_mu_);
    return tare_;
  }
  double tareDeg() const { return tare().tare_deg; }
  int direction() const { return tare().direction; }
  bool enabled() const { return enabled_.load(); }

  CameraState cameraState() const { return camera_state_.load(); }
  std::string cameraError() const;
  AxisStats stats() const;
  const AxisConfig& config() const { return config_; }
  int index() const { return index_; }
  bool hasCalibration() const;

 private:
  struct Arrived {
    camera::Frame frame;
    std::int64_t t_arrival_mono_ns;  // when next() handed it over
  };
  struct MeasureState;
  bool startCamera();  // the retries; false once stopped
  void acquire();
  void measure();
  bool nextFrame(MeasureState* st, Arrived* a);
  void measureFrame(MeasureState* st, const camera::Frame& f, bus::Measurement* m);

  const int index_;
  const AxisConfig config_;
  std::unique_ptr<camera::Camera> camera_;
  Sink sink_;

  std::atomic<bool> stop_{false};
  std::thread acq_thread_, meas_thread_;
  mutable std::mutex mu_;  // guards queue_, calibration_, camera_error_
  std::condition_variable cv_;
  std::deque<Arrived> queue_;
  std::shared_ptr<const vision::AxisCalibration> calibration_;
  std::uint64_t calibration_generation_ = 0;
  std::string camera_error_;

  std::atomic<CameraState> camera_state_{CameraState::kStarting};
  mutable std::mutex tare_mu_;  // guards tare_
  TareSetting tare_;
  std::atomic<bool> enabled_{true};
  std::atomic<double> last_raw_deg_{std::numeric_limits<double>::quiet_NaN()};
  std::atomic<std::uint64_t> frames_{0}, dropped_{0}, measured_{0}, ok_{0}, tracked_{0},
      heartbeat_{0};
};

}  // namespace gonio::daemon
