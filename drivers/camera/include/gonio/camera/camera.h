// One interface for every camera backend (file: folder / video / synthetic;
// later v4l2, libcamera, aravis), chosen by name from the config.
#pragma once

#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

namespace gonio::camera {

struct Frame {
  cv::Mat image;                       // CV_8UC1 (backends convert to grey)
  std::uint64_t sequence = 0;          // increments by one per delivered frame
  std::int64_t t_capture_mono_ns = 0;  // CLOCK_MONOTONIC
  std::int64_t t_capture_wall_ns = 0;  // CLOCK_REALTIME
  // The camera's own timestamp of the exposure (its clock, its epoch), 0 if
  // the backend has none; t_capture_mono_ns is the host's best estimate.
  std::int64_t t_device_ns = 0;
  std::string camera_id;
  // Synthetic sources only: the true angle of the frame (deg), NaN otherwise.
  double truth_angle_deg = std::numeric_limits<double>::quiet_NaN();
};

enum class FrameStatus {
  kOk,       // a new frame
  kTimeout,  // none within the timeout; the source may still deliver later
  kEnd,      // the source has ended (a folder played once, a video's end)
  kError,    // the camera failed; `error()` says why
};

// Counters since start(); a backend that does not keep one reports 0.
struct CameraStats {
  std::uint64_t frames_delivered = 0;  // returned by next() as kOk
  std::uint64_t frames_dropped = 0;    // captured, then lost because the consumer fell behind
  std::uint64_t frames_missed = 0;     // frame times the source could not fill in time
  std::uint64_t files_skipped = 0;     // undecodable files skipped (file backends)
};

class Camera {
 public:
  virtual ~Camera() = default;
  // Opens the device / source. False with error() set if it cannot.
  virtual bool start() = 0;
  virtual void stop() = 0;
  // Blocks until the next frame or the timeout; never longer than timeout.
  virtual FrameStatus next(Frame* frame, std::chrono::milliseconds timeout) = 0;
  virtual std::string error() const = 0;
  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual CameraStats stats() const { return {}; }
};

}  // namespace gonio::camera
