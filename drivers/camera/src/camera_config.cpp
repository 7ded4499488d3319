#include "gonio/camera/camera_config.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>
#include <vector>

#include "gonio/camera/factory.h"

namespace gonio::camera {

namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& e : v) {
    if (e.empty()) continue;
    if (!s.empty()) s += "; ";
    s += e;
  }
  return s;
}

template <typename T>
std::string str(const T& v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

}  // namespace

std::string FaultInjection::validate() const {
  std::vector<std::string> w;
  if (stall_at_s) {
    if (!(*stall_at_s >= 0) || !std::isfinite(*stall_at_s))
      w.push_back("faults: stall_at_s must be 0 s or more (got " + str(*stall_at_s) + ")");
    if (!(stall_for_s > 0) || !std::isfinite(stall_for_s))
      w.push_back("faults: stall_for_s must be above 0 s (got " + str(stall_for_s) + ")");
  }
  return join(w);
}

std::string SyntheticConfig::validate() const {
  std::vector<std::string> w;
  if (camera.width <= 0 || camera.height <= 0)
    w.push_back("synthetic: camera image size must be positive (got " + str(camera.width) + "x" +
                str(camera.height) + ")");
  if (!(camera.fx > 0) || !(camera.fy > 0))
    w.push_back("synthetic: camera focal lengths fx, fy must be above 0");
  const std::string t = target.validate();
  if (!t.empty()) w.push_back("synthetic: target: " + t);
  const std::string tr = trajectory.validate();
  if (!tr.empty()) w.push_back("synthetic: trajectory: " + tr);
  if (time_origin != "start" && time_origin != "epoch")
    w.push_back("synthetic: time_origin '" + time_origin + "' is not one of start, epoch");
  if (render.supersample < 1 || render.supersample > 16)
    w.push_back("synthetic: render supersample must be 1 to 16 (got " + str(render.supersample) +
                ")");
  if (render.blur_sigma_px < 0 || render.noise_sigma_grey < 0 || !(render.exposure > 0))
    w.push_back("synthetic: render blur and noise must be 0 or more, exposure above 0");
  const std::uint64_t image_bytes = static_cast<std::uint64_t>(std::max(camera.width, 0)) *
                                    static_cast<std::uint64_t>(std::max(camera.height, 0));
  auto fits = [&](int n) {
    return image_bytes * static_cast<std::uint64_t>(n) <= kMaxSyntheticImageBytes;
  };
  if (mode == "grid") {
    if (!(grid_step_deg > 0) || !std::isfinite(grid_step_deg))
      w.push_back("synthetic: grid_step_deg must be above 0 (got " + str(grid_step_deg) + ")");
    if (cache_frames < 1)
      w.push_back("synthetic: cache_frames must be 1 or more (got " + str(cache_frames) + ")");
    else if (!fits(cache_frames))
      w.push_back("synthetic: cache_frames " + str(cache_frames) + " images of " +
                  str(camera.width) + "x" + str(camera.height) + " exceed the 1 GiB bound");
  } else if (mode == "ring") {
    if (ring_frames < 1)
      w.push_back("synthetic: ring_frames must be 1 or more (got " + str(ring_frames) + ")");
    else if (!fits(ring_frames))
      w.push_back("synthetic: ring_frames " + str(ring_frames) + " images of " + str(camera.width) +
                  "x" + str(camera.height) + " exceed the 1 GiB bound");
  } else if (mode != "exact") {
    w.push_back("synthetic: mode '" + mode + "' is not one of exact, grid, ring");
  }
  return join(w);
}

namespace {

// The trigger and GigE transport options of an Aravis config ("; " separated).
std::string acquisitionProblems(const AravisConfig& a) {
  std::vector<std::string> w;
  const bool line =
      !a.trigger.empty() && std::all_of(a.trigger.begin(), a.trigger.end(), [](char ch) {
        return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_';
      });
  if (!line)
    w.push_back("aravis: trigger '" + a.trigger +
                "' is not free, software or an input line name (Line0, Line1, ...)");
  if (a.stream_priority != "normal" && a.stream_priority != "high" &&
      a.stream_priority != "realtime")
    w.push_back("aravis: stream_priority '" + a.stream_priority +
                "' is not one of normal, high, realtime");
  if (a.packet_size != 0 && (a.packet_size < 220 || a.packet_size > 65500))
    w.push_back("aravis: packet_size must be 0 (negotiate) or 220 to 65500 bytes (got " +
                str(a.packet_size) + ")");
  if (a.socket_buffer_bytes != 0 &&
      (a.socket_buffer_bytes < 4096 || a.socket_buffer_bytes > (1 << 30)))
    w.push_back("aravis: socket_buffer_bytes must be 0 (four frames) or 4096 to 1073741824 (got " +
                str(a.socket_buffer_bytes) + ")");
  return join(w);
}

}  // namespace

std::string AravisConfig::validate() const {
  static const char* kFormats[] = {"Mono8",    "Mono10",   "Mono12",   "Mono16",
                                   "BayerRG8", "BayerGR8", "BayerGB8", "BayerBG8"};
  std::vector<std::string> w;
  if (std::find(std::begin(kFormats), std::end(kFormats), pixel_format) == std::end(kFormats))
    w.push_back("aravis: pixel_format '" + pixel_format +
                "' is not one of Mono8, Mono10, Mono12, Mono16, BayerRG8, BayerGR8, BayerGB8, "
                "BayerBG8");
  if (offset_x < 0 || offset_y < 0 || width < 0 || height < 0)
    w.push_back("aravis: offset_x, offset_y, width, height must be 0 or more");
  if (!std::isfinite(exposure_us) || !std::isfinite(gain) || !std::isfinite(frame_rate))
    w.push_back("aravis: exposure_us, gain and frame_rate must be finite numbers");
  if (buffers < 1 || buffers > kMaxBufferFrames)
    w.push_back("aravis: buffers must be 1 to " + str(kMaxBufferFrames) + " (got " + str(buffers) +
                ")");
  if (lost_after_ms < 1 || reopen_every_ms < 1)
    w.push_back("aravis: lost_after_ms and reopen_every_ms must be 1 ms or more");
  w.push_back(acquisitionProblems(*this));
  if (!backendBuilt("aravis"))
    w.push_back("aravis: this build has no Aravis backend (WITH_ARAVIS off)");
  return join(w);
}

