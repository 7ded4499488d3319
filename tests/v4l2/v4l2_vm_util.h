// Helpers for the V4L2 VM test: find vivid's capture node, press and set its
// controls through a second file descriptor, load the frames rendered on the host.
#pragma once

#include <dirent.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cctype>
#include <cstdlib>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

namespace gonio::test {

// The node whose sysfs name is `name` ("vivid-000-vid-cap"), empty if none.
inline std::string nodeNamed(const std::string& name) {
  std::string found;
  if (DIR* d = opendir("/sys/class/video4linux")) {
    while (const dirent* e = readdir(d)) {
      std::ifstream f(std::string("/sys/class/video4linux/") + e->d_name + "/name");
      std::string n;
      if (std::getline(f, n) && n == name) found = std::string("/dev/") + e->d_name;
    }
    closedir(d);
  }
  return found;
}

// A control's name as v4l2-ctl prints it: lower case, '_' for the rest.
inline std::string controlKey(const char* name) {
  std::string s;
  for (const char* p = name; *p; ++p)
    s += std::isalnum(static_cast<unsigned char>(*p))
             ? static_cast<char>(std::tolower(static_cast<unsigned char>(*p)))
             : '_';
  return s;
}

// Sets (or, for a button, presses) the control called `key` on `device`
// through a file descriptor of its own, closed again at once. False if the
// device has no such control or refuses the value.
inline bool setControl(const std::string& device, const std::string& key, int value,
                       int* read_back = nullptr) {
  const int fd = ::open(device.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return false;
  bool ok = false;
  v4l2_queryctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
  while (!ok && ioctl(fd, VIDIOC_QUERYCTRL, &q) == 0) {
    if (controlKey(reinterpret_cast<const char*>(q.name)) == key) {
      v4l2_control c{q.id, value};
      ok = read_back ? ioctl(fd, VIDIOC_G_CTRL, &c) == 0 : ioctl(fd, VIDIOC_S_CTRL, &c) == 0;
      if (read_back) *read_back = c.value;
      break;
    }
    q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
  }
  ::close(fd);
  return ok;
}

inline bool getControl(const std::string& device, const std::string& key, int* value) {
  return setControl(device, key, 0, value);
}

// The frames v4l2_render_frames left in $GONIO_V4L2_FRAMES.
struct RenderedFrames {
  std::vector<double> angles_deg;
  std::vector<cv::Mat> grey;                     // frame-K.pgm
  std::vector<std::vector<unsigned char>> jpeg;  // frame-K.jpg, as written
  std::string problem;                           // empty: loaded
};

inline RenderedFrames loadRenderedFrames() {
  RenderedFrames r;
  const char* dir = std::getenv("GONIO_V4L2_FRAMES");
  if (dir == nullptr) {
    r.problem = "GONIO_V4L2_FRAMES is not set (tests/v4l2/run_in_vm.sh renders them)";
    return r;
  }
  std::ifstream angles(std::string(dir) + "/angles.txt");
  int k = 0;
  double a = 0;
  while (angles >> k >> a) {
    const std::string base = std::string(dir) + "/frame-" + std::to_string(k);
    std::ifstream j(base + ".jpg", std::ios::binary);
    r.angles_deg.push_back(a);
    r.grey.push_back(cv::imread(base + ".pgm", cv::IMREAD_GRAYSCALE));
    r.jpeg.emplace_back(std::istreambuf_iterator<char>(j), std::istreambuf_iterator<char>());
    if (r.grey.back().empty() || r.jpeg.back().empty()) r.problem = "cannot read " + base;
  }
  if (r.angles_deg.empty()) r.problem = std::string("no frames in ") + dir;
  return r;
}

}  // namespace gonio::test
