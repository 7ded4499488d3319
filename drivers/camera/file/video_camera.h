// A video file played as a camera through cv::VideoCapture (any container and
// codec OpenCV's videoio reads: e.g. MJPG in .avi without FFmpeg), frames
// converted to 8-bit grey, looped (the file is reopened at its end) or once.
#pragma once

#include <opencv2/videoio.hpp>
#include <string>

#include "paced_camera.h"

namespace gonio::camera {

class VideoCamera final : public PacedCamera {
 public:
  explicit VideoCamera(const CameraConfig& config) : PacedCamera(config) {}
  ~VideoCamera() override { stop(); }
  int width() const override { return width_; }
  int height() const override { return height_; }

 private:
  bool open(std::string* why) override;
  Made make(std::int64_t t_mono_ns, Shot* shot, std::string* why) override;
  void close() override { capture_.release(); }
  // Reads one frame as grey; false at the end of the file (or a read failure).
  bool read(cv::Mat* grey);

  cv::VideoCapture capture_;
  cv::Mat first_;  // the first frame, read in open()
  std::uint64_t frames_in_pass_ = 0;
  int width_ = 0, height_ = 0;
};

}  // namespace gonio::camera
