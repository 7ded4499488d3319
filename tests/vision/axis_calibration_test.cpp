#include "gonio/vision/axis_calibration.h"

#include <gtest/gtest.h>

#include "gonio/base/units.h"
#include "synthetic.h"

using namespace gonio::vision;
using gonio::test::noisyView;
using gonio::test::Scene;

namespace {

using gonio::base::kDeg;

std::vector<LabeledView> sequence(const Scene& s, const std::vector<double>& angles_deg,
                                  double sigma, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<LabeledView> v;
  for (size_t i = 0; i < angles_deg.size(); ++i)
    v.push_back(noisyView(s.truth, angles_deg[i] * kDeg, sigma, rng, "f" + std::to_string(i)));
  return v;
}

// Largest pixel distance between the two models' projections of the target
// over the given angles: geometry comparison independent of parametrisation.
// `sign` = -1 where the estimate's canonical axis direction is opposite the truth's.
double modelDistancePx(const AxisCalibration& a, const AxisCalibration& b, double from_deg,
                       double to_deg, double sign = 1) {
  double worst = 0;
  for (double th = from_deg; th <= to_deg; th += 5) {
    const auto Ta = a.axis.camFromTarget(sign * th * kDeg), Tb = b.axis.camFromTarget(th * kDeg);
    for (const auto& X : a.target.points())
      worst = std::max(worst, (project(a.camera, Ta * X) - project(b.camera, Tb * X)).norm());
  }
  return worst;
}

}  // namespace

TEST(AxisCalibration, SyntheticScenesAreInView) {
  for (const Scene& s :
       {gonio::test::dongScene(), gonio::test::inPlaneScene(), gonio::test::obliqueScene()}) {
    std::vector<Eigen::Vector2d> uv;
    EXPECT_TRUE(gonio::test::projectAll(s.truth, 0.0, &uv));
    EXPECT_TRUE(gonio::test::projectAll(s.truth, 30 * kDeg, &uv));
  }
}

TEST(AxisCalibration, NoiseFreeRecoversGeometryExactly) {
  const Scene s = gonio::test::dongScene();
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  const auto views = sequence(s, {0, 12, 27, 41, 55, 68, 80}, 0.0, 1);
  const AxisCalibrationResult r = calibrateAxis(s.truth.target, views, 640, 480, o);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_LT(r.rms_px, 1e-6);
  EXPECT_LT(modelDistancePx(r.calibration, s.truth, 0, 90), 1e-5);
  // The angle convention: canonical direction may negate the truth's angles.
  const double sign = r.theta_rad[1] * 12 > 0 ? 1 : -1;
  const double expected[] = {0, 12, 27, 41, 55, 68, 80};
  for (size_t i = 0; i < views.size(); ++i)
    EXPECT_NEAR(sign * r.theta_rad[i] / kDeg, expected[i], 1e-6);
}

TEST(AxisCalibration, PositiveAnglesAreCounterClockwiseSeenFromCamera) {
  const Scene s = gonio::test::inPlaneScene();  // truth Z_w points at the camera
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  const auto views = sequence(s, {0, 20, 45, 70}, 0.0, 1);
  const AxisCalibrationResult r = calibrateAxis(s.truth.target, views, 640, 480, o);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_NEAR(r.theta_rad[2] / kDeg, 45, 1e-6);
  // Axis direction points towards the camera.
  EXPECT_LT(r.calibration.axis.axisDirectionInCamera().z(), 0);
  EXPECT_EQ(r.direction.rule, AxisDirectionRule::kTowardsCamera);
}

TEST(AxisCalibration, RecoversFromNoisyPointsWithinReportedUncertainty) {
  const Scene s = gonio::test::obliqueScene();
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  const std::vector<double> angles = {0, -30, -20, -10, 5, 15, 25, 35};
  const auto views = sequence(s, angles, 0.5, 7);
  const AxisCalibrationResult r = calibrateAxis(s.truth.target, views, 640, 480, o);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_NEAR(r.rms_px, 0.5 * std::sqrt(2.0), 0.08);  // RMS of the 2-D residual norm
  const double sign = 1;  // the truth's axis is up in the image, as the rule wants
  for (size_t i = 1; i < angles.size(); ++i) {
    ASSERT_GT(r.theta_stddev_rad[i], 0);
    EXPECT_LT(std::abs(sign * r.theta_rad[i] - angles[i] * kDeg), 4.5 * r.theta_stddev_rad[i])
        << "view " << i;
  }
  EXPECT_LT(modelDistancePx(r.calibration, s.truth, -30, 35, sign), 0.5);
}

