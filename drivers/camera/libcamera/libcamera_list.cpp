// listLibcameraCameras: what `gonio cameras` shows for libcamera.
#include <libcamera/libcamera.h>

#include "libcamera_camera.h"
#include "libcamera_internal.h"

namespace gonio::camera {

namespace lc = libcamera;

namespace {

// The modes of a camera's viewfinder stream (formats gonio converts, each
// with its listed sizes), and its frame-rate range if it reports one.
std::vector<CameraMode> modes(lc::Camera& camera) {
  std::vector<CameraMode> out;
  const auto config = camera.generateConfiguration({lc::StreamRole::Viewfinder});
  if (!config || config->empty()) return out;
  double min_fps = 0, max_fps = 0;
  const auto limits = camera.controls().find(&lc::controls::FrameDurationLimits);
  if (limits != camera.controls().end()) {
    const auto min_us = limits->second.min().get<std::int64_t>();
    const auto max_us = limits->second.max().get<std::int64_t>();
    if (max_us > 0) min_fps = 1e6 / static_cast<double>(max_us);
    if (min_us > 0) max_fps = 1e6 / static_cast<double>(min_us);
  }
  const lc::StreamFormats& formats = config->at(0).formats();
  for (const lc::PixelFormat& f : formats.pixelformats()) {
    if (!libcameraConvertsToGrey(f.fourcc())) continue;
    std::vector<lc::Size> sizes = formats.sizes(f);
    if (sizes.empty()) sizes.push_back(formats.range(f).max);
    for (const lc::Size& s : sizes)
      out.push_back(
          {f.toString(), static_cast<int>(s.width), static_cast<int>(s.height), min_fps, max_fps});
  }
  return out;
}

}  // namespace

bool listLibcameraCameras(std::vector<CameraInfo>* cameras, std::string* why) {
  std::string problem;
  lc::CameraManager* cm = libcameraManager(&problem);
  if (cm == nullptr) {
    if (why) *why = problem;
    return false;
  }
  for (const auto& camera : cm->cameras()) {
    CameraInfo info;
    info.backend = "libcamera";
    info.device = camera->id();
    info.address = camera->id();
    const auto model = camera->properties().get(lc::properties::Model);
    info.model = model ? *model : camera->id();
    info.modes = modes(*camera);
    cameras->push_back(std::move(info));
  }
  return true;
}

}  // namespace gonio::camera
