#include "v4l2_camera.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "gonio/base/clock.h"
#include "jpeg_grey.h"
#include "v4l2_util.h"

namespace gonio::camera {

using v4l2util::fourccName;
using v4l2util::xioctl;

namespace {

constexpr std::int64_t kMsNs = 1000000;

std::uint32_t fourccOf(const std::string& name) {
  for (std::uint32_t f : v4l2util::readableFormats())
    if (fourccName(f) == name) return f;
  return 0;
}

// Bits below the 8 kept when a deeper grey format is reduced to 8 bit
// (little-endian 16-bit words, the value in the low bits); -1: not one.
int greyShift(std::uint32_t f) {
  switch (f) {
    case V4L2_PIX_FMT_Y10:
      return 2;
    case V4L2_PIX_FMT_Y12:
      return 4;
    case V4L2_PIX_FMT_Y16:
      return 8;
    default:
      return -1;
  }
}

bool compressed(std::uint32_t f) { return f == V4L2_PIX_FMT_MJPEG || f == V4L2_PIX_FMT_JPEG; }

int bytesPerPixel(std::uint32_t f) {
  return f == V4L2_PIX_FMT_GREY ? 1 : compressed(f) ? 0 : 2;  // YUYV and Y1x: 2
}

std::string errnoText(const char* what) { return std::string(what) + ": " + std::strerror(errno); }

std::int64_t timevalNs(const timeval& t) {
  return std::int64_t{t.tv_sec} * 1000000000 + std::int64_t{t.tv_usec} * 1000;
}

}  // namespace

CameraStats V4l2Camera::stats() const {
  CameraStats s;
  s.frames_delivered = delivered_;
  s.frames_dropped = dropped_;
  return s;
}

V4l2Camera::Buffers V4l2Camera::buffers() const {
  Buffers b = buffers_;
  b.in_driver = -1;
  if (!streaming_) return b;
  b.in_driver = 0;
  for (std::uint32_t i = 0; i < maps_.size(); ++i) {
    v4l2_buffer q{};
    q.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    q.memory = V4L2_MEMORY_MMAP;
    q.index = i;
    if (xioctl(fd_, VIDIOC_QUERYBUF, &q) == 0 &&
        (q.flags & (V4L2_BUF_FLAG_QUEUED | V4L2_BUF_FLAG_DONE)))
      ++b.in_driver;
  }
  return b;
}

bool V4l2Camera::open(std::string* why) {
  fd_ = ::open(config_.v4l2.device.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    *why = errnoText("cannot open");
    return false;
  }
  v4l2_capability cap{};
  if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) != 0) {
    *why = errnoText("not a V4L2 device (VIDIOC_QUERYCAP)");
    return false;
  }
  const std::uint32_t caps =
      cap.capabilities & V4L2_CAP_DEVICE_CAPS ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
    *why = std::string("'") + reinterpret_cast<const char*>(cap.card) +
           "' is not a streaming video capture device now" +
           (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE ? " (multi-planar capture is not supported)" : "");
    return false;
  }
  return negotiateFormat(why) && setFrameRate(why) && setControls(why) && startStream(why);
}

// The configured format, or the first the device offers of readableFormats(); the
// configured size, or the device's current one. The driver may adjust what we
// ask: anything but what was asked is an error naming both.
bool V4l2Camera::negotiateFormat(std::string* why) {
  const V4l2Config& c = config_.v4l2;
  const std::vector<std::uint32_t> offered = v4l2util::captureFormats(fd_);
  std::uint32_t want = fourccOf(c.pixel_format);
  if (want == 0)
    for (std::uint32_t f : v4l2util::readableFormats())
      if (want == 0 && std::find(offered.begin(), offered.end(), f) != offered.end()) want = f;
  if (want == 0 || std::find(offered.begin(), offered.end(), want) == offered.end()) {
    *why = "offers " +
           (c.pixel_format.empty() ? "none of GREY, Y10, Y12, Y16, YUYV, MJPG"
                                   : "no " + c.pixel_format) +
           " (it offers " + v4l2util::formatList(offered) + ")";
    return false;
  }
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(fd_, VIDIOC_G_FMT, &fmt) != 0) {
    *why = errnoText("VIDIOC_G_FMT");
    return false;
  }
  fmt.fmt.pix.pixelformat = want;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (c.width > 0) {
    fmt.fmt.pix.width = static_cast<std::uint32_t>(c.width);
    fmt.fmt.pix.height = static_cast<std::uint32_t>(c.height);
  }
  const std::uint32_t asked_w = fmt.fmt.pix.width, asked_h = fmt.fmt.pix.height;
  if (xioctl(fd_, VIDIOC_S_FMT, &fmt) != 0) {
    *why = errnoText(("cannot set " + fourccName(want)).c_str());
    return false;
  }
  const v4l2_pix_format& p = fmt.fmt.pix;
  if (p.pixelformat != want || p.width != asked_w || p.height != asked_h) {
    *why = "asked " + fourccName(want) + " " + std::to_string(asked_w) + "x" +
           std::to_string(asked_h) + ", the device gives " + fourccName(p.pixelformat) + " " +
           std::to_string(p.width) + "x" + std::to_string(p.height);
    return false;
  }
  fourcc_ = want;
  fourcc_name_ = fourccName(want);
  width_ = static_cast<int>(p.width);
  height_ = static_cast<int>(p.height);
  bytes_per_line_ = std::max<std::uint32_t>(p.bytesperline, p.width * bytesPerPixel(want));
  return true;
}

