// A GigE Vision / USB3 Vision camera through Aravis 0.8: opened by id, serial
// or address, configured from CameraConfig::aravis, streamed into a buffer pool
// of configured depth. Frames come out as 8-bit grey (Mono10/12/16 scaled to
// 8 bit, rounded; Bayer converted); their sequence counts frame ids (gaps
// included), so a gap in sequence is a frame the camera sent and we lost.
// t_capture_wall_ns is CLOCK_REALTIME when the frame's first packet arrived
// (Aravis' system timestamp), t_capture_mono_ns that instant on
// CLOCK_MONOTONIC, t_device_ns the camera's own timestamp (0 if it has none).
// A lost camera (heartbeat lost, or no frame for lost_after_ms) makes next()
// return kError while a worker thread reopens it; next() waits for it (never
// longer than its timeout), so the same object streams again.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "gonio/camera/camera.h"
#include "gonio/camera/camera_config.h"
#include "gonio/camera/factory.h"

typedef struct _ArvCamera ArvCamera;
typedef struct _ArvStream ArvStream;
typedef struct _ArvBuffer ArvBuffer;

namespace gonio::camera {

class AravisCamera final : public Camera {
 public:
  explicit AravisCamera(const CameraConfig& config) : config_(config) {}
  ~AravisCamera() override { stop(); }
  AravisCamera(const AravisCamera&) = delete;
  AravisCamera& operator=(const AravisCamera&) = delete;

  bool start() override;
  void stop() override;
  FrameStatus next(Frame* frame, std::chrono::milliseconds timeout) override;
  std::string error() const override;
  int width() const override { return width_; }
  int height() const override { return height_; }
  CameraStats stats() const override;

 private:
  // Connection stages: open the device, apply the config, start the stream.
  bool open(std::string* why);
  bool configureImage(std::string* why);        // pixel format, region
  bool configureAcquisition(std::string* why);  // trigger, exposure, gain, frame rate
  bool configureTransport(std::string* why);    // GigE packet size
  bool startStream(std::string* why);           // socket buffer, resend, buffer pool
  void triggerIfDue();                          // trigger: software
  // Drops the device without talking to it (it may be gone).
  void close();
  // The camera is gone: closes it and starts the worker that reopens it.
  FrameStatus lost(const std::string& why);
  void reconnect();  // the worker
  bool waitConnected(std::chrono::milliseconds timeout);
  // A buffer that arrived: true with *frame filled; false for a failed or
  // incomplete one (the frame-id gap before the next good one counts it) or a
  // late or unconvertible one.
  bool take(ArvBuffer* buffer, Frame* frame);
  // Counts the gap before frame_id; false if the frame came late (out of order).
  bool countFrameId(std::uint64_t frame_id);
  void setError(const std::string& e);
  std::string name() const;
  static void onControlLost(void* device, void* self);

  CameraConfig config_;
  ArvCamera* camera_ = nullptr;
  ArvStream* stream_ = nullptr;
  bool started_ = false;
  bool trigger_pending_ = false;  // a software trigger not yet answered by a buffer
  // connected_: camera_ and stream_ are the main thread's; otherwise the
  // worker's (it closes the lost camera and reopens it).
  std::thread worker_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool connected_ = false, stopping_ = false;
  std::atomic<bool> control_lost_{false};
  std::atomic<int> width_{0}, height_{0};
  std::int64_t last_frame_mono_ns_ = 0;
  bool have_frame_id_ = false;
  std::uint64_t last_frame_id_ = 0;
  std::uint64_t sequence_ = 0;
  std::atomic<std::uint64_t> delivered_{0}, dropped_{0};
  mutable std::mutex error_mu_;
  std::string error_;
};

// The cameras Aravis' discovery sees (a broadcast on every interface), each
// opened in turn for its modes: one per pixel format, at the sensor size, with
// the frame-rate bounds (a camera another program controls gives none).
bool listAravisCameras(std::vector<CameraInfo>* cameras, std::string* why);

}  // namespace gonio::camera
