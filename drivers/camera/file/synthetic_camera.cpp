#include "synthetic_camera.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "gonio/base/units.h"
#include "gonio/vision/render.h"

namespace gonio::camera {

namespace {
using gonio::base::kDeg;
constexpr std::size_t kMaxRingRenderThreads = 4;  // ring pre-render in start()
}  // namespace

cv::Mat SyntheticCamera::render(double angle_deg, std::uint64_t seed) const {
  const SyntheticConfig& s = config_.synthetic;
  vision::RenderOptions options = s.render;
  options.seed = seed;
  return vision::renderTarget(s.camera, s.target, s.axis.camFromTarget(angle_deg * kDeg), options)
      .image;
}

bool SyntheticCamera::open(std::string* why) {
  const SyntheticConfig& s = config_.synthetic;
  const std::string problem = s.validate();
  if (!problem.empty()) {
    *why = "synthetic camera " + config_.id + ": " + problem;
    return false;
  }
  close();
  if (s.mode == "ring") {
    const double period_s = s.trajectory.periodS();
    const auto n = static_cast<std::size_t>(s.ring_frames);
    ring_.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      ring_angles_deg_.push_back(
          s.trajectory.angleDeg(period_s * static_cast<double>(i) / static_cast<double>(n)));
    // The renderer is pure: render the ring on a few threads (start() only).
    const std::size_t threads = std::clamp<std::size_t>(std::thread::hardware_concurrency(), 1,
                                                        std::min(kMaxRingRenderThreads, n));
    std::vector<std::thread> pool;
    for (std::size_t j = 0; j < threads; ++j) {
      pool.emplace_back([&, j] {
        for (std::size_t i = j; i < n; i += threads)
          ring_[i] = render(ring_angles_deg_[i], s.render.seed + i);
      });
    }
    for (auto& t : pool) t.join();
  }
  return true;
}

void SyntheticCamera::close() {
  ring_.clear();
  ring_angles_deg_.clear();
  ring_next_ = 0;
  cache_.clear();
  index_.clear();
  rendered_ = 0;
}

PacedCamera::Made SyntheticCamera::make(std::int64_t t_mono_ns, Shot* shot, std::string*) {
  const SyntheticConfig& s = config_.synthetic;
  if (s.mode == "ring") {
    shot->image = ring_[ring_next_].clone();  // the frame owns its pixels
    shot->truth_angle_deg = ring_angles_deg_[ring_next_];
    ring_next_ = (ring_next_ + 1) % ring_.size();
    return Made::kFrame;
  }
  const std::int64_t since_start_ns = t_mono_ns - start_mono_ns_;
  const double t_s = s.time_origin == "epoch"
                         ? static_cast<double>(start_wall_ns_ + since_start_ns) * 1e-9
                         : static_cast<double>(since_start_ns) * 1e-9;
  const double angle_deg = s.trajectory.angleDeg(t_s);
  shot->capture_mono_ns = t_mono_ns;
  if (s.mode == "exact") {
    shot->image = render(angle_deg, s.render.seed + rendered_++);
    shot->truth_angle_deg = angle_deg;
    return Made::kFrame;
  }
  // grid
  const std::int64_t key = std::llround(angle_deg / s.grid_step_deg);
  const double grid_deg = static_cast<double>(key) * s.grid_step_deg;
  auto it = index_.find(key);
  if (it != index_.end()) {
    cache_.splice(cache_.end(), cache_, it->second);  // now most recently used
  } else {
    if (static_cast<int>(cache_.size()) >= s.cache_frames) {
      index_.erase(cache_.front().first);
      cache_.pop_front();
    }
    cache_.emplace_back(key, render(grid_deg, s.render.seed + static_cast<std::uint64_t>(key)));
    index_[key] = std::prev(cache_.end());
  }
  shot->image = cache_.back().second.clone();
  shot->truth_angle_deg = grid_deg;
  return Made::kFrame;
}

}  // namespace gonio::camera
