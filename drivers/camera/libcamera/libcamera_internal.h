// What libcamera_camera.cpp and libcamera_list.cpp share (not installed).
#pragma once

#include <cstdint>
#include <string>

namespace libcamera {
class CameraManager;
}  // namespace libcamera

namespace gonio::camera {

// The process' one CameraManager, started on first use; null with *why if it
// does not start.
libcamera::CameraManager* libcameraManager(std::string* why);
// Whether the backend converts this pixel format (a fourcc) to grey.
bool libcameraConvertsToGrey(std::uint32_t fourcc);

}  // namespace gonio::camera
