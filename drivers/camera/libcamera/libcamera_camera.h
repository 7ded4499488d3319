// A camera through libcamera (Debian 12: 0.0.3): Raspberry Pi-class CSI
// sensors, and vimc in the tests. One stream (CameraConfig::libcamera.role)
// at the configured pixel format and size, a request per allocated buffer,
// each buffer's dmabuf planes mmap'ed once; libcamera completes requests on
// its own thread, where each frame is converted to grey, put in a queue of
// buffer_frames frames (the oldest dropped when the consumer falls behind),
// and its request queued again. Frame::sequence follows the sensor's sequence
// numbers (a gap is a frame lost in the pipeline, counted as dropped);
// t_device_ns is the sensor timestamp (CLOCK_MONOTONIC). A camera removed, or
// no frame for lost_after_ms, makes next() return kError; later calls reopen
// it at most every reopen_every_ms.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "gonio/camera/camera.h"
#include "gonio/camera/camera_config.h"
#include "gonio/camera/factory.h"

namespace libcamera {
class Camera;
class CameraConfiguration;
class FrameBufferAllocator;
class Request;
class Stream;
}  // namespace libcamera

namespace gonio::camera {

class LibcameraCamera final : public Camera {
 public:
  explicit LibcameraCamera(const CameraConfig& config);
  ~LibcameraCamera() override;
  LibcameraCamera(const LibcameraCamera&) = delete;
  LibcameraCamera& operator=(const LibcameraCamera&) = delete;

  bool start() override;
  void stop() override;
  FrameStatus next(Frame* frame, std::chrono::milliseconds timeout) override;
  std::string error() const override;
  int width() const override { return width_; }
  int height() const override { return height_; }
  CameraStats stats() const override;

  // What became of the requests since start(): every request queued comes
  // back once, completed or (at stop) cancelled; buffer_uses counts the
  // completions of each allocated buffer. For tests and diagnostics.
  struct RequestCounts {
    std::uint64_t queued = 0, completed = 0, cancelled = 0;
    std::vector<std::uint64_t> buffer_uses;
  };
  RequestCounts requestCounts() const;
  // The pixel format streamed (libcamera's name, e.g. BGR888); empty if not started.
  std::string pixelFormat() const { return pixel_format_; }

 private:
  struct Mapping;  // one buffer's mmap'ed planes
  // Connection stages: find and acquire the camera, configure its stream,
  // allocate and map the buffers with a request each, start and queue them.
  bool open(std::string* why);
  bool configure(std::string* why);
  bool allocate(std::string* why);
  bool startStream(std::string* why);
  void close();    // stops (if streaming) and releases everything open() took
  void abandon();  // close() for a camera whose device vanished unannounced
  bool connect(std::string* why);
  void onRequestCompleted(libcamera::Request* request);
  void onDisconnected();
  // A completed request's frame into *frame; false (counted) if it failed.
  bool convert(libcamera::Request* request, Frame* frame);
  void push(Frame&& frame);
  FrameStatus lost(const std::string& why);
  FrameStatus tryReopen(std::chrono::milliseconds timeout);
  void setError(const std::string& e);
  std::string name() const;

  CameraConfig config_;
  std::shared_ptr<libcamera::Camera> camera_;
  std::unique_ptr<libcamera::CameraConfiguration> stream_config_;
  std::unique_ptr<libcamera::FrameBufferAllocator> allocator_;
  std::vector<std::unique_ptr<libcamera::Request>> requests_;
  std::vector<Mapping> maps_;
  libcamera::Stream* stream_ = nullptr;
  bool running_ = false;  // between start() and stop() (reopening included)
  bool acquired_ = false, started_ = false;
  std::string pixel_format_;
  std::uint32_t fourcc_ = 0;
  unsigned stride_ = 0;
  std::atomic<int> width_{0}, height_{0};

  // Shared with libcamera's thread.
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool streaming_ = false;   // requests go back to the camera
  bool connected_ = false;   // false: lost; next() reopens
  bool removed_ = false;     // libcamera said the camera went away
  std::deque<Frame> queue_;  // converted frames waiting for next()
  bool have_sequence_ = false;
  std::uint32_t last_sensor_sequence_ = 0;
  std::uint64_t sequence_ = 0;            // the next frame's, if no gap
  std::int64_t last_frame_mono_ns_ = 0;   // when the last frame arrived
  std::int64_t last_reopen_mono_ns_ = 0;  // next()'s thread only
  RequestCounts counts_;
  std::atomic<std::uint64_t> delivered_{0}, dropped_{0};
  mutable std::mutex error_mu_;
  std::string error_;
};

// The cameras libcamera sees (its id, model, and the modes of the viewfinder
// stream: pixel formats and sizes).
bool listLibcameraCameras(std::vector<CameraInfo>* cameras, std::string* why);

}  // namespace gonio::camera
