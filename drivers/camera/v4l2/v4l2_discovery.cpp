// listV4l2Cameras: every /dev/video* node that is a streaming video capture
// device, with the formats the camera reads, their sizes and frame rates.
#include <dirent.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include "v4l2_camera.h"
#include "v4l2_util.h"

namespace gonio::camera {

namespace {

using v4l2util::xioctl;

double fps(const v4l2_fract& interval) {
  return interval.numerator > 0 ? static_cast<double>(interval.denominator) / interval.numerator
                                : 0;
}

// The frame rates of one format at one size (min and max; 0 when not told).
void frameRates(int fd, std::uint32_t fourcc, CameraMode* mode) {
  v4l2_frmivalenum e{};
  e.pixel_format = fourcc;
  e.width = static_cast<std::uint32_t>(mode->width);
  e.height = static_cast<std::uint32_t>(mode->height);
  for (e.index = 0; xioctl(fd, VIDIOC_ENUM_FRAMEINTERVALS, &e) == 0; ++e.index) {
    double lo = 0, hi = 0;
    if (e.type == V4L2_FRMIVAL_TYPE_DISCRETE) {
      lo = hi = fps(e.discrete);
    } else {  // a range of intervals: the longest is the slowest rate
      lo = fps(e.stepwise.max);
      hi = fps(e.stepwise.min);
    }
    mode->min_fps = mode->min_fps > 0 ? std::min(mode->min_fps, lo) : lo;
    mode->max_fps = std::max(mode->max_fps, hi);
    if (e.type != V4L2_FRMIVAL_TYPE_DISCRETE) break;
  }
}

// The sizes of one format: each discrete size, or the two ends of a range.
std::vector<CameraMode> sizes(int fd, std::uint32_t fourcc) {
  std::vector<CameraMode> out;
  v4l2_frmsizeenum e{};
  e.pixel_format = fourcc;
  auto add = [&](std::uint32_t w, std::uint32_t h) {
    CameraMode m;
    m.pixel_format = v4l2util::fourccName(fourcc);
    m.width = static_cast<int>(w);
    m.height = static_cast<int>(h);
    frameRates(fd, fourcc, &m);
    out.push_back(m);
  };
  for (e.index = 0; xioctl(fd, VIDIOC_ENUM_FRAMESIZES, &e) == 0; ++e.index) {
    if (e.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
      add(e.discrete.width, e.discrete.height);
      continue;
    }
    add(e.stepwise.min_width, e.stepwise.min_height);
    add(e.stepwise.max_width, e.stepwise.max_height);
    break;
  }
  if (out.empty()) {  // no size enumeration (v4l2loopback): the current format
    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(fd, VIDIOC_G_FMT, &f) == 0 && f.fmt.pix.pixelformat == fourcc)
      add(f.fmt.pix.width, f.fmt.pix.height);
  }
  return out;
}

// One node, false when it is not a streaming video capture device.
bool describe(const std::string& path, CameraInfo* info) {
  const int fd = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return false;
  v4l2_capability cap{};
  bool ok = xioctl(fd, VIDIOC_QUERYCAP, &cap) == 0;
  const std::uint32_t caps =
      cap.capabilities & V4L2_CAP_DEVICE_CAPS ? cap.device_caps : cap.capabilities;
  ok = ok && (caps & V4L2_CAP_VIDEO_CAPTURE) && (caps & V4L2_CAP_STREAMING);
  if (ok) {
    info->backend = "v4l2";
    info->device = path;
    info->model = reinterpret_cast<const char*>(cap.card);
    info->address = reinterpret_cast<const char*>(cap.bus_info);
    const std::vector<std::uint32_t> offered = v4l2util::captureFormats(fd);
    for (std::uint32_t f : v4l2util::readableFormats()) {
      if (std::find(offered.begin(), offered.end(), f) == offered.end()) continue;
      for (const CameraMode& m : sizes(fd, f)) info->modes.push_back(m);
    }
  }
  ::close(fd);
  return ok;
}

// /dev/videoN, in the order of N.
std::vector<std::string> videoNodes() {
  std::vector<int> numbers;
  if (DIR* d = opendir("/dev")) {
    while (const dirent* e = readdir(d)) {
      char* end = nullptr;
      if (std::strncmp(e->d_name, "video", 5) != 0 || e->d_name[5] == '\0') continue;
      const long n = std::strtol(e->d_name + 5, &end, 10);
      if (*end == '\0' && n >= 0) numbers.push_back(static_cast<int>(n));
    }
    closedir(d);
  }
  std::sort(numbers.begin(), numbers.end());
  std::vector<std::string> out;
  for (int n : numbers) out.push_back("/dev/video" + std::to_string(n));
  return out;
}

}  // namespace

bool listV4l2Cameras(std::vector<CameraInfo>* cameras, std::string* /*why*/) {
  for (const std::string& node : videoNodes()) {
    CameraInfo info;
    if (describe(node, &info)) cameras->push_back(std::move(info));
  }
  return true;
}

}  // namespace gonio::camera
