#include "aravis_camera.h"

#include <arv.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "gonio/base/clock.h"

namespace gonio::camera {

namespace {

constexpr std::int64_t kMsNs = 1000000;

// Takes a GError's message (and frees it); empty when there was none.
std::string message(GError** e) {
  if (*e == nullptr) return {};
  std::string m = (*e)->message ? (*e)->message : "unknown error";
  g_clear_error(e);
  return m;
}

// The OpenCV Bayer-to-grey code of an Aravis 8-bit Bayer format, -1 otherwise.
// (GenICam names the first two pixels of the first row; OpenCV the second row's.)
int bayerCode(ArvPixelFormat f) {
  switch (f) {
    case ARV_PIXEL_FORMAT_BAYER_RG_8:
      return cv::COLOR_BayerBG2GRAY;
    case ARV_PIXEL_FORMAT_BAYER_GR_8:
      return cv::COLOR_BayerGB2GRAY;
    case ARV_PIXEL_FORMAT_BAYER_GB_8:
      return cv::COLOR_BayerGR2GRAY;
    case ARV_PIXEL_FORMAT_BAYER_BG_8:
      return cv::COLOR_BayerRG2GRAY;
    default:
      return -1;
  }
}

// Bits below the 8 kept when a deeper mono format is reduced to 8 bit.
int monoShift(ArvPixelFormat f) {
  switch (f) {
    case ARV_PIXEL_FORMAT_MONO_10:
      return 2;
    case ARV_PIXEL_FORMAT_MONO_12:
      return 4;
    case ARV_PIXEL_FORMAT_MONO_16:
      return 8;
    default:
      return -1;
  }
}

// The image of a buffer as 8-bit grey (a copy: the buffer goes back to the pool).
bool toGrey(ArvBuffer* b, cv::Mat* out, std::string* why) {
  size_t size = 0;
  const void* data = arv_buffer_get_image_data(b, &size);
  const int w = arv_buffer_get_image_width(b), h = arv_buffer_get_image_height(b);
  const ArvPixelFormat f = arv_buffer_get_image_pixel_format(b);
  const int bytes = f == ARV_PIXEL_FORMAT_MONO_8 || bayerCode(f) >= 0 ? 1 : 2;
  if (data == nullptr || w <= 0 || h <= 0 || size < static_cast<size_t>(w) * h * bytes) {
    *why = "buffer of " + std::to_string(size) + " bytes holds no " + std::to_string(w) + "x" +
           std::to_string(h) + " image";
    return false;
  }
  const cv::Mat raw(h, w, bytes == 1 ? CV_8UC1 : CV_16UC1, const_cast<void*>(data));
  if (f == ARV_PIXEL_FORMAT_MONO_8) {
    raw.copyTo(*out);
  } else if (bayerCode(f) >= 0) {
    cv::cvtColor(raw, *out, bayerCode(f));
  } else if (monoShift(f) >= 0) {
    raw.convertTo(*out, CV_8U, 1.0 / (1 << monoShift(f)));
  } else {
    *why = std::string("unsupported pixel format ") + arv_pixel_format_to_gst_caps_string(f);
    return false;
  }
  return true;
}

// In Aravis' stream thread, once at its start: its priority (stream_priority).
void onStreamEvent(void* config, ArvStreamCallbackType type, ArvBuffer*) {
  if (type != ARV_STREAM_CALLBACK_TYPE_INIT) return;
  const std::string& p = static_cast<const AravisConfig*>(config)->stream_priority;
  // Aravis asks rtkit only for a nice level; with CAP_SYS_NICE no D-Bus is needed.
  if (p == "high" && ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), -10) != 0)
    arv_make_thread_high_priority(-10);
  if (p == "realtime") arv_make_thread_realtime(10);
}

}  // namespace

std::string AravisCamera::name() const {
  return "aravis camera " +
         (config_.aravis.device.empty() ? "(first found)" : config_.aravis.device);
}

void AravisCamera::setError(const std::string& e) {
  std::lock_guard lock(error_mu_);
  error_ = e;
}

std::string AravisCamera::error() const {
  std::lock_guard lock(error_mu_);
  return error_;
}

CameraStats AravisCamera::stats() const {
  CameraStats s;
  s.frames_delivered = delivered_.load();
  s.frames_dropped = dropped_.load();
  return s;
}

void AravisCamera::onControlLost(void*, void* self) {
  static_cast<AravisCamera*>(self)->control_lost_ = true;
}