// Sets the frame rate when asked (VIDIOC_S_PARM), and reads back the one in use.
bool V4l2Camera::setFrameRate(std::string* why) {
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  const bool readable = xioctl(fd_, VIDIOC_G_PARM, &parm) == 0;
  const double want = config_.v4l2.frame_rate;
  if (want > 0) {
    if (!readable || !(parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
      *why = "cannot set its frame rate (no V4L2_CAP_TIMEPERFRAME)";
      return false;
    }
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator =
        static_cast<std::uint32_t>(std::lround(want * 1000));
    if (xioctl(fd_, VIDIOC_S_PARM, &parm) != 0) {
      *why = errnoText("cannot set the frame rate (VIDIOC_S_PARM)");
      return false;
    }
  }
  const v4l2_fract& t = parm.parm.capture.timeperframe;
  fps_ = readable && t.numerator > 0 ? static_cast<double>(t.denominator) / t.numerator : 0;
  if (want > 0 && std::abs(fps_ - want) > 0.01 * want) {
    *why = "asked " + std::to_string(want) + " fps, the device gives " + std::to_string(fps_);
    return false;
  }
  return true;
}

// One control, checked against the range the device states. A missing
// control is an error: the config asked for something the camera cannot do.
bool V4l2Camera::setControl(std::uint32_t id, const char* what, std::int64_t value,
                            std::string* why) {
  v4l2_queryctrl q{};
  q.id = id;
  if (xioctl(fd_, VIDIOC_QUERYCTRL, &q) != 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED)) {
    *why = std::string("has no ") + what + " control";
    return false;
  }
  if (value < q.minimum || value > q.maximum) {
    *why = std::string(what) + " " + std::to_string(value) + " is outside the device's range " +
           std::to_string(q.minimum) + " to " + std::to_string(q.maximum);
    return false;
  }
  v4l2_control ctrl{};
  ctrl.id = id;
  ctrl.value = static_cast<std::int32_t>(value);
  if (xioctl(fd_, VIDIOC_S_CTRL, &ctrl) != 0) {
    *why = errnoText((std::string("cannot set ") + what).c_str());
    return false;
  }
  return true;
}

// Exposure and gain, with the automatic control (where the device has one)
// turned off first: it would otherwise overrule the value.
bool V4l2Camera::setControls(std::string* why) {
  const V4l2Config& c = config_.v4l2;
  if (c.exposure_us > 0) {
    if (v4l2util::hasControl(fd_, V4L2_CID_EXPOSURE_AUTO) &&
        !setControl(V4L2_CID_EXPOSURE_AUTO, "auto exposure", V4L2_EXPOSURE_MANUAL, why))
      return false;
    const std::int64_t steps = std::max<std::int64_t>(1, std::llround(c.exposure_us / 100));
    if (!setControl(V4L2_CID_EXPOSURE_ABSOLUTE, "exposure (100 us steps)", steps, why))
      return false;
  }
  if (c.gain >= 0) {
    if (v4l2util::hasControl(fd_, V4L2_CID_AUTOGAIN) &&
        !setControl(V4L2_CID_AUTOGAIN, "auto gain", 0, why))
      return false;
    if (!setControl(V4L2_CID_GAIN, "gain", c.gain, why)) return false;
  }
  return true;
}

