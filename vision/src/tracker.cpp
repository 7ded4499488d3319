#include "gonio/vision/tracker.h"

#include <algorithm>
#include <limits>

namespace gonio::vision {

std::string TrackerOptions::validate() const {
  if (!(search_fraction > 0 && search_fraction < 0.5))
    return "search_fraction must be in (0, 0.5): beyond half the spacing a corner can snap to its neighbour";
  if (!(min_tracked_fraction > 0 && min_tracked_fraction <= 1))
    return "min_tracked_fraction must be in (0, 1]";
  if (image_margin_px < 0) return "image_margin_px must not be negative";
  return detector.validate();
}

AngleTracker::AngleTracker(const AxisCalibration& calibration,
                           const AngleEstimatorOptions& estimator, const TrackerOptions& options)
    : est_(calibration, estimator), options_(options) {}

AngleTracker::Output AngleTracker::process(const cv::Mat& gray, std::optional<double> expected) {
  Output out;
  if (locked_) {
    const double theta0 = expected.value_or(last_theta_);
    const std::vector<Eigen::Vector2d> pred = est_.predict(theta0);
    const Target& t = est_.calibration().target;
    // Smallest predicted grid spacing bounds the search radius.
    double spacing = std::numeric_limits<double>::infinity();
    for (int id = 0; id < t.numPoints(); ++id) {
      if (id % t.cols + 1 < t.cols) spacing = std::min(spacing, (pred[id + 1] - pred[id]).norm());
      if (id + t.cols < t.numPoints()) spacing = std::min(spacing, (pred[id + t.cols] - pred[id]).norm());
    }
    std::vector<Eigen::Vector2d> seeds;
    std::vector<int> seed_ids;
    const double m = options_.image_margin_px;
    for (int id = 0; id < t.numPoints(); ++id) {
      const Eigen::Vector2d& p = pred[id];
      if (p.x() < m || p.y() < m || p.x() > gray.cols - 1 - m || p.y() > gray.rows - 1 - m) continue;
      seeds.push_back(p);
      seed_ids.push_back(id);
    }
    if (!seeds.empty() && std::isfinite(spacing)) {
      std::vector<bool> ok;
      const std::vector<Eigen::Vector2d> refined =
          refineCorners(gray, seeds, options_.search_fraction * spacing, &ok, options_.detector);
      std::vector<Eigen::Vector2d> uv;
      std::vector<int> ids;
      for (size_t k = 0; k < refined.size(); ++k)
        if (ok[k]) uv.push_back(refined[k]), ids.push_back(seed_ids[k]);
      if (uv.size() >= options_.min_tracked_fraction * seeds.size()) {
        AngleResult r = est_.gate(est_.refine(uv, ids, theta0), uv);
        if (r.ok()) {
          last_theta_ = r.theta_rad;
          out.result = std::move(r);
          out.tracked = true;
          return out;
        }
      }
    }
    locked_ = false;  // lost: full detection below
  }
  std::vector<Eigen::Vector2d> uv;
  for (const Corner& c : detectCorners(gray, options_.detector)) uv.push_back(c.uv);
  out.result = est_.estimate(uv);
  if (out.result.ok()) {
    locked_ = true;
    last_theta_ = out.result.theta_rad;
  }
  return out;
}

}  // namespace gonio::vision
