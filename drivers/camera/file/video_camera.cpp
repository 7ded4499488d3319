#include "video_camera.h"

#include <filesystem>
#include <opencv2/imgproc.hpp>

namespace gonio::camera {

bool VideoCamera::read(cv::Mat* grey) {
  cv::Mat m;
  try {
    if (!capture_.read(m) || m.empty()) return false;
  } catch (const cv::Exception&) {
    return false;
  }
  if (m.channels() == 3)
    cv::cvtColor(m, *grey, cv::COLOR_BGR2GRAY);
  else if (m.channels() == 4)
    cv::cvtColor(m, *grey, cv::COLOR_BGRA2GRAY);
  else
    *grey = m.clone();  // the capture may reuse its buffer
  if (grey->depth() != CV_8U) grey->convertTo(*grey, CV_8U);
  return true;
}

bool VideoCamera::open(std::string* why) {
  std::error_code ec;
  if (!std::filesystem::exists(config_.path, ec)) {
    *why = "video file " + config_.path + " does not exist";
    return false;
  }
  if (std::filesystem::is_directory(config_.path, ec)) {
    *why = "video file " + config_.path + " is a folder (use backend folder for images)";
    return false;
  }
  bool opened = false;
  try {
    opened = capture_.open(config_.path);
  } catch (const cv::Exception& e) {
    *why = "cannot open video file " + config_.path + ": " + e.what();
    return false;
  }
  if (!opened) {
    *why = "cannot open video file " + config_.path +
           " (no OpenCV video backend reads this container or codec)";
    return false;
  }
  if (!read(&first_)) {
    *why = "video file " + config_.path + " holds no readable frame";
    capture_.release();
    return false;
  }
  width_ = first_.cols;
  height_ = first_.rows;
  frames_in_pass_ = 0;
  return true;
}

PacedCamera::Made VideoCamera::make(std::int64_t, Shot* shot, std::string* why) {
  cv::Mat m;
  if (!first_.empty()) {
    m = std::move(first_);
    first_ = cv::Mat();
  } else if (!read(&m)) {
    if (!config_.loop) return Made::kEnd;
    if (frames_in_pass_ == 0 || !capture_.open(config_.path) || !read(&m)) {
      *why = "video file " + config_.path + ": cannot read it again from the start";
      return Made::kError;
    }
    frames_in_pass_ = 0;
  }
  if (m.cols != width_ || m.rows != height_) {
    *why = "video file " + config_.path + " changed its frame size to " + std::to_string(m.cols) +
           "x" + std::to_string(m.rows);
    return Made::kError;
  }
  ++frames_in_pass_;
  shot->image = std::move(m);
  return Made::kFrame;
}

}  // namespace gonio::camera
