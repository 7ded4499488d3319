#include "libcamera_camera.h"

#include <libcamera/libcamera.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "gonio/base/clock.h"
#include "libcamera_internal.h"

namespace gonio::camera {

namespace lc = libcamera;

namespace {

constexpr std::int64_t kMsNs = 1000000;

std::string errnoText(int negative_errno) { return std::strerror(-negative_errno); }

}  // namespace

// libcamera allows one CameraManager per process: every LibcameraCamera and
// listLibcameraCameras share this one, started on first use and stopped at exit.
lc::CameraManager* libcameraManager(std::string* why) {
  static std::mutex mu;
  static std::unique_ptr<lc::CameraManager> cm;
  std::lock_guard lock(mu);
  if (cm) return cm.get();
  // libcamera logs INFO lines (in colour) to stderr by default: beside
  // gonio's one-line messages only its warnings and errors belong. A user's
  // own LIBCAMERA_LOG_LEVELS wins.
  ::setenv("LIBCAMERA_LOG_LEVELS", "*:WARN", 0);
  auto m = std::make_unique<lc::CameraManager>();
  const int r = m->start();
  if (r < 0) {
    *why = "libcamera's camera manager does not start: " + errnoText(r);
    return nullptr;
  }
  cm = std::move(m);
  return cm.get();
}

namespace {

// How a pixel format's first plane becomes grey: bytes per pixel, and the
// OpenCV conversion (-1: the plane is grey already: R8, or the Y plane of a
// planar / semi-planar YUV format). The byte order of libcamera's (DRM's) RGB
// names is little-endian: BGR888 is R, G, B in memory.
struct GreyConversion {
  int bytes = 0;
  int code = -1;
};

const std::map<std::uint32_t, GreyConversion>& conversions() {
  namespace f = lc::formats;
  static const std::map<std::uint32_t, GreyConversion> kTable = {
      {f::R8, {1, -1}},
      {f::NV12, {1, -1}},
      {f::NV21, {1, -1}},
      {f::YUV420, {1, -1}},
      {f::YVU420, {1, -1}},
      {f::NV16, {1, -1}},
      {f::NV61, {1, -1}},
      {f::YUV422, {1, -1}},
      {f::YUYV, {2, cv::COLOR_YUV2GRAY_YUYV}},
      {f::YVYU, {2, cv::COLOR_YUV2GRAY_YVYU}},
      {f::UYVY, {2, cv::COLOR_YUV2GRAY_UYVY}},
      {f::VYUY, {2, cv::COLOR_YUV2GRAY_UYVY}},
      {f::BGR888, {3, cv::COLOR_RGB2GRAY}},
      {f::RGB888, {3, cv::COLOR_BGR2GRAY}},
      {f::XRGB8888, {4, cv::COLOR_BGRA2GRAY}},
      {f::ARGB8888, {4, cv::COLOR_BGRA2GRAY}},
      {f::XBGR8888, {4, cv::COLOR_RGBA2GRAY}},
      {f::ABGR8888, {4, cv::COLOR_RGBA2GRAY}},
  };
  return kTable;
}

}  // namespace

bool libcameraConvertsToGrey(std::uint32_t fourcc) { return conversions().count(fourcc) > 0; }

namespace {

lc::StreamRole role(const std::string& name) {
  if (name == "video") return lc::StreamRole::VideoRecording;
  if (name == "still") return lc::StreamRole::StillCapture;
  return lc::StreamRole::Viewfinder;
}

// The format to stream: the configured one, or the first of pixelFormats()
// the stream offers. Invalid when there is none.
lc::PixelFormat pickFormat(const lc::StreamConfiguration& sc, const std::string& wanted) {
  const auto offered = sc.formats().pixelformats();
  for (const auto& name : LibcameraConfig::pixelFormats()) {
    if (!wanted.empty() && name != wanted) continue;
    const lc::PixelFormat f = lc::PixelFormat::fromString(name);
    if (std::find(offered.begin(), offered.end(), f) != offered.end()) return f;
  }
  return {};
}

std::string names(const std::vector<lc::PixelFormat>& formats) {
  std::string s;
  for (const auto& f : formats) s += (s.empty() ? "" : ", ") + f.toString();
  return s.empty() ? "none" : s;
}

// The controls start() applies: exposure (auto exposure off), analogue gain
// and a fixed frame duration, each only when configured. A configured one the
// camera does not have is an error naming it.
bool startControls(const LibcameraConfig& c, const lc::ControlInfoMap& offered,
                   lc::ControlList* controls, std::string* why) {
  auto need = [&](const lc::ControlId& id, const char* key) {
    if (offered.find(&id) != offered.end()) return true;
    *why = std::string(key) + " is set but the camera has no " + id.name() + " control";
    return false;
  };
  if (c.exposure_us > 0) {
    if (!need(lc::controls::ExposureTime, "exposure_us")) return false;
    if (offered.find(&lc::controls::AeEnable) != offered.end())
      controls->set(lc::controls::AeEnable, false);
    controls->set(lc::controls::ExposureTime, static_cast<std::int32_t>(c.exposure_us));
  }
  if (c.gain > 0) {
    if (!need(lc::controls::AnalogueGain, "gain")) return false;
    controls->set(lc::controls::AnalogueGain, static_cast<float>(c.gain));
  }
  if (c.frame_rate > 0) {
    if (!need(lc::controls::FrameDurationLimits, "frame_rate")) return false;
    const auto us = static_cast<std::int64_t>(1e6 / c.frame_rate);
    controls->set(lc::controls::FrameDurationLimits, {us, us});
  }
  return true;
}

// Whether a V4L2 or media device node this process holds open was deleted
// (its device went away): the link of the open file then ends in " (deleted)".
bool aDeviceNodeVanished() {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const auto& fd : fs::directory_iterator("/proc/self/fd", ec)) {
    std::error_code e;
    const std::string target = fs::read_symlink(fd.path(), e).string();
    const bool node = target.rfind("/dev/video", 0) == 0 || target.rfind("/dev/media", 0) == 0 ||
                      target.rfind("/dev/v4l-subdev", 0) == 0;
    if (!e && node && target.ends_with(" (deleted)")) return true;
  }
  return false;
}

}  // namespace