bool V4l2Camera::queue(std::uint32_t index, std::string* why) {
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  b.index = index;
  if (xioctl(fd_, VIDIOC_QBUF, &b) != 0) {
    *why = errnoText("VIDIOC_QBUF");
    return false;
  }
  return true;
}

bool V4l2Camera::startStream(std::string* why) {
  v4l2_requestbuffers req{};
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  req.count = static_cast<std::uint32_t>(config_.v4l2.buffers);
  if (xioctl(fd_, VIDIOC_REQBUFS, &req) != 0 || req.count < 1) {
    *why = req.count < 1 ? "granted no buffers" : errnoText("cannot have mmap buffers");
    return false;
  }
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(fd_, VIDIOC_QUERYBUF, &b) != 0) {
      *why = errnoText("VIDIOC_QUERYBUF");
      return false;
    }
    Mapping m;
    m.length = b.length;
    m.start = mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
    if (m.start == MAP_FAILED || b.length == 0) {
      *why = b.length == 0 ? "its buffers have no memory" : errnoText("mmap");
      return false;
    }
    maps_.push_back(m);
    if (!queue(i, why)) return false;
  }
  buffers_.pool = static_cast<int>(req.count);
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(fd_, VIDIOC_STREAMON, &type) != 0) {
    *why = errnoText("VIDIOC_STREAMON");
    return false;
  }
  streaming_ = true;
  have_sequence_ = false;  // a reopened device counts anew
  last_frame_mono_ns_ = base::monotonicNs();
  return true;
}

void V4l2Camera::close() {
  if (fd_ >= 0 && streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    xioctl(fd_, VIDIOC_STREAMOFF, &type);  // fails on a vanished device: nothing to do
  }
  for (const Mapping& m : maps_) munmap(m.start, m.length);
  maps_.clear();
  if (fd_ >= 0) ::close(fd_);  // frees the buffers (and lets a disconnected node go)
  fd_ = -1;
  streaming_ = false;
}

bool V4l2Camera::start() {
  if (started_) return true;
  std::string why;
  buffers_ = Buffers{};
  sequence_ = delivered_ = dropped_ = 0;
  if (!open(&why)) {
    close();
    error_ = name() + ": " + why;
    return false;
  }
  started_ = true;
  error_.clear();
  return true;
}

void V4l2Camera::stop() {
  if (!started_) return;
  close();
  started_ = false;
}

FrameStatus V4l2Camera::lost(const std::string& why) {
  close();
  error_ = name() + ": " + why + "; reopening every " +
           std::to_string(config_.v4l2.reopen_every_ms) + " ms";
  next_reopen_ns_ = base::monotonicNs() + config_.v4l2.reopen_every_ms * kMsNs;
  return FrameStatus::kError;
}

bool V4l2Camera::reopen(std::int64_t deadline_ns) {
  for (;;) {
    if (base::monotonicNs() >= next_reopen_ns_) {
      std::string why;
      if (open(&why)) {
        ++buffers_.reopened;
        error_.clear();
        return true;
      }
      close();
      error_ = name() + ": " + why + "; reopening every " +
               std::to_string(config_.v4l2.reopen_every_ms) + " ms";
      next_reopen_ns_ = base::monotonicNs() + config_.v4l2.reopen_every_ms * kMsNs;
    }
    // Until the next attempt or the deadline: a caller looping on kError
    // does not spin.
    const std::int64_t now = base::monotonicNs();
    if (now >= deadline_ns) return false;
    std::this_thread::sleep_for(
        std::chrono::nanoseconds(std::min(next_reopen_ns_, deadline_ns) - now));
  }
}

// V4L2 sequences are 32 bit and wrap; one at or before the last is a frame
// seen already (a driver repeating its newest frame), not a new one.
bool V4l2Camera::countSequence(std::uint32_t seq) {
  std::uint64_t gap = 0;
  if (have_sequence_) {
    const std::uint32_t step = seq - last_sequence_;
    if (step == 0 || step > 0x80000000u) return false;
    gap = step - 1;
  }
  have_sequence_ = true;
  last_sequence_ = seq;
  dropped_ += gap;
  sequence_ += gap + 1;
  return true;
}