TEST(AxisCalibration, EstimatesIntrinsicsFromTheSequenceAlone) {
  const Scene s = gonio::test::dongScene();
  const std::vector<double> angles = {0, 9, 18, 27, 36, 45, 54, 63, 72, 81, 88};
  const auto views = sequence(s, angles, 0.2, 3);
  AxisCalibrationOptions o;  // no intrinsics: Dong's way
  const AxisCalibrationResult r = calibrateAxis(s.truth.target, views, 640, 480, o);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_NEAR(r.calibration.camera.fx, 800, 6 * r.intrinsics_stddev[0] + 1);
  EXPECT_NEAR(r.calibration.camera.cx, 322, 6 * r.intrinsics_stddev[2] + 1);
  // Intrinsics from a single-axis sequence are weakly determined (Dong 2015
  // does it anyway): the model still reprojects within ~1 px over the range.
  EXPECT_LT(modelDistancePx(r.calibration, s.truth, 0, 90), 1.0);
}

TEST(AxisCalibration, ResolvesCornerNumberingFlippedByTheDetector) {
  const Scene s = gonio::test::inPlaneScene();
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  const std::vector<double> angles = {0, 40, 100, 150, -160, -100, -30};
  auto views = sequence(s, angles, 0.1, 11);
  // The detector numbers views 3 and 4 from the other end, view 5 mirrored.
  const auto syms = s.truth.target.symmetries();
  for (int& id : views[3].ids) id = syms[1].map[id];
  for (int& id : views[4].ids) id = syms[1].map[id];
  for (int& id : views[5].ids) id = syms[2].map[id];
  const AxisCalibrationResult r = calibrateAxis(s.truth.target, views, 640, 480, o);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.relabeled.size(), 3u);
  EXPECT_LT(r.rms_px, 0.2);
  for (size_t i = 0; i < angles.size(); ++i)
    EXPECT_NEAR(wrapAngle(r.theta_rad[i] - angles[i] * kDeg) / kDeg, 0, 0.05) << "view " << i;
}

TEST(AxisCalibration, WarnsWhenTheAngleRangeIsTooSmall) {
  const Scene s = gonio::test::dongScene();
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  const auto views = sequence(s, {0, 2, 4, 6}, 0.3, 5);
  const AxisCalibrationResult r = calibrateAxis(s.truth.target, views, 640, 480, o);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_FALSE(r.warnings.empty());
  bool found = false;
  for (const auto& w : r.warnings) found |= w.find("span only") != std::string::npos;
  EXPECT_TRUE(found);
}

TEST(AxisCalibration, RobustLossDownWeightsGrossOutliers) {
  const Scene s = gonio::test::dongScene();
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  auto views = sequence(s, {0, 15, 30, 45, 60, 75}, 0.3, 9);
  views[2].uv[5] += Eigen::Vector2d(25, -18);
  views[4].uv[17] += Eigen::Vector2d(-30, 12);
  AxisCalibrationResult plain = calibrateAxis(s.truth.target, views, 640, 480, o);
  o.loss = {RobustLossType::kWelsch, 1.5};
  AxisCalibrationResult robust = calibrateAxis(s.truth.target, views, 640, 480, o);
  ASSERT_TRUE(plain.ok && robust.ok);
  // Both gross outliers are reported; anything else reported is ordinary noise.
  int gross = 0;
  for (const auto& d : robust.downweighted) {
    if ((d.view == 2 && d.id == 5) || (d.view == 4 && d.id == 17)) {
      ++gross;
      EXPECT_GT(d.residual_px, 20);
      EXPECT_LT(d.weight, 1e-6);
    } else {
      EXPECT_LT(d.residual_px, 2.0);
    }
  }
  EXPECT_EQ(gross, 2);
  EXPECT_LT(modelDistancePx(robust.calibration, s.truth, 0, 75),
            0.5 * modelDistancePx(plain.calibration, s.truth, 0, 75));
}

TEST(AxisCalibration, RejectsBadInputWithAReason) {
  const Scene s = gonio::test::dongScene();
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  auto views = sequence(s, {0, 20}, 0.3, 9);
  auto r = calibrateAxis(s.truth.target, views, 640, 480, o);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("at least 3 views"), std::string::npos);
  views = sequence(s, {0, 20, 40}, 0.3, 9);
  views[1].ids[3] = 999;
  r = calibrateAxis(s.truth.target, views, 640, 480, o);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("outside the target"), std::string::npos);
  views = sequence(s, {0, 0, 0}, 0.0, 9);
  r = calibrateAxis(s.truth.target, views, 640, 480, o);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("do not turn"), std::string::npos);
  r = calibrateAxis(s.truth.target, sequence(s, {0, 20, 40}, 0.3, 9), 1280, 960, o);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("images"), std::string::npos);
}

