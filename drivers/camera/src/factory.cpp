#include "gonio/camera/factory.h"

#include "../file/folder_camera.h"
#include "../file/synthetic_camera.h"
#include "../file/video_camera.h"
#ifdef GONIO_WITH_ARAVIS
#include "../aravis/aravis_camera.h"
#endif

namespace gonio::camera {

bool aravisBuilt() {
#ifdef GONIO_WITH_ARAVIS
  return true;
#else
  return false;
#endif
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
  return std::make_unique<SyntheticCamera>(config);
}

}  // namespace gonio::camera
