// Small helpers over the V4L2 ioctls, shared by the camera and its discovery.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace gonio::camera::v4l2util {

// ioctl, retried while a signal interrupts it; 0 or -1 with errno.
int xioctl(int fd, unsigned long request, void* arg);
// "GREY", "YUYV", "Y10" (trailing blanks dropped); non-printable bytes as '?'.
std::string fourccName(std::uint32_t fourcc);
// The pixel formats the node offers for single-planar video capture.
std::vector<std::uint32_t> captureFormats(int fd);
std::string formatList(const std::vector<std::uint32_t>& formats);  // "GREY, YUYV" or "none"
bool hasControl(int fd, std::uint32_t id);
// The fourccs the camera reads (GREY, Y16, Y12, Y10, YUYV, MJPG, JPEG), in the
// order an empty pixel_format tries them.
const std::vector<std::uint32_t>& readableFormats();

}  // namespace gonio::camera::v4l2util