// The buffer's time is the host's CLOCK_MONOTONIC when the driver says so,
// but never later than the dequeue: a driver may stamp the end of a frame it
// hands out early (vivid does, by up to a frame period). Without the flag (a
// clock it does not name, e.g. v4l2loopback's) the dequeue time stands in.
// The driver's own stamp is kept as the device time either way.
void V4l2Camera::stamp(const v4l2_buffer& b, Frame* frame) const {
  const std::int64_t device = timevalNs(b.timestamp);
  const std::int64_t wall = base::realtimeNs(), mono = base::monotonicNs();
  const bool monotonic =
      (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  frame->t_device_ns = device;
  frame->t_capture_mono_ns = monotonic && device > 0 ? std::min(device, mono) : mono;
  frame->t_capture_wall_ns = wall - (mono - frame->t_capture_mono_ns);
}

bool V4l2Camera::convert(const Mapping& m, std::size_t bytes, cv::Mat* out,
                         std::string* why) const {
  if (compressed(fourcc_)) {
    return decodeJpegGrey(static_cast<const unsigned char*>(m.start), bytes, width_, height_, out,
                          why);
  }
  const std::size_t need =
      std::size_t{bytes_per_line_} * (height_ - 1) + std::size_t(width_) * bytesPerPixel(fourcc_);
  if (bytes < need) {
    *why = "a buffer of " + std::to_string(bytes) + " bytes (a frame needs " +
           std::to_string(need) + ")";
    return false;
  }
  const int type = fourcc_ == V4L2_PIX_FMT_GREY   ? CV_8UC1
                   : fourcc_ == V4L2_PIX_FMT_YUYV ? CV_8UC2
                                                  : CV_16UC1;
  const cv::Mat raw(height_, width_, type, m.start, bytes_per_line_);
  if (type == CV_8UC1)
    raw.copyTo(*out);
  else if (type == CV_8UC2)
    cv::extractChannel(raw, *out, 0);  // Y0 U Y1 V: channel 0 is every pixel's Y
  else
    raw.convertTo(*out, CV_8U, 1.0 / (1 << greyShift(fourcc_)));
  return true;
}

bool V4l2Camera::take(const v4l2_buffer& b, Frame* frame) {
  if (!countSequence(b.sequence)) return false;
  if (b.flags & V4L2_BUF_FLAG_ERROR) {  // the driver says the data is bad
    ++buffers_.failed;
    ++dropped_;
    return false;
  }
  std::string why;
  const std::size_t bytes = b.bytesused > 0 ? b.bytesused : maps_[b.index].length;
  if (!convert(maps_[b.index], std::min(bytes, maps_[b.index].length), &frame->image, &why)) {
    ++dropped_;
    error_ = name() + ": frame " + std::to_string(sequence_) + " dropped: " + why;
    return false;
  }
  stamp(b, frame);
  frame->sequence = sequence_;
  frame->camera_id = config_.id;
  last_frame_mono_ns_ = base::monotonicNs();
  return true;
}

FrameStatus V4l2Camera::next(Frame* frame, std::chrono::milliseconds timeout) {
  if (!started_) {
    error_ = name() + ": not started";
    return FrameStatus::kError;
  }
  const std::int64_t deadline = base::monotonicNs() + timeout.count() * kMsNs;
  if (!streaming_ && !reopen(deadline)) return FrameStatus::kError;
  for (std::int64_t now = base::monotonicNs(); now < deadline; now = base::monotonicNs()) {
    pollfd p{fd_, POLLIN, 0};
    const int n = poll(&p, 1, static_cast<int>((deadline - now + kMsNs - 1) / kMsNs));
    if (n < 0 && errno != EINTR) return lost(errnoText("poll"));
    if (n <= 0) continue;
    if (p.revents & (POLLERR | POLLHUP | POLLNVAL))
      return lost("the device reports an error (poll)");
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (xioctl(fd_, VIDIOC_DQBUF, &b) != 0) {
      if (errno == EAGAIN) continue;
      return lost(errnoText("VIDIOC_DQBUF"));  // ENODEV: unplugged; EIO: the driver failed
    }
    ++buffers_.dequeued;
    const bool ok = b.index < maps_.size() && take(b, frame);
    std::string why;
    if (!queue(b.index, &why)) return lost(why);
    ++buffers_.requeued;
    if (ok) {
      ++delivered_;
      return FrameStatus::kOk;
    }
  }
  if (base::monotonicNs() - last_frame_mono_ns_ > config_.v4l2.lost_after_ms * kMsNs)
    return lost("no frame for " + std::to_string(config_.v4l2.lost_after_ms) + " ms");
  return FrameStatus::kTimeout;
}

}  // namespace gonio::camera