// Aravis opens an address, an id, "Vendor-Serial", a user id or a MAC; a bare
// serial is looked up in a discovery's list.
ArvCamera* openCamera(const std::string& device, std::string* why) {
  GError* e = nullptr;
  ArvCamera* c = arv_camera_new(device.empty() ? nullptr : device.c_str(), &e);
  if (c != nullptr) return c;
  *why = "cannot open: " + (e ? message(&e) : std::string("no such camera"));
  if (device.empty()) return nullptr;
  arv_update_device_list();
  for (unsigned i = 0; i < arv_get_n_devices(); ++i) {
    const char* serial = arv_get_device_serial_nbr(i);
    if (serial == nullptr || device != serial) continue;
    c = arv_camera_new(arv_get_device_id(i), &e);
    if (c == nullptr) *why = "cannot open serial " + device + ": " + message(&e);
    return c;
  }
  return nullptr;
}

bool AravisCamera::open(std::string* why) {
  camera_ = openCamera(config_.aravis.device, why);
  if (camera_ == nullptr) return false;
  why->clear();
  control_lost_ = false;
  g_signal_connect(arv_camera_get_device(camera_), "control-lost", G_CALLBACK(onControlLost), this);
  return configureImage(why) && configureAcquisition(why) && configureTransport(why) &&
         startStream(why);
}

bool AravisCamera::configureImage(std::string* why) {
  const AravisConfig& a = config_.aravis;
  GError* e = nullptr;
  std::string step = "pixel_format " + a.pixel_format;
  arv_camera_set_pixel_format_from_string(camera_, a.pixel_format.c_str(), &e);
  if (!e && a.width > 0 && a.height > 0) {
    step = "region";
    arv_camera_set_region(camera_, a.offset_x, a.offset_y, a.width, a.height, &e);
  }
  if (!e) {
    step = "region";
    int x = 0, y = 0, w = 0, h = 0;
    arv_camera_get_region(camera_, &x, &y, &w, &h, &e);
    width_ = w;
    height_ = h;
  }
  if (e) *why = "cannot set " + step + ": " + message(&e);
  return why->empty();
}

bool AravisCamera::configureAcquisition(std::string* why) {
  const AravisConfig& a = config_.aravis;
  GError* e = nullptr;
  std::string step = "trigger " + a.trigger;
  // Before the frame rate: arv_camera_set_trigger turns AcquisitionFrameRateEnable off.
  // A camera without triggers is free running already.
  if (a.trigger == "free") {
    if (arv_camera_is_feature_available(camera_, "TriggerMode", nullptr))
      arv_camera_clear_triggers(camera_, &e);
  } else {
    arv_camera_set_trigger(camera_, a.trigger == "software" ? "Software" : a.trigger.c_str(), &e);
  }
  if (!e && a.exposure_us > 0) {
    step = "exposure_us";
    arv_camera_set_exposure_time(camera_, a.exposure_us, &e);
  }
  if (!e && a.gain >= 0) {
    step = "gain";
    arv_camera_set_gain(camera_, a.gain, &e);
  }
  if (!e && a.frame_rate > 0 && a.trigger == "free") {
    step = "frame_rate";
    arv_camera_set_frame_rate(camera_, a.frame_rate, &e);
  }
  if (!e) {
    step = "acquisition mode";
    arv_camera_set_acquisition_mode(camera_, ARV_ACQUISITION_MODE_CONTINUOUS, &e);
  }
  if (e) *why = "cannot set " + step + ": " + message(&e);
  return why->empty();
}

// GigE Vision's packet size (the stream's packets must fit the path's MTU).
bool AravisCamera::configureTransport(std::string* why) {
  if (!arv_camera_is_gv_device(camera_)) return true;
  GError* e = nullptr;
  if (config_.aravis.packet_size > 0)
    arv_camera_gv_set_packet_size(camera_, config_.aravis.packet_size, &e);
  else
    arv_camera_gv_auto_packet_size(camera_, &e);
  if (e) *why = "cannot set the packet size: " + message(&e);
  return why->empty();
}

