#include "folder_camera.h"

#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <system_error>

namespace gonio::camera {

namespace fs = std::filesystem;

namespace {

bool isImageName(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg";
}

// 8-bit grey, or empty with *why naming the file.
cv::Mat decode(const std::string& path, std::string* why) {
  cv::Mat m;
  try {
    m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    *why = "cannot decode image " + path + ": " + e.what();
    return {};
  }
  if (m.empty()) *why = "cannot decode image " + path + " (not a readable PNG or JPEG)";
  return m;
}

}  // namespace

bool FolderCamera::open(std::string* why) {
  files_.clear();
  next_ = 0;
  const fs::path dir(config_.path);
  std::error_code ec;
  if (!fs::exists(dir, ec)) {
    *why = "image folder " + config_.path + " does not exist";
    return false;
  }
  if (!fs::is_directory(dir, ec)) {
    *why = "image folder " + config_.path + " is not a folder";
    return false;
  }
  fs::directory_iterator it(dir, ec);
  if (ec) {
    *why = "cannot read image folder " + config_.path + ": " + ec.message();
    return false;
  }
  for (const auto& entry : it) {
    std::error_code fe;
    if (entry.is_regular_file(fe) && isImageName(entry.path()))
      files_.push_back(entry.path().string());
  }
  std::sort(files_.begin(), files_.end());  // byte-wise, as the gonio command line does
  if (files_.empty()) {
    *why = "image folder " + config_.path + " holds no PNG or JPEG images (.png, .jpg, .jpeg)";
    return false;
  }
  // The first readable image sets the size (skipping undecodable ones if allowed).
  for (; next_ < files_.size(); ++next_) {
    std::string err;
    first_ = decode(files_[next_], &err);
    if (!first_.empty()) break;
    if (!config_.skip_unreadable_files) {
      *why = err;
      return false;
    }
    noteSkippedFile();
  }
  if (first_.empty()) {
    *why = "image folder " + config_.path + " holds no decodable image";
    return false;
  }
  width_ = first_.cols;
  height_ = first_.rows;
  return true;
}

PacedCamera::Made FolderCamera::make(std::int64_t, Shot* shot, std::string* why) {
  // At most one pass over the list per frame: a looped folder whose every
  // file has become unreadable ends in an error, not a spin.
  for (std::size_t tries = 0; tries <= files_.size(); ++tries) {
    if (next_ >= files_.size()) {
      if (!config_.loop) return Made::kEnd;
      next_ = 0;
    }
    const std::string& path = files_[next_++];
    std::string err;
    cv::Mat m;
    if (!first_.empty()) {
      m = std::move(first_);  // decoded in open()
      first_ = cv::Mat();
    } else {
      m = decode(path, &err);
      if (!m.empty() && (m.cols != width_ || m.rows != height_)) {
        err = "image " + path + " is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
              ", the folder's first image is " + std::to_string(width_) + "x" +
              std::to_string(height_);
        m = cv::Mat();
      }
    }
    if (!m.empty()) {
      shot->image = std::move(m);
      return Made::kFrame;
    }
    if (!config_.skip_unreadable_files) {
      *why = err;
      return Made::kError;
    }
    noteSkippedFile();
  }
  *why = "image folder " + config_.path + ": no image could be decoded in a whole pass";
  return Made::kError;
}

}  // namespace gonio::camera
