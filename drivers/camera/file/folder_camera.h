// A folder of PNG/JPEG images played as a camera: files in byte-wise name order
// (.png, .jpg, .jpeg, any case; other files ignored), decoded to 8-bit grey,
// looped or once. The file list is read in start(); the first image sets the
// size, and a later image of another size counts as undecodable.
#pragma once

#include <string>
#include <vector>

#include "paced_camera.h"

namespace gonio::camera {

class FolderCamera final : public PacedCamera {
 public:
  explicit FolderCamera(const CameraConfig& config) : PacedCamera(config) {}
  ~FolderCamera() override { stop(); }
  int width() const override { return width_; }
  int height() const override { return height_; }

 private:
  bool open(std::string* why) override;
  Made make(std::int64_t t_mono_ns, Shot* shot, std::string* why) override;

  std::vector<std::string> files_;  // full paths, in play order
  std::size_t next_ = 0;            // index into files_
  int width_ = 0, height_ = 0;
  cv::Mat first_;  // the first image, decoded in open()
};

}  // namespace gonio::camera
