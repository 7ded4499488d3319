// A V4L2 capture device (USB/UVC, CSI bridges, vivid, v4l2loopback) through
// the kernel's own ioctls (no libv4l): format negotiation, mmap streaming with
// poll, exposure and gain controls. Frames come out as 8-bit grey (GREY as it
// is, Y10/Y12/Y16 reduced to 8 bit, YUYV's Y plane, MJPEG decoded). Their
// sequence follows the driver's buffer sequence, so a gap in it is a frame the
// driver captured and we lost (counted as dropped, as are buffers the driver
// marks as failed). An unplugged device (ENODEV/EIO, POLLERR) or one that
// sends nothing for lost_after_ms makes next() return kError; later calls
// reopen it (at most every reopen_every_ms), so the same object streams again.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "gonio/camera/camera.h"
#include "gonio/camera/camera_config.h"
#include "gonio/camera/factory.h"

struct v4l2_buffer;

namespace gonio::camera {

class V4l2Camera final : public Camera {
 public:
  explicit V4l2Camera(const CameraConfig& config) : config_(config) {}
  ~V4l2Camera() override { stop(); }
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  bool start() override;
  void stop() override;
  FrameStatus next(Frame* frame, std::chrono::milliseconds timeout) override;
  std::string error() const override { return error_; }
  int width() const override { return width_; }
  int height() const override { return height_; }
  CameraStats stats() const override;

  // What was negotiated with the device: its fourcc ("GREY", "YUYV", ...) and
  // frame rate (0: the device does not say).
  std::string pixelFormat() const { return fourcc_name_; }
  double frameRate() const { return fps_; }
  // Buffer accounting since start(), for the tests: every buffer dequeued is
  // queued back before next() returns. in_driver is what the driver itself
  // reports (VIDIOC_QUERYBUF: queued or done), -1 when not streaming.
  struct Buffers {
    std::uint64_t dequeued = 0, requeued = 0;  // VIDIOC_DQBUF / VIDIOC_QBUF of those
    std::uint64_t failed = 0;                  // dequeued with V4L2_BUF_FLAG_ERROR
    std::uint64_t reopened = 0;                // times the device was reopened
    int pool = 0;                              // buffers the driver granted
    int in_driver = -1;
  };
  Buffers buffers() const;

 private:
  struct Mapping {
    void* start = nullptr;
    std::size_t length = 0;
  };
  // Connection stages: open the node, agree a format, set the frame rate and
  // the controls, map the buffers and start streaming.
  bool open(std::string* why);
  bool negotiateFormat(std::string* why);
  bool setFrameRate(std::string* why);
  bool setControls(std::string* why);
  bool setControl(std::uint32_t id, const char* what, std::int64_t value, std::string* why);
  bool startStream(std::string* why);
  bool queue(std::uint32_t index, std::string* why);
  // Drops the device (it may be gone): unmaps, closes.
  void close();
  // The device is gone or silent: closes it; later next() calls reopen it.
  FrameStatus lost(const std::string& why);
  // Reopens when due (at most every reopen_every_ms), trying again until the
  // deadline; false (having waited until it) if the device is still away.
  bool reopen(std::int64_t deadline_ns);
  // One dequeued buffer: true with *frame filled; false for a failed, late or
  // unconvertible one (counted).
  bool take(const v4l2_buffer& b, Frame* frame);
  bool countSequence(std::uint32_t sequence);
  void stamp(const v4l2_buffer& b, Frame* frame) const;
  bool convert(const Mapping& m, std::size_t bytes, cv::Mat* out, std::string* why) const;
  std::string name() const { return "v4l2 camera " + config_.v4l2.device; }

  CameraConfig config_;
  int fd_ = -1;
  bool started_ = false, streaming_ = false;
  std::vector<Mapping> maps_;
  std::uint32_t fourcc_ = 0;
  std::string fourcc_name_;
  std::uint32_t bytes_per_line_ = 0;
  int width_ = 0, height_ = 0;
  double fps_ = 0;
  std::int64_t last_frame_mono_ns_ = 0, next_reopen_ns_ = 0;
  bool have_sequence_ = false;
  std::uint32_t last_sequence_ = 0;
  std::uint64_t sequence_ = 0, delivered_ = 0, dropped_ = 0;
  Buffers buffers_;
  std::string error_;
};

// The V4L2 capture nodes (/dev/video*) with the formats this backend reads,
// their sizes and frame rates. Nodes that are not video capture devices
// (output, metadata, a v4l2loopback node with no writer) are left out.
bool listV4l2Cameras(std::vector<CameraInfo>* cameras, std::string* why);

}  // namespace gonio::camera