// One buffer's planes, mmap'ed once (planes sharing a dmabuf share its mapping).
struct LibcameraCamera::Mapping {
  std::vector<const std::uint8_t*> planes;
  std::vector<std::pair<void*, size_t>> maps;

  bool map(const lc::FrameBuffer& buffer, std::string* why) {
    std::map<int, std::pair<void*, size_t>> by_fd;
    for (const auto& p : buffer.planes()) {
      size_t& len = by_fd[p.fd.get()].second;
      len = std::max(len, static_cast<size_t>(p.offset) + p.length);
    }
    for (auto& [fd, m] : by_fd) {
      m.first = mmap(nullptr, m.second, PROT_READ, MAP_SHARED, fd, 0);
      if (m.first == MAP_FAILED) {
        *why = std::string("cannot mmap a frame buffer: ") + std::strerror(errno);
        return false;
      }
      maps.push_back(m);
    }
    for (const auto& p : buffer.planes())
      planes.push_back(static_cast<const std::uint8_t*>(by_fd[p.fd.get()].first) + p.offset);
    return true;
  }
  void unmap() {
    for (auto& [addr, len] : maps) munmap(addr, len);
    maps.clear();
    planes.clear();
  }
};

LibcameraCamera::LibcameraCamera(const CameraConfig& config) : config_(config) {}

LibcameraCamera::~LibcameraCamera() { stop(); }

std::string LibcameraCamera::name() const {
  return "libcamera camera " + (config_.libcamera.device.empty()
                                    ? std::string("(first found)")
                                    : "'" + config_.libcamera.device + "'");
}

void LibcameraCamera::setError(const std::string& e) {
  std::lock_guard lock(error_mu_);
  error_ = e;
}

std::string LibcameraCamera::error() const {
  std::lock_guard lock(error_mu_);
  return error_;
}

CameraStats LibcameraCamera::stats() const {
  CameraStats s;
  s.frames_delivered = delivered_.load();
  s.frames_dropped = dropped_.load();
  return s;
}

LibcameraCamera::RequestCounts LibcameraCamera::requestCounts() const {
  std::lock_guard lock(mu_);
  return counts_;
}

bool LibcameraCamera::open(std::string* why) {
  lc::CameraManager* cm = libcameraManager(why);
  if (cm == nullptr) return false;
  const std::string& id = config_.libcamera.device;
  if (id.empty()) {
    const auto all = cm->cameras();
    if (all.empty()) {
      *why = "libcamera sees no camera";
      return false;
    }
    camera_ = all.front();
  } else {
    camera_ = cm->get(id);
    if (!camera_) {
      std::string ids;
      for (const auto& c : cm->cameras()) ids += (ids.empty() ? "" : ", ") + c->id();
      *why = "no such camera (libcamera sees " + (ids.empty() ? std::string("none") : ids) + ")";
      return false;
    }
  }
  const int r = camera_->acquire();
  if (r < 0) {
    *why = "cannot acquire " + camera_->id() + ": " + errnoText(r) +
           (r == -EBUSY ? " (another process or camera object uses it)" : "");
    return false;
  }
  acquired_ = true;
  camera_->disconnected.connect(this, &LibcameraCamera::onDisconnected);
  return configure(why) && allocate(why) && startStream(why);
}

