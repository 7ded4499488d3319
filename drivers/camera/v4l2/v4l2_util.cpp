#include "v4l2_util.h"

#include <errno.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>

namespace gonio::camera::v4l2util {

int xioctl(int fd, unsigned long request, void* arg) {
  int r = 0;
  do {
    r = ioctl(fd, request, arg);
  } while (r == -1 && errno == EINTR);
  return r;
}

std::string fourccName(std::uint32_t f) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((f >> (8 * i)) & 0xff);
    s += c >= 0x20 && c < 0x7f ? c : '?';
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

std::vector<std::uint32_t> captureFormats(int fd) {
  std::vector<std::uint32_t> out;
  v4l2_fmtdesc d{};
  d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  for (d.index = 0; xioctl(fd, VIDIOC_ENUM_FMT, &d) == 0; ++d.index) out.push_back(d.pixelformat);
  return out;
}

std::string formatList(const std::vector<std::uint32_t>& formats) {
  std::string s;
  for (std::uint32_t f : formats) s += (s.empty() ? "" : ", ") + fourccName(f);
  return s.empty() ? "none" : s;
}

bool hasControl(int fd, std::uint32_t id) {
  v4l2_queryctrl q{};
  q.id = id;
  return xioctl(fd, VIDIOC_QUERYCTRL, &q) == 0 && !(q.flags & V4L2_CTRL_FLAG_DISABLED);
}

const std::vector<std::uint32_t>& readableFormats() {
  static const std::vector<std::uint32_t> kFormats = {
      V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_Y16,   V4L2_PIX_FMT_Y12, V4L2_PIX_FMT_Y10,
      V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_JPEG};
  return kFormats;
}

}  // namespace gonio::camera::v4l2util