TEST(AxisCalibration, RefusesToEstimateIntrinsicsFromAnInPlaneSequence) {
  // Every view has the same plane orientation: focal length and distance
  // cannot be told apart, so Dong's "intrinsics from the sequence" is refused.
  const Scene s = gonio::test::inPlaneScene();
  const auto views = sequence(s, {0, 40, 90, 150, -120, -60}, 0.1, 4);
  const AxisCalibrationResult r = calibrateAxis(s.truth.target, views, 640, 480, {});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("give calibrated intrinsics"), std::string::npos) << r.error;
}

// ------------------------------------------------------------ sign rule

Eigen::Vector3d unitFromAngles(double out_of_plane_deg, double image_angle_deg) {
  // image_angle_deg: direction in the image measured from "right" towards
  // "up" (x right, y down), so 90 = up; out_of_plane_deg > 0 = away from the camera.
  const double e = out_of_plane_deg * kDeg, p = image_angle_deg * kDeg;
  return {std::cos(e) * std::cos(p), -std::cos(e) * std::sin(p), std::sin(e)};
}

TEST(AxisDirectionRule, OutOfTheImagePlanePointsTowardsTheCamera) {
  for (double e : {20.5, 35.0, 60.0, 90.0})
    for (double p : {-170.0, -45.0, 0.0, 90.0, 135.0}) {
      const AxisDirectionChoice away = chooseAxisDirection(unitFromAngles(e, p));
      EXPECT_EQ(away.rule, AxisDirectionRule::kTowardsCamera) << e << " " << p;
      EXPECT_TRUE(away.flip) << e << " " << p;
      const AxisDirectionChoice towards = chooseAxisDirection(unitFromAngles(-e, p));
      EXPECT_EQ(towards.rule, AxisDirectionRule::kTowardsCamera);
      EXPECT_FALSE(towards.flip) << e << " " << p;
      if (e >= 24) {
        EXPECT_TRUE(towards.close_call.empty()) << towards.close_call;
      }
    }
}

TEST(AxisDirectionRule, InTheImagePlanePointsUpOrRight) {
  for (double e : {-19.5, -10.0, 0.0, 10.0, 19.5}) {
    // Up (within 45 deg of vertical): kept when pointing up, flipped when down.
    for (double p : {50.0, 90.0, 130.0}) {
      EXPECT_EQ(chooseAxisDirection(unitFromAngles(e, p)).rule, AxisDirectionRule::kUpInImage);
      EXPECT_FALSE(chooseAxisDirection(unitFromAngles(e, p)).flip) << e << " " << p;
      EXPECT_TRUE(chooseAxisDirection(unitFromAngles(e, p + 180)).flip) << e << " " << p;
    }
    // Right (within 45 deg of horizontal): kept when pointing right.
    for (double p : {-40.0, 0.0, 40.0}) {
      EXPECT_EQ(chooseAxisDirection(unitFromAngles(e, p)).rule, AxisDirectionRule::kRightInImage);
      EXPECT_FALSE(chooseAxisDirection(unitFromAngles(e, p)).flip) << e << " " << p;
      EXPECT_TRUE(chooseAxisDirection(unitFromAngles(e, p + 180)).flip) << e << " " << p;
    }
  }
  // The chosen direction satisfies the rule's inequality, and the rule names round-trip.
  for (double p = -180; p < 180; p += 7.5) {
    const Eigen::Vector3d a = unitFromAngles(5, p);
    const AxisDirectionChoice c = chooseAxisDirection(a);
    EXPECT_TRUE(followsAxisDirectionRule(c.flip ? -a : a, c.rule)) << p;
    EXPECT_EQ(parseAxisDirectionRule(axisDirectionRuleName(c.rule)), c.rule);
  }
  EXPECT_FALSE(parseAxisDirectionRule("towards").has_value());
}

TEST(AxisDirectionRule, WarnsOnCloseCallsOnly) {
  // Near the up-left/down-right diagonal (image angle 135 or -45 deg).
  const AxisDirectionChoice diag = chooseAxisDirection(unitFromAngles(0, 133.5));
  EXPECT_NE(diag.close_call.find("close call"), std::string::npos) << diag.close_call;
  EXPECT_NE(diag.close_call.find("diagonal"), std::string::npos) << diag.close_call;
  EXPECT_NE(diag.close_call.find("up_in_image"), std::string::npos) << diag.close_call;
  EXPECT_TRUE(chooseAxisDirection(unitFromAngles(0, 140)).close_call.empty());
  // Near 20 deg out of the plane, where the two branches disagree: pointing
  // up and away from the camera (the image rule keeps it, the camera rule flips).
  for (double e : {18.0, 21.5}) {
    const AxisDirectionChoice c = chooseAxisDirection(unitFromAngles(e, 90));
    EXPECT_NE(c.close_call.find("out of the image plane"), std::string::npos) << e;
    EXPECT_NE(c.close_call.find(e < 20 ? "up_in_image" : "towards_camera"), std::string::npos)
        << c.close_call;
  }
  EXPECT_TRUE(chooseAxisDirection(unitFromAngles(16, 90)).close_call.empty());
  EXPECT_TRUE(chooseAxisDirection(unitFromAngles(24, 90)).close_call.empty());
  // Where they agree (up and towards the camera) the boundary is no close call.
  EXPECT_TRUE(chooseAxisDirection(unitFromAngles(-20, 90)).close_call.empty());
}

