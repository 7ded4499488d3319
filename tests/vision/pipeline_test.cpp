// End to end on rendered images: labeled detection of a calibration sequence,
// axis calibration, then unlabeled detection and Algorithm 1 on test frames,
// 40 % of them partly occluded. The goals of issue 2 are the tolerances.
#include <gtest/gtest.h>

#include <random>

#include "gonio/base/units.h"
#include "gonio/vision/angle_estimator.h"
#include "gonio/vision/axis_calibration.h"
#include "gonio/vision/corner_detect.h"
#include "gonio/vision/render.h"
#include "synthetic.h"

using namespace gonio::vision;

namespace {

using gonio::base::kDeg;

struct Outcome {
  int unoccluded = 0, unoccluded_ok = 0, occluded = 0, occluded_ok = 0;
  double max_err_unoccluded_deg = 0, max_err_occluded_deg = 0;
};

Outcome run(const gonio::test::Scene& s, const std::vector<double>& calib_deg, double test_lo,
            double test_hi, bool known_intrinsics, double blur, double noise, uint64_t seed) {
  const AxisCalibration& truth = s.truth;
  std::mt19937_64 rng(seed);
  std::vector<LabeledView> views;
  for (size_t i = 0; i < calib_deg.size(); ++i) {
    RenderOptions ro;
    ro.blur_sigma_px = blur;
    ro.noise_sigma_grey = noise;
    ro.seed = seed * 100 + i;
    const RenderedFrame f =
        renderTarget(truth.camera, truth.target, truth.axis.camFromTarget(calib_deg[i] * kDeg), ro);
    std::string why;
    const auto board = detectBoardLabeled(f.image, truth.target, &why);
    EXPECT_TRUE(board.has_value()) << "calibration frame " << i << ": " << why;
    if (!board) continue;
    views.push_back({"c" + std::to_string(i), board->ids, board->uv});
  }
  AxisCalibrationOptions o;
  if (known_intrinsics) o.intrinsics = truth.camera;
  const AxisCalibrationResult cal =
      calibrateAxis(truth.target, views, truth.camera.width, truth.camera.height, o);
  EXPECT_TRUE(cal.ok) << cal.error;
  Outcome out;
  if (!cal.ok) return out;
  // The reference is calib_deg[0]; the estimate's sign convention is canonical
  // and the scenes' truth is canonical too.
  const AngleEstimator est(cal.calibration);
  std::uniform_real_distribution<double> U(test_lo, test_hi);
  for (int k = 0; k < 20; ++k) {
    const double th = U(rng);
    const bool occluded = k % 5 < 2;  // 40 %
    RenderOptions ro;
    ro.blur_sigma_px = blur;
    ro.noise_sigma_grey = noise;
    ro.exposure = 0.75 + 0.5 * (k % 3) / 2.0;
    ro.seed = seed * 1000 + k;
    const Eigen::Isometry3d T = truth.axis.camFromTarget(th * kDeg);
    if (occluded) {
      std::vector<Eigen::Vector2d> board;
      for (const auto& X : truth.target.points()) board.push_back(project(truth.camera, T * X));
      ro.occluders.push_back(randomOccluder(board, 0.3, seed * 7 + k));
    }
    const RenderedFrame f = renderTarget(truth.camera, truth.target, T, ro);
    std::vector<Eigen::Vector2d> uv;
    for (const Corner& c : detectCorners(f.image)) uv.push_back(c.uv);
    const AngleResult r = est.estimate(uv);
    const double err = std::abs(wrapAngle(r.theta_rad - (th - calib_deg[0]) * kDeg)) / kDeg;
    if (occluded) {
      ++out.occluded;
      if (r.ok())
        ++out.occluded_ok, out.max_err_occluded_deg = std::max(out.max_err_occluded_deg, err);
    } else {
      ++out.unoccluded;
      if (r.ok())
        ++out.unoccluded_ok, out.max_err_unoccluded_deg = std::max(out.max_err_unoccluded_deg, err);
    }
  }
  return out;
}

void expectGoals(const Outcome& o) {
  EXPECT_EQ(o.unoccluded_ok, o.unoccluded);
  EXPECT_GE(o.occluded_ok, 0.85 * o.occluded);
  EXPECT_LE(o.max_err_unoccluded_deg, 0.02);
  EXPECT_LE(o.max_err_occluded_deg, 0.04);
}

}  // namespace

TEST(Pipeline, BoardInThePlaneOfRotationOverTheWholeTurn) {
  const auto s = gonio::test::inPlaneScene();
  // Intrinsics cannot come from this sequence (every view has the same plane
  // orientation), so they are given, as a user would from `calibrate intrinsics`.
  const Outcome o =
      run(s, {0, 40, 80, 120, 160, -160, -120, -80, -40, -10}, -180, 180, true, 0.9, 2.0, 1);
  expectGoals(o);
}

TEST(Pipeline, ObliqueRudderWithIntrinsicsFromTheSequence) {
  const auto s = gonio::test::obliqueScene();
  const Outcome o =
      run(s, {0, -35, -25, -15, -5, 10, 20, 30, 36, -30, 25}, -35, 36, false, 1.1, 2.5, 2);
  expectGoals(o);
}

TEST(Pipeline, DongPlacementSharpAndBright) {
  const auto s = gonio::test::dongScene();
  const Outcome o = run(s, {0, 9, 18, 27, 36, 45, 54, 63, 72, 81, 88}, 2, 88, false, 0.5, 1.0, 3);
  expectGoals(o);
}