bool AravisCamera::startStream(std::string* why) {
  GError* e = nullptr;
  if (arv_camera_is_gv_device(camera_))
    arv_camera_gv_set_stream_options(camera_, config_.aravis.packet_socket
                                                  ? ARV_GV_STREAM_OPTION_NONE
                                                  : ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
  stream_ = arv_camera_create_stream(camera_, onStreamEvent, &config_.aravis, &e);
  if (stream_ == nullptr) {
    *why = "cannot create the stream: " + message(&e);
    return false;
  }
  const guint payload = arv_camera_get_payload(camera_, &e);
  if (ARV_IS_GV_STREAM(stream_)) {
    // A frame comes as a burst of packets: the socket holds four (the kernel
    // caps it at net.core.rmem_max), or what the config says.
    const AravisConfig& a = config_.aravis;
    const gint64 four = std::min<gint64>(4 * gint64{payload}, G_MAXINT);
    g_object_set(stream_, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_FIXED, "socket-buffer-size",
                 a.socket_buffer_bytes > 0 ? a.socket_buffer_bytes : static_cast<int>(four),
                 nullptr);
    g_object_set(
        stream_, "packet-resend",
        a.packet_resend ? ARV_GV_STREAM_PACKET_RESEND_ALWAYS : ARV_GV_STREAM_PACKET_RESEND_NEVER,
        nullptr);
  }
  for (int i = 0; !e && i < config_.aravis.buffers; ++i)
    arv_stream_push_buffer(stream_, arv_buffer_new_allocate(payload));
  if (!e) arv_camera_start_acquisition(camera_, &e);
  if (e) *why = "cannot start streaming: " + message(&e);
  last_frame_mono_ns_ = base::monotonicNs();
  trigger_pending_ = false;
  return why->empty();
}

void AravisCamera::close() {
  if (stream_) g_object_unref(stream_);
  if (camera_) {
    g_signal_handlers_disconnect_by_data(arv_camera_get_device(camera_), this);
    g_object_unref(camera_);
  }
  stream_ = nullptr;
  camera_ = nullptr;
}

bool AravisCamera::start() {
  if (started_) return true;
  std::string why;
  if (!open(&why)) {
    close();
    setError(name() + ": " + why);
    return false;
  }
  started_ = true;
  connected_ = true;
  setError("");
  return true;
}

void AravisCamera::stop() {
  if (!started_) return;
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (worker_.joinable()) worker_.join();
  if (connected_ && camera_ && !control_lost_) arv_camera_stop_acquisition(camera_, nullptr);
  close();
  started_ = connected_ = stopping_ = false;
}

// Closing a vanished device blocks for seconds (GVCP retries), and so does
// each attempt to open it: both run on the worker, so next() keeps its timeout.
FrameStatus AravisCamera::lost(const std::string& why) {
  g_signal_handlers_disconnect_by_data(arv_camera_get_device(camera_), this);
  setError(name() + ": " + why + "; reopening every " +
           std::to_string(config_.aravis.reopen_every_ms) + " ms");
  {
    std::lock_guard lock(mu_);
    connected_ = false;
  }
  if (worker_.joinable()) worker_.join();  // it ended when it last connected
  worker_ = std::thread([this] { reconnect(); });
  return FrameStatus::kError;
}

void AravisCamera::reconnect() {
  close();
  const auto every = std::chrono::milliseconds(config_.aravis.reopen_every_ms);
  for (;;) {
    {
      std::unique_lock lock(mu_);
      if (cv_.wait_for(lock, every, [this] { return stopping_; })) return;
    }
    std::string why;
    if (open(&why)) break;
    close();
    setError(name() + ": " + why + "; reopening every " + std::to_string(every.count()) + " ms");
  }
  have_frame_id_ = false;  // a camera that restarted counts its frame ids anew
  setError("");
  std::lock_guard lock(mu_);
  connected_ = true;
  cv_.notify_all();
}

// Waits (up to timeout) for the worker to reconnect; false if it has not.
bool AravisCamera::waitConnected(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return cv_.wait_for(lock, timeout, [this] { return connected_; });
}

// Frame ids are 16 bit on GigE Vision 1 (0 invalid, 65535 wraps to 1), 64 bit
// on GigE Vision 2 / USB3 Vision. An id at or below the last one that is not a
// 16-bit wrap is a frame that arrived late (it was counted in the gap already).
bool AravisCamera::countFrameId(std::uint64_t id) {
  std::uint64_t gap = 0;
  if (have_frame_id_) {
    const bool wrap = last_frame_id_ >= 0xFF00 && last_frame_id_ <= 0xFFFF && id < 0x100;
    if (id <= last_frame_id_ && !wrap) return false;
    gap = wrap ? (0xFFFF - last_frame_id_) + (id >= 1 ? id - 1 : 0) : id - last_frame_id_ - 1;
  }
  have_frame_id_ = true;
  last_frame_id_ = id;
  dropped_ += gap;
  sequence_ += gap + 1;
  return true;
}

bool AravisCamera::take(ArvBuffer* b, Frame* frame) {
  // An incomplete or failed buffer is not counted here: its frame id may be
  // unreliable (a lost leader), and the next good frame's id gap counts it.
  if (arv_buffer_get_status(b) != ARV_BUFFER_STATUS_SUCCESS) return false;
  std::string why;
  if (!countFrameId(arv_buffer_get_frame_id(b))) return false;  // late: dropped already
  if (!toGrey(b, &frame->image, &why)) {
    ++dropped_;
    setError(name() + ": frame " + std::to_string(sequence_) + " dropped: " + why);
    return false;
  }
  // t_capture: Aravis' system timestamp, the host's CLOCK_REALTIME when the
  // frame's first packet (GigE: the GVSP leader) arrived, and the same instant
  // on CLOCK_MONOTONIC (by the two clocks' offset now). t_device: the camera's
  // own timestamp (its clock and epoch; GigE: its tick counter in ns), which
  // Aravis replaces by the system timestamp when the camera gives no tick
  // frequency: then there is none (0).
  const std::int64_t sys = static_cast<std::int64_t>(arv_buffer_get_system_timestamp(b));
  const std::int64_t dev = static_cast<std::int64_t>(arv_buffer_get_timestamp(b));
  const std::int64_t wall = base::realtimeNs(), mono = base::monotonicNs();
  frame->t_capture_wall_ns = sys > 0 ? sys : wall;
  frame->t_capture_mono_ns = mono - (wall - frame->t_capture_wall_ns);
  frame->t_device_ns = dev != sys ? dev : 0;
  frame->sequence = sequence_;
  frame->camera_id = config_.id;
  last_frame_mono_ns_ = mono;
  return true;
}

// trigger: software: one TriggerSoftware per frame next() waits for.
void AravisCamera::triggerIfDue() {
  if (config_.aravis.trigger != "software" || trigger_pending_) return;
  GError* e = nullptr;
  arv_camera_software_trigger(camera_, &e);
  trigger_pending_ = e == nullptr;  // a camera that did not take it: lost_after_ms decides
  g_clear_error(&e);
}

FrameStatus AravisCamera::next(Frame* frame, std::chrono::milliseconds timeout) {
  if (!started_) {
    setError(name() + ": not started");
    return FrameStatus::kError;
  }
  if (!waitConnected(timeout)) return FrameStatus::kError;
  if (control_lost_) return lost("control of the camera was lost (heartbeat)");
  const std::int64_t deadline = base::monotonicNs() + timeout.count() * kMsNs;
  for (std::int64_t now = base::monotonicNs(); now < deadline; now = base::monotonicNs()) {
    triggerIfDue();
    ArvBuffer* b = arv_stream_timeout_pop_buffer(stream_, (deadline - now) / 1000);
    if (b == nullptr) break;
    trigger_pending_ = false;  // answered (a failed frame is triggered again)
    const bool ok = take(b, frame);
    arv_stream_push_buffer(stream_, b);
    if (ok) {
      ++delivered_;
      return FrameStatus::kOk;
    }
  }
  trigger_pending_ = false;  // a trigger that brought nothing within the timeout is fired again
  if (base::monotonicNs() - last_frame_mono_ns_ > config_.aravis.lost_after_ms * kMsNs)
    return lost("no frame for " + std::to_string(config_.aravis.lost_after_ms) + " ms");
  return FrameStatus::kTimeout;
}

namespace {

// The camera's modes: each pixel format it offers at its sensor size (the
// region can be any size within the width and height bounds), with the
// frame-rate bounds Aravis reads at the current settings.
void readModes(const std::string& id, CameraInfo* info) {
  GError* e = nullptr;
  ArvCamera* c = arv_camera_new(id.c_str(), &e);
  if (c == nullptr) {
    g_clear_error(&e);
    return;  // in use by another program, or gone since the discovery
  }
  int w = 0, h = 0;
  arv_camera_get_sensor_size(c, &w, &h, &e);
  g_clear_error(&e);
  double lo = 0, hi = 0;
  if (arv_camera_is_frame_rate_available(c, nullptr))
    arv_camera_get_frame_rate_bounds(c, &lo, &hi, &e);
  g_clear_error(&e);
  guint n = 0;
  const char** formats = arv_camera_dup_available_pixel_formats_as_strings(c, &n, &e);
  g_clear_error(&e);
  for (guint i = 0; formats != nullptr && i < n; ++i)
    info->modes.push_back({formats[i] ? formats[i] : "", w, h, lo, hi});
  g_free(formats);
  g_object_unref(c);
}

}  // namespace

bool listAravisCameras(std::vector<CameraInfo>* cameras, std::string* /*why*/) {
  arv_update_device_list();
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i) {
    auto text = [](const char* s) { return std::string(s ? s : ""); };
    CameraInfo info;
    info.backend = "aravis";
    info.device = text(arv_get_device_id(i));
    info.model = text(arv_get_device_vendor(i)) + " " + text(arv_get_device_model(i));
    info.serial = text(arv_get_device_serial_nbr(i));
    info.address = text(arv_get_device_address(i));
    readModes(info.device, &info);
    cameras->push_back(std::move(info));
  }
  return true;
}

}  // namespace gonio::camera
