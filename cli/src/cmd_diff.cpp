// `gonio diff`: how far apart two calibrations put the image points.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "command.h"
#include "gonio/base/units.h"
#include "gonio/io/calibration_file.h"
#include "gonio/vision/calibration_distance.h"

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary

namespace {

using gonio::base::kRadToDeg;

// Corner distance under one relabeling of B's grid: the largest and the
// summed distance (px) between where A and B put the target's corners, over
// 91 angles in lo..hi deg, where A sees them in the image.
struct CornerDistance {
  double max_px = 0, sum_px = 0;
  int n = 0;
};

CornerDistance cornerDistance(const CalibrationFile& ca, const CalibrationFile& cb,
                              const std::vector<int>& relabel, double lo, double hi) {
  CornerDistance d;
  const vision::Target& t = ca.target;
  constexpr int kSteps = 90;
  for (int k = 0; k <= kSteps; ++k) {
    const double theta = (lo + k * (hi - lo) / kSteps) / kRadToDeg;
    const Eigen::Isometry3d A = ca.axis.camFromTarget(theta), B = cb.axis.camFromTarget(theta);
    for (int id = 0; id < t.numPoints(); ++id) {
      const Eigen::Vector3d xa = A * t.point(id), xb = B * t.point(relabel[id]);
      if (xa.z() <= 0 || xb.z() <= 0) continue;
      const Eigen::Vector2d ua = vision::project(ca.camera, xa);
      if (ua.x() < 0 || ua.y() < 0 || ua.x() > ca.camera.width - 1 || ua.y() > ca.camera.height - 1)
        continue;
      const double dist = (vision::project(cb.camera, xb) - ua).norm();
      d.max_px = std::max(d.max_px, dist);
      d.sum_px += dist;
      ++d.n;
    }
  }
  return d;
}

// The second line of `gonio diff` for two axis files of the same target.
void printAxisDistance(const CalibrationFile& ca, const CalibrationFile& cb) {
  const auto& ta = ca.target;
  const auto& tb = cb.target;
  if (ta.cols != tb.cols || ta.rows != tb.rows || ta.square_mm != tb.square_mm) {
    std::printf("axis: not compared (the targets differ)\n");
    return;
  }
  // Where the two models put the target's corners, over A's calibration range.
  double lo = -180, hi = 180;
  if (!ca.frame_angles_deg.empty()) {
    lo = *std::min_element(ca.frame_angles_deg.begin(), ca.frame_angles_deg.end());
    hi = *std::max_element(ca.frame_angles_deg.begin(), ca.frame_angles_deg.end());
  }
  // The two calibrations may number the corners from different ends (the
  // detector's choice for the reference frame), so compare under the
  // relabeling of the grid that fits best.
  double best_max = 0, best_mean = -1;
  for (const auto& relabel : ta.symmetries()) {
    const CornerDistance d = cornerDistance(ca, cb, relabel.map, lo, hi);
    if (d.n > 0 && (best_mean < 0 || d.sum_px / d.n < best_mean)) {
      best_mean = d.sum_px / d.n;
      best_max = d.max_px;
    }
  }
  if (best_mean >= 0)
    std::printf(
        "axis: %.6f px max, %.6f px mean between the predicted corners over %.2f..%.2f deg\n",
        best_max, best_mean, lo, hi);
}

std::optional<Failure> cmdDiff(const std::string& a, const std::string& b, int grid) {
  if (grid < 2 || grid > 1000) return usage("--grid must be in 2..1000");
  auto ca = readCalibrationFile(a);
  if (!ca) return input(ca.error());
  auto cb = readCalibrationFile(b);
  if (!cb) return input(cb.error());
  if (ca->camera.width != cb->camera.width || ca->camera.height != cb->camera.height)
    return input(a + " and " + b + ": image sizes differ (" + std::to_string(ca->camera.width) +
                 "x" + std::to_string(ca->camera.height) + " vs " +
                 std::to_string(cb->camera.width) + "x" + std::to_string(cb->camera.height) + ")");
  const auto d = vision::calibrationDistance(ca->camera, cb->camera, grid);
  std::printf("%.6f px  (D-bar: max over a %dx%d grid; mean %.6f px)\n", d.max_px, grid, grid,
              d.mean_px);
  if (ca->has_axis && cb->has_axis) printAxisDistance(ca.value(), cb.value());
  return std::nullopt;
}

}  // namespace

Command addDiffCommand(CLI::App& app) {
  struct Args {
    std::string a, b;
    int grid = 20;
  };
  auto args = std::make_shared<Args>();
  auto* di =
      app.add_subcommand("diff", "distance D-bar between two calibrations (Li 2014), pixels");
  di->add_option("a", args->a, "first calibration file")->required();
  di->add_option("b", args->b, "second calibration file")->required();
  di->add_option("--grid", args->grid, "samples per image side");
  return {di, [args](Console&) { return cmdDiff(args->a, args->b, args->grid); }};
}

}  // namespace gonio::cli
