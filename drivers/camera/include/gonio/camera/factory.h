// Builds the camera a config names. The camera is not started.
#pragma once

#include <memory>
#include <string>

#include "gonio/camera/camera.h"
#include "gonio/camera/camera_config.h"

namespace gonio::camera {

// Null, with the reason in *why (may be null), if the config is invalid.
std::unique_ptr<Camera> makeCamera(const CameraConfig& config, std::string* why = nullptr);

}  // namespace gonio::camera