std::string V4l2Config::validate() const {
  static const char* kFormats[] = {"", "GREY", "Y10", "Y12", "Y16", "YUYV", "MJPG"};
  std::vector<std::string> w;
  if (device.empty()) w.push_back("v4l2: device must name a capture node (e.g. /dev/video0)");
  if (std::find(std::begin(kFormats), std::end(kFormats), pixel_format) == std::end(kFormats))
    w.push_back("v4l2: pixel_format '" + pixel_format +
                "' is not one of GREY, Y10, Y12, Y16, YUYV, MJPG (or empty: the first offered)");
  if (width < 0 || height < 0 || (width > 0) != (height > 0))
    w.push_back("v4l2: width and height must both be above 0, or both 0 (got " + str(width) + "x" +
                str(height) + ")");
  if (!std::isfinite(exposure_us) || !std::isfinite(frame_rate) || frame_rate < 0 ||
      exposure_us < 0)
    w.push_back("v4l2: exposure_us and frame_rate must be finite numbers, 0 or more");
  if (buffers < 2 || buffers > kMaxBufferFrames)
    w.push_back("v4l2: buffers must be 2 to " + str(kMaxBufferFrames) + " (got " + str(buffers) +
                ")");
  if (lost_after_ms < 1 || reopen_every_ms < 1)
    w.push_back("v4l2: lost_after_ms and reopen_every_ms must be 1 ms or more");
  if (!backendBuilt("v4l2")) w.push_back("v4l2: this build has no V4L2 backend (WITH_V4L2 off)");
  return join(w);
}

const std::vector<std::string>& LibcameraConfig::pixelFormats() {
  // Grey first, then the formats whose first plane is luma, then packed YUV, then RGB.
  static const std::vector<std::string> kFormats = {
      "R8",   "NV12", "NV21", "YUV420", "YVU420", "NV16",     "NV61",     "YUV422",   "YUYV",
      "YVYU", "UYVY", "VYUY", "BGR888", "RGB888", "XRGB8888", "XBGR8888", "ARGB8888", "ABGR8888"};
  return kFormats;
}

std::string LibcameraConfig::validate() const {
  std::vector<std::string> w;
  if (role != "viewfinder" && role != "video" && role != "still")
    w.push_back("libcamera: role '" + role + "' is not one of viewfinder, video, still");
  const auto& f = pixelFormats();
  if (!pixel_format.empty() && std::find(f.begin(), f.end(), pixel_format) == f.end()) {
    std::string names;
    for (const auto& n : f) names += (names.empty() ? "" : ", ") + n;
    w.push_back("libcamera: pixel_format '" + pixel_format + "' is not one of " + names);
  }
  if (width < 0 || height < 0 || (width > 0) != (height > 0))
    w.push_back("libcamera: width and height must both be 0 (the default) or both above 0");
  if (!(exposure_us >= 0) || !(gain >= 0) || !(frame_rate >= 0) || !std::isfinite(exposure_us) ||
      !std::isfinite(gain) || !std::isfinite(frame_rate))
    w.push_back("libcamera: exposure_us, gain and frame_rate must be 0 or more");
  if (buffers < 0 || buffers > kMaxBufferFrames)
    w.push_back("libcamera: buffers must be 0 (libcamera's choice) to " + str(kMaxBufferFrames) +
                " (got " + str(buffers) + ")");
  if (lost_after_ms < 1 || reopen_every_ms < 1)
    w.push_back("libcamera: lost_after_ms and reopen_every_ms must be 1 ms or more");
  if (!backendBuilt("libcamera"))
    w.push_back("libcamera: this build has no libcamera backend (WITH_LIBCAMERA off)");
  return join(w);
}

std::string CameraConfig::validate() const {
  std::vector<std::string> w;
  if (backend == "folder" || backend == "video") {
    if (path.empty())
      w.push_back(std::string(backend == "folder" ? "a folder" : "a video file") +
                  " camera needs a path");
  } else if (backend == "synthetic") {
    w.push_back(synthetic.validate());
  } else if (backend == "aravis") {
    w.push_back(aravis.validate());
  } else if (backend == "v4l2") {
    w.push_back(v4l2.validate());
  } else if (backend == "libcamera") {
    w.push_back(libcamera.validate());
  } else {
    w.push_back("camera backend '" + backend +
                "' is not one of folder, video, synthetic, aravis, v4l2, libcamera");
  }
  if (!as_fast_as_possible && (!(fps > 0) || !std::isfinite(fps) || fps > 100000))
    w.push_back("fps must be above 0 and at most 100000 (got " + str(fps) +
                "); set as_fast_as_possible for no pacing");
  if (buffer_frames < 1 || buffer_frames > kMaxBufferFrames)
    w.push_back("buffer_frames must be 1 to " + str(kMaxBufferFrames) + " (got " +
                str(buffer_frames) + ")");
  w.push_back(faults.validate());
  return join(w);
}

}  // namespace gonio::camera