bool LibcameraCamera::configure(std::string* why) {
  const LibcameraConfig& c = config_.libcamera;
  stream_config_ = camera_->generateConfiguration({role(c.role)});
  if (!stream_config_ || stream_config_->empty()) {
    *why = "the camera has no " + c.role + " stream";
    return false;
  }
  lc::StreamConfiguration& sc = stream_config_->at(0);
  const lc::PixelFormat format = pickFormat(sc, c.pixel_format);
  if (!format.isValid()) {
    *why = (c.pixel_format.empty() ? "the camera offers none of the formats gonio converts"
                                   : "the camera does not offer " + c.pixel_format) +
           " (it offers " + names(sc.formats().pixelformats()) + ")";
    return false;
  }
  sc.pixelFormat = format;
  if (c.width > 0) sc.size = lc::Size(c.width, c.height);
  if (c.buffers > 0) sc.bufferCount = c.buffers;
  if (stream_config_->validate() == lc::CameraConfiguration::Invalid) {
    *why = "libcamera refuses the configuration " + sc.toString();
    return false;
  }
  if (sc.pixelFormat != format) {  // adjusted: a size may change, the format may not
    *why = "the camera cannot stream " + format.toString() + " at this size (it offers " +
           sc.toString() + ")";
    return false;
  }
  const int r = camera_->configure(stream_config_.get());
  if (r < 0) {
    *why = "cannot configure " + sc.toString() + ": " + errnoText(r);
    return false;
  }
  stream_ = sc.stream();
  fourcc_ = sc.pixelFormat.fourcc();
  pixel_format_ = sc.pixelFormat.toString();
  stride_ = sc.stride;
  width_ = static_cast<int>(sc.size.width);
  height_ = static_cast<int>(sc.size.height);
  return true;
}

bool LibcameraCamera::allocate(std::string* why) {
  allocator_ = std::make_unique<lc::FrameBufferAllocator>(camera_);
  const int n = allocator_->allocate(stream_);
  if (n <= 0) {
    *why = "cannot allocate frame buffers: " + (n < 0 ? errnoText(n) : std::string("none"));
    return false;
  }
  const auto& buffers = allocator_->buffers(stream_);
  for (size_t i = 0; i < buffers.size(); ++i) {
    maps_.emplace_back();
    if (!maps_.back().map(*buffers[i], why)) return false;
    std::unique_ptr<lc::Request> request = camera_->createRequest(i);
    if (!request || request->addBuffer(stream_, buffers[i].get()) < 0) {
      *why = "cannot make a request for buffer " + std::to_string(i);
      return false;
    }
    requests_.push_back(std::move(request));
  }
  return true;
}

bool LibcameraCamera::startStream(std::string* why) {
  lc::ControlList controls(camera_->controls());
  if (!startControls(config_.libcamera, camera_->controls(), &controls, why)) return false;
  camera_->requestCompleted.connect(this, &LibcameraCamera::onRequestCompleted);
  {
    std::lock_guard lock(mu_);
    counts_ = {};
    counts_.buffer_uses.assign(requests_.size(), 0);
    have_sequence_ = false;
    queue_.clear();
    streaming_ = true;
  }
  const int r = camera_->start(&controls);
  if (r < 0) {
    *why = "cannot start streaming: " + errnoText(r);
    return false;
  }
  started_ = true;
  {
    std::lock_guard lock(mu_);
    last_frame_mono_ns_ = base::monotonicNs();
  }
  for (auto& request : requests_) {
    std::lock_guard lock(mu_);
    const int q = camera_->queueRequest(request.get());
    if (q < 0) {
      *why = "cannot queue a request: " + errnoText(q);
      return false;
    }
    ++counts_.queued;
  }
  return true;
}