// An axis in the image plane (a rudder seen from the side): the old rule took
// the sign from the line of sight to corner 0's foot on the axis, which moves
// to the other end of the board when a symmetric board is numbered the other
// way. The sign must not depend on the numbering nor on the noise.
TEST(AxisDirectionRule, EdgeOnSignIsTheSameForEveryNumberingAndSeed) {
  const Scene s = gonio::test::obliqueScene();
  ASSERT_LT(s.truth.axis.axisDirectionInCamera().y(), -0.99);  // Z_w is up in the image
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  const std::vector<double> angles = {0, -30, -15, 10, 20, 35};
  const auto syms = s.truth.target.symmetries();
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    auto views = sequence(s, angles, 0.05, seed);
    if (seed % 2 == 0)  // the whole sequence numbered from the other end
      for (auto& v : views)
        for (int& id : v.ids) id = syms[1].map[id];
    const AxisCalibrationResult r = calibrateAxis(s.truth.target, views, 640, 480, o);
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_LT(r.calibration.axis.axisDirectionInCamera().y(), -0.99) << "seed " << seed;
    EXPECT_EQ(r.direction.rule, AxisDirectionRule::kUpInImage);
    for (size_t i = 1; i < angles.size(); ++i)
      EXPECT_NEAR(r.theta_rad[i] / kDeg, angles[i], 0.1) << "seed " << seed << " view " << i;
  }
}

TEST(AxisDirectionRule, ReverseDirectionNegatesEveryAngleAndKeepsTheGeometry) {
  const Scene s = gonio::test::obliqueScene();
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  const std::vector<double> angles = {0, -30, -15, 10, 20, 35};
  const auto views = sequence(s, angles, 0.2, 3);
  const AxisCalibrationResult a = calibrateAxis(s.truth.target, views, 640, 480, o);
  o.reverse_direction = true;
  const AxisCalibrationResult b = calibrateAxis(s.truth.target, views, 640, 480, o);
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_EQ(a.direction.rule, b.direction.rule);
  EXPECT_GT(b.calibration.axis.axisDirectionInCamera().y(), 0.99);
  for (size_t i = 0; i < angles.size(); ++i) EXPECT_NEAR(a.theta_rad[i], -b.theta_rad[i], 1e-9);
  EXPECT_LT(modelDistancePx(a.calibration, b.calibration, -30, 35, -1), 1e-6);
  // The covariance follows the re-parametrisation: the reversed model's
  // parameters have the same spread about the flipped geometry (t and the
  // variance of T_cam_from_world do not change under the flip).
  for (int i : {15, 16, 17, 18})
    EXPECT_NEAR(b.calibration.covariance(i, i), a.calibration.covariance(i, i),
                1e-6 * a.calibration.covariance(i, i) + 1e-15)
        << i;
}

TEST(AxisDirectionRule, CalibrationWarnsWhenTheAxisIsNearTheDiagonal) {
  // The oblique scene rolled so that its (vertical) axis lies 1.5 deg from the
  // image's up-left/down-right diagonal.
  Scene s = gonio::test::obliqueScene();
  const Eigen::Matrix3d roll =
      Eigen::AngleAxisd(-43.5 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  s.truth.axis.rvec_cam_from_world = rvecFromRotation(roll * s.truth.axis.R_cam_from_world());
  s.truth.axis.T_cam_from_world = roll * s.truth.axis.T_cam_from_world;
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  const auto views = sequence(s, {0, -25, -10, 10, 25}, 0.1, 2);
  const AxisCalibrationResult r = calibrateAxis(s.truth.target, views, 640, 480, o);
  ASSERT_TRUE(r.ok) << r.error;
  bool warned = false;
  for (const auto& w : r.warnings)
    warned |= w.find("close call") != std::string::npos &&
              w.find("--direction reverse") != std::string::npos;
  EXPECT_TRUE(warned);
  EXPECT_FALSE(r.direction.close_call.empty());
}
