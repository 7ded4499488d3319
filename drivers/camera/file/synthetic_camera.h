// A live synthetic scene: the vision renderer draws the board at the angle of
// a trajectory (see SyntheticConfig for the exact / grid / ring modes). The only
// part of drivers/camera that uses gonio::vision.
//
// Frames of the "exact" and "grid" modes are stamped with the instant their
// angle belongs to (the frame's due time, or the time rendering began when as
// fast as possible), so truth_angle_deg = trajectory(t_capture - origin)
// exactly (grid: rounded to the grid). Their wall stamps are derived from the
// pair of clocks read in start(), so they do not follow clock steps mid-run.
// Ring frames are stamped when captured; their angle follows the frame count.
#pragma once

#include <list>
#include <string>
#include <unordered_map>
#include <vector>

#include "paced_camera.h"

namespace gonio::camera {

class SyntheticCamera final : public PacedCamera {
 public:
  explicit SyntheticCamera(const CameraConfig& config) : PacedCamera(config) {}
  ~SyntheticCamera() override { stop(); }
  int width() const override { return config_.synthetic.camera.width; }
  int height() const override { return config_.synthetic.camera.height; }

 private:
  bool open(std::string* why) override;
  Made make(std::int64_t t_mono_ns, Shot* shot, std::string* why) override;
  void close() override;
  cv::Mat render(double angle_deg, std::uint64_t seed) const;

  // ring mode: images and their angles, served in order
  std::vector<cv::Mat> ring_;
  std::vector<double> ring_angles_deg_;
  std::size_t ring_next_ = 0;
  // grid mode: least recently used first; at most cache_frames entries
  std::list<std::pair<std::int64_t, cv::Mat>> cache_;
  std::unordered_map<std::int64_t, std::list<std::pair<std::int64_t, cv::Mat>>::iterator> index_;
  std::uint64_t rendered_ = 0;  // exact mode: seeds the noise of each frame
};

}  // namespace gonio::camera
