// Builds the camera a config names, and lists the cameras each backend sees
// (`gonio cameras`). The camera is not started.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "gonio/camera/camera.h"
#include "gonio/camera/camera_config.h"

namespace gonio::camera {

// Null, with the reason in *why (may be null), if the config is invalid.
std::unique_ptr<Camera> makeCamera(const CameraConfig& config, std::string* why = nullptr);

// Every backend name a config may give, built or not, in the order
// `gonio cameras` and `gonio --version` list them.
const std::vector<std::string>& cameraBackends();
// Whether this build has the backend (aravis, v4l2 and libcamera are built
// only when their library was found; the file backends always are).
bool backendBuilt(const std::string& backend);

// One way a camera can stream: a pixel format at a size, and its frame rates.
struct CameraMode {
  std::string pixel_format;  // the backend's own name (Mono8, GREY, YUYV, ...)
  int width = 0, height = 0;
  double min_fps = 0, max_fps = 0;  // 0: not known
};

// A camera a backend found.
struct CameraInfo {
  std::string backend;  // aravis | v4l2 | libcamera
  std::string device;   // what camera.<backend>.device accepts to open it
  std::string model;    // vendor and model, as the camera names itself
  std::string serial;   // empty: not known
  std::string address;  // IP address, bus or node, as the backend knows it
  std::vector<CameraMode> modes;
};

// The cameras `backend` sees now, in *cameras. False with *why when it cannot
// list them (not built, the system refused). An empty list is not an error.
// Aravis' discovery broadcasts on every network interface.
bool listCameras(const std::string& backend, std::vector<CameraInfo>* cameras, std::string* why);

}  // namespace gonio::camera
