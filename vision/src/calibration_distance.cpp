#include "gonio/vision/calibration_distance.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace gonio::vision {
namespace {

std::string checkModel(const CameraIntrinsics& c, const char* which) {
  const auto p = c.params();
  for (double x : p)
    if (!std::isfinite(x)) return std::string("camera ") + which + " has a non-finite parameter";
  if (!(c.fx > 0) || !(c.fy > 0))
    return std::string("camera ") + which + " has a non-positive focal length";
  if (c.width <= 0 || c.height <= 0) return std::string("camera ") + which + " has no image size";
  return {};
}

// Lines of sight (normalised, undistorted x/z, y/z) of a grid x grid pixel grid
// from (0, 0) to (width - 1, height - 1) through `c`. Pixels whose unprojection
// does not reproject (beyond the fold of a strong distortion polynomial) are
// skipped: no physical ray lands there.
void appendLinesOfSight(const CameraIntrinsics& c, int grid, std::vector<Eigen::Vector2d>* out) {
  for (int j = 0; j < grid; ++j)
    for (int i = 0; i < grid; ++i) {
      const Eigen::Vector2d uv((c.width - 1) * double(i) / (grid - 1),
                               (c.height - 1) * double(j) / (grid - 1));
      const Eigen::Vector2d n = unprojectToNormalized(c, uv);
      if (!n.allFinite()) continue;
      if ((project(c, {n.x(), n.y(), 1.0}) - uv).norm() > 1e-6) continue;
      out->push_back(n);
    }
}

}  // namespace

CalibrationDistance calibrationDistance(const CameraIntrinsics& a, const CameraIntrinsics& b,
                                        int grid) {
  CalibrationDistance d;
  auto fail = [&](std::string why) {
    d.ok = false;
    d.error = std::move(why);
    d.max_px = d.mean_px = std::numeric_limits<double>::infinity();
    return d;
  };
  if (std::string e = checkModel(a, "a"); !e.empty()) return fail(e);
  if (std::string e = checkModel(b, "b"); !e.empty()) return fail(e);
  if (a.width != b.width || a.height != b.height)
    return fail("the two calibrations are for different image sizes (" + std::to_string(a.width) +
                " x " + std::to_string(a.height) + " and " + std::to_string(b.width) + " x " +
                std::to_string(b.height) + " pixels) and cannot be compared");
  if (grid < 2 || grid > 1000) return fail("grid must be between 2 and 1000 samples per side");

  std::vector<Eigen::Vector2d> rays;
  rays.reserve(2 * grid * grid);
  appendLinesOfSight(a, grid, &rays);
  appendLinesOfSight(b, grid, &rays);
  if (rays.empty()) return fail("no pixel of either image unprojects to a line of sight");

  double sum = 0;
  d.max_px = 0;
  for (const Eigen::Vector2d& n : rays) {
    const Eigen::Vector3d X(n.x(), n.y(), 1.0);
    const double dk = (project(a, X) - project(b, X)).norm();  // Li 2014, eq. 4.38
    d.max_px = std::max(d.max_px, dk);                         // eq. 4.41, infinity norm
    sum += dk;
  }
  d.samples = int(rays.size());
  d.mean_px = sum / d.samples;
  return d;
}

}  // namespace gonio::vision