// Camera::stop() returns once libcamera has completed or cancelled every
// queued request (its callbacks included), so nothing touches the buffers
// after it; the requests, mappings and buffers can then go.
void LibcameraCamera::close() {
  bool removed = false;
  {
    std::lock_guard lock(mu_);
    streaming_ = false;
    removed = removed_;
  }
  if (started_ && !removed && aDeviceNodeVanished()) return abandon();
  if (started_) camera_->stop();  // cancels what is queued: the callback counts it
  started_ = false;
  if (camera_) {
    camera_->requestCompleted.disconnect(this);
    camera_->disconnected.disconnect(this);
  }
  requests_.clear();
  for (auto& m : maps_) m.unmap();
  maps_.clear();
  if (allocator_ && stream_) allocator_->free(stream_);
  allocator_.reset();
  stream_config_.reset();
  stream_ = nullptr;
  if (acquired_) camera_->release();
  acquired_ = false;
  camera_.reset();
}

bool LibcameraCamera::connect(std::string* why) {
  if (open(why)) return true;
  close();
  return false;
}

bool LibcameraCamera::start() {
  if (running_) return true;
  std::string why;
  if (!connect(&why)) {
    setError(name() + ": " + why);
    return false;
  }
  running_ = true;
  std::lock_guard lock(mu_);
  connected_ = true;
  removed_ = false;
  setError("");
  return true;
}

void LibcameraCamera::stop() {
  running_ = false;
  close();
  std::lock_guard lock(mu_);
  connected_ = false;
  queue_.clear();
}

// libcamera's thread: convert, queue the frame, give the request back. A
// request cancelled while streaming (the pipeline could not queue its buffer)
// is not queued again, which would spin on a failing device: if none is left,
// no frame comes for lost_after_ms and next() reopens the camera.
void LibcameraCamera::onRequestCompleted(lc::Request* request) {
  std::unique_lock lock(mu_);
  if (request->status() == lc::Request::RequestCancelled) {
    ++counts_.cancelled;
    return;
  }
  ++counts_.completed;
  ++counts_.buffer_uses.at(request->cookie());
  lock.unlock();
  Frame frame;
  const bool ok = convert(request, &frame);
  lock.lock();
  if (ok) push(std::move(frame));
  if (!streaming_) return;
  request->reuse(lc::Request::ReuseBuffers);
  if (camera_->queueRequest(request) == 0) ++counts_.queued;
}

void LibcameraCamera::onDisconnected() {
  std::lock_guard lock(mu_);
  removed_ = true;
  cv_.notify_all();
}

// Called with mu_ held. A gap in the sensor's sequence numbers is frames the
// pipeline lost (a failed buffer included): counted as dropped, and kept in
// Frame::sequence, which goes on across a restart.
void LibcameraCamera::push(Frame&& frame) {
  const auto sensor = static_cast<std::uint32_t>(frame.sequence);
  const std::uint32_t gap = have_sequence_ ? sensor - last_sensor_sequence_ - 1 : 0;
  have_sequence_ = true;
  last_sensor_sequence_ = sensor;
  dropped_ += gap;
  frame.sequence = sequence_ + gap;
  sequence_ = frame.sequence + 1;
  if (queue_.size() >= static_cast<size_t>(config_.buffer_frames)) {
    queue_.pop_front();
    ++dropped_;
  }
  queue_.push_back(std::move(frame));
  last_frame_mono_ns_ = base::monotonicNs();
  cv_.notify_all();
}

bool LibcameraCamera::convert(lc::Request* request, Frame* frame) {
  const lc::FrameBuffer* buffer = request->findBuffer(stream_);
  const lc::FrameMetadata& md = buffer->metadata();
  if (md.status != lc::FrameMetadata::FrameSuccess) return false;  // the next frame's gap counts it
  const GreyConversion& g = conversions().at(fourcc_);
  const Mapping& m = maps_.at(request->cookie());
  const unsigned stride = stride_ > 0 ? stride_ : static_cast<unsigned>(width_ * g.bytes);
  const size_t need = static_cast<size_t>(stride) * (height_ - 1) + width_ * g.bytes;
  if (buffer->planes().empty() || buffer->planes()[0].length < need) {
    setError(name() + ": a frame buffer of " +
             std::to_string(buffer->planes().empty() ? 0 : buffer->planes()[0].length) +
             " bytes holds no " + std::to_string(width_) + "x" + std::to_string(height_) + " " +
             pixel_format_ + " image; dropped");
    ++dropped_;
    return false;
  }
  const cv::Mat raw(height_, width_, CV_8UC(g.bytes), const_cast<std::uint8_t*>(m.planes.at(0)),
                    stride);
  if (g.code < 0)
    raw.copyTo(frame->image);
  else
    cv::cvtColor(raw, frame->image, g.code);
  // The sensor timestamp (start of exposure) and the buffer's are
  // CLOCK_MONOTONIC; one not within the last 10 s of now is not trusted.
  const std::int64_t mono = base::monotonicNs(), wall = base::realtimeNs();
  const auto sensor = request->metadata().get(lc::controls::SensorTimestamp);
  frame->t_device_ns = sensor ? *sensor : static_cast<std::int64_t>(md.timestamp);
  const bool plausible = frame->t_device_ns <= mono && frame->t_device_ns > mono - 10000 * kMsNs;
  frame->t_capture_mono_ns = plausible ? frame->t_device_ns : mono;
  frame->t_capture_wall_ns = wall - (mono - frame->t_capture_mono_ns);
  frame->sequence = md.sequence;  // push() turns it into the frame count
  frame->camera_id = config_.id;
  return true;
}

