#include "gonio/vision/tracker.h"

#include <algorithm>
#include <limits>

namespace gonio::vision {

std::string TrackerOptions::validate() const {
  if (!(search_fraction > 0 && search_fraction < 0.5))
    return "search_fraction must be in (0, 0.5): beyond half the spacing a corner can snap to its "
           "neighbour";
  if (!(min_tracked_fraction > 0 && min_tracked_fraction <= 1))
    return "min_tracked_fraction must be in (0, 1]";
  if (image_margin_px < 0) return "image_margin_px must not be negative";
  return detector.validate();
}

namespace {
// Smallest predicted grid spacing: it bounds the search radius.
double smallestSpacing(const Target& t, const std::vector<Eigen::Vector2d>& pred) {
  double spacing = std::numeric_limits<double>::infinity();
  for (int id = 0; id < t.numPoints(); ++id) {
    if (id % t.cols + 1 < t.cols) spacing = std::min(spacing, (pred[id + 1] - pred[id]).norm());
    if (id + t.cols < t.numPoints())
      spacing = std::min(spacing, (pred[id + t.cols] - pred[id]).norm());
  }
  return spacing;
}
}  // namespace

TrackedCorners trackCorners(const AngleEstimator& est, const cv::Mat& gray, double theta0,
                            const TrackerOptions& options) {
  TrackedCorners out;
  const std::vector<Eigen::Vector2d> pred = est.predict(theta0);
  const double spacing = smallestSpacing(est.calibration().target, pred);
  if (!std::isfinite(spacing)) return out;
  std::vector<Eigen::Vector2d> seeds;
  std::vector<int> seed_ids;
  const double m = options.image_margin_px;
  for (int id = 0; id < static_cast<int>(pred.size()); ++id) {
    const Eigen::Vector2d& p = pred[id];
    if (p.x() < m || p.y() < m || p.x() > gray.cols - 1 - m || p.y() > gray.rows - 1 - m) continue;
    seeds.push_back(p);
    seed_ids.push_back(id);
  }
  out.predicted = static_cast<int>(seeds.size());
  if (seeds.empty()) return out;
  std::vector<bool> ok;
  const std::vector<Eigen::Vector2d> refined =
      refineCorners(gray, seeds, options.search_fraction * spacing, &ok, options.detector);
  for (size_t k = 0; k < refined.size(); ++k)
    if (ok[k]) out.uv.push_back(refined[k]), out.ids.push_back(seed_ids[k]);
  return out;
}

}  // namespace gonio::vision
