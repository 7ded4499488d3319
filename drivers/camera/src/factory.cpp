#include "gonio/camera/factory.h"

#include <algorithm>

#include "../file/folder_camera.h"
#include "../file/synthetic_camera.h"
#include "../file/video_camera.h"
#ifdef GONIO_WITH_ARAVIS
#include "../aravis/aravis_camera.h"
#endif
#ifdef GONIO_WITH_V4L2
#include "../v4l2/v4l2_camera.h"
#endif
#ifdef GONIO_WITH_LIBCAMERA
#include "../libcamera/libcamera_camera.h"
#endif

namespace gonio::camera {

const std::vector<std::string>& cameraBackends() {
  static const std::vector<std::string> kNames = {"synthetic", "folder", "video",
                                                  "aravis",    "v4l2",   "libcamera"};
  return kNames;
}

bool backendBuilt(const std::string& backend) {
  if (backend == "synthetic" || backend == "folder" || backend == "video") return true;
#ifdef GONIO_WITH_ARAVIS
  if (backend == "aravis") return true;
#endif
#ifdef GONIO_WITH_V4L2
  if (backend == "v4l2") return true;
#endif
#ifdef GONIO_WITH_LIBCAMERA
  if (backend == "libcamera") return true;
#endif
  return false;
}

std::unique_ptr<Camera> makeCamera(const CameraConfig& config, std::string* why) {
  const std::string problem = config.validate();
  if (!problem.empty()) {
    if (why) *why = "camera " + config.id + ": " + problem;
    return nullptr;
  }
  if (config.backend == "folder") return std::make_unique<FolderCamera>(config);
  if (config.backend == "video") return std::make_unique<VideoCamera>(config);
#ifdef GONIO_WITH_ARAVIS
  if (config.backend == "aravis") return std::make_unique<AravisCamera>(config);
#endif
#ifdef GONIO_WITH_V4L2
  if (config.backend == "v4l2") return std::make_unique<V4l2Camera>(config);
#endif
#ifdef GONIO_WITH_LIBCAMERA
  if (config.backend == "libcamera") return std::make_unique<LibcameraCamera>(config);
#endif
  return std::make_unique<SyntheticCamera>(config);
}

bool listCameras(const std::string& backend, std::vector<CameraInfo>* cameras, std::string* why) {
  cameras->clear();
  if (std::find(cameraBackends().begin(), cameraBackends().end(), backend) ==
      cameraBackends().end()) {
    if (why) *why = "no camera backend is called '" + backend + "'";
    return false;
  }
  if (!backendBuilt(backend)) {
    if (why) *why = backend + ": this build does not have it";
    return false;
  }
#ifdef GONIO_WITH_ARAVIS
  if (backend == "aravis") return listAravisCameras(cameras, why);
#endif
#ifdef GONIO_WITH_V4L2
  if (backend == "v4l2") return listV4l2Cameras(cameras, why);
#endif
#ifdef GONIO_WITH_LIBCAMERA
  if (backend == "libcamera") return listLibcameraCameras(cameras, why);
#endif
  return true;  // the file backends have nothing to discover
}

}  // namespace gonio::camera