// libcamera 0.0.3 learns that a camera went away only from udevd (then
// Camera::stop() is safe). Without udevd, stopping a camera whose device has
// vanished aborts the process (an assertion in PipelineHandler::stop: the
// buffers never come back), so such a session is left as it is, on purpose
// never freed: a few buffers per removal, against a crash.
// The mappings stay too: a completion already under way may still read them.
void LibcameraCamera::abandon() {
  camera_->requestCompleted.disconnect(this);
  camera_->disconnected.disconnect(this);
  struct Session {
    std::shared_ptr<lc::Camera> camera;
    std::unique_ptr<lc::FrameBufferAllocator> allocator;
    std::vector<std::unique_ptr<lc::Request>> requests;
    std::unique_ptr<lc::CameraConfiguration> config;
    std::vector<Mapping> maps;
  };
  new Session{std::move(camera_), std::move(allocator_), std::move(requests_),
              std::move(stream_config_), std::move(maps_)};
  camera_.reset();
  requests_.clear();
  maps_.clear();
  stream_ = nullptr;
  started_ = acquired_ = false;
}

FrameStatus LibcameraCamera::lost(const std::string& why) {
  close();
  {
    std::lock_guard lock(mu_);
    connected_ = false;
    queue_.clear();
  }
  last_reopen_mono_ns_ = base::monotonicNs();
  setError(name() + ": " + why + "; reopening every " +
           std::to_string(config_.libcamera.reopen_every_ms) + " ms");
  return FrameStatus::kError;
}

// Waits (within the timeout) for the next attempt, so a caller looping on
// next() does not spin while the camera is away.
FrameStatus LibcameraCamera::tryReopen(std::chrono::milliseconds timeout) {
  const std::int64_t due = last_reopen_mono_ns_ + config_.libcamera.reopen_every_ms * kMsNs;
  const std::int64_t wait =
      std::min<std::int64_t>(due - base::monotonicNs(), timeout.count() * kMsNs);
  if (wait > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(wait));
  if (base::monotonicNs() < due) return FrameStatus::kError;
  last_reopen_mono_ns_ = base::monotonicNs();
  std::string why;
  if (!connect(&why)) {
    setError(name() + ": " + why + "; reopening every " +
             std::to_string(config_.libcamera.reopen_every_ms) + " ms");
    return FrameStatus::kError;
  }
  std::lock_guard lock(mu_);
  connected_ = true;
  removed_ = false;
  setError("");
  return FrameStatus::kTimeout;
}

FrameStatus LibcameraCamera::next(Frame* frame, std::chrono::milliseconds timeout) {
  if (!running_) {  // keeps the reason start() failed, if it did
    if (error().empty()) setError(name() + ": not started");
    return FrameStatus::kError;
  }
  if (!connected_) return tryReopen(timeout);
  std::unique_lock lock(mu_);
  cv_.wait_for(lock, timeout, [this] { return !queue_.empty() || removed_; });
  if (removed_) {
    lock.unlock();
    return lost("the camera was removed");
  }
  if (queue_.empty()) {
    const std::int64_t since = base::monotonicNs() - last_frame_mono_ns_;
    lock.unlock();
    if (since > config_.libcamera.lost_after_ms * kMsNs)
      return lost("no frame for " + std::to_string(config_.libcamera.lost_after_ms) + " ms" +
                  (aDeviceNodeVanished() ? " (a V4L2 device node is gone: removed)" : ""));
    return FrameStatus::kTimeout;
  }
  *frame = std::move(queue_.front());
  queue_.pop_front();
  ++delivered_;
  return FrameStatus::kOk;
}

}  // namespace gonio::camera
