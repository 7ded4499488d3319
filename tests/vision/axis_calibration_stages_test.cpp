// The stages of calibrateAxis() on their own: closed form (Theorem 3) from
// exact poses, corner renumbering, canonical form.
#include "axis_calibration_stages.h"

#include <gtest/gtest.h>

#include "gonio/base/units.h"
#include "synthetic.h"

using namespace gonio::vision;
using namespace gonio::vision::axis_stages;
using gonio::test::noisyView;
using gonio::test::Scene;

namespace {

using gonio::base::kDeg;

Pose poseOf(const Eigen::Isometry3d& T) { return {T.linear(), T.translation()}; }

// Exact camera-from-target poses of the truth at the given angles.
std::vector<Pose> exactPoses(const Scene& s, const std::vector<double>& angles_deg) {
  std::vector<Pose> poses;
  for (double a : angles_deg) poses.push_back(poseOf(s.truth.axis.camFromTarget(a * kDeg)));
  return poses;
}

// "v<i>" (GCC 12 warns, wrongly, about "v" + std::to_string(i): -Wrestrict).
std::string viewName(size_t i) {
  std::string name = "v";
  name += std::to_string(i);
  return name;
}

double poseDistance(const Pose& a, const Pose& b) {
  return std::max((a.R - b.R).norm(), (a.t - b.t).norm() / 1000);
}

// An exactly projected view whose corners are numbered by `map`: the corner
// labeled k is really target point map[k] (as a detector numbering the board
// from the other end reports it).
LabeledView numberedView(const AxisCalibration& truth, double theta, const std::vector<int>& map,
                         const std::string& name) {
  const Eigen::Isometry3d T = truth.axis.camFromTarget(theta);
  LabeledView v;
  v.name = name;
  for (int k = 0; k < truth.target.numPoints(); ++k) {
    v.ids.push_back(k);
    v.uv.push_back(project(truth.camera, T * truth.target.point(map[k])));
  }
  return v;
}

// Poses of views at `angles_deg` whose corners are numbered by syms[numbering[i]],
// as the planar PnP of calibrateAxis() finds them.
std::vector<Pose> numberedPoses(const Scene& s, const std::vector<double>& angles_deg,
                                const std::vector<int>& numbering) {
  const auto syms = s.truth.target.symmetries();
  std::vector<LabeledView> views;
  for (size_t i = 0; i < angles_deg.size(); ++i)
    views.push_back(
        numberedView(s.truth, angles_deg[i] * kDeg, syms[numbering[i]].map, viewName(i)));
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  const CameraAndPoses start = intrinsicsAndPoses(s.truth.target, views, 640, 480, o);
  EXPECT_TRUE(start.error.empty()) << start.error;
  return start.poses;
}

// d/dp of the x component of the axis direction in the camera, numerically.
Eigen::Matrix<double, 1, 19> axisDirectionXGradient(const std::array<double, 10>& pout) {
  Eigen::Matrix<double, 1, 19> g = Eigen::Matrix<double, 1, 19>::Zero();
  for (int c = 0; c < 10; ++c) {
    auto p = pout, q = pout;
    const double h = 1e-6;
    p[c] += h;
    q[c] -= h;
    g(9 + c) = (AxisModel::fromParams(p.data()).axisDirectionInCamera().x() -
                AxisModel::fromParams(q.data()).axisDirectionInCamera().x()) /
               (2 * h);
  }
  return g;
}

}  // namespace

TEST(AxisCalibrationStages, Theorem3RecoversTheLeverArmAndTheTurnFromOneExactMotion) {
  const Scene s = gonio::test::dongScene();
  for (double deg : {7.0, 35.0, 80.0, 130.0}) {
    const std::vector<Pose> p = exactPoses(s, {0, deg});
    const Eigen::Matrix3d R_rel = p[1].R.transpose() * p[0].R;
    const Eigen::Vector3d T_rel = p[1].R.transpose() * (p[0].t - p[1].t);
    Eigen::Matrix3d R_ac;
    double t = 0, theta = 0;
    ASSERT_TRUE(theorem3(R_rel, T_rel, &R_ac, &t, &theta)) << deg;
    EXPECT_NEAR(t, s.truth.axis.t_mm, 1e-6) << deg;
    EXPECT_NEAR(std::abs(theta), deg * kDeg, 1e-9) << deg;
    EXPECT_LT((R_ac.transpose() * R_ac - Eigen::Matrix3d::Identity()).norm(), 1e-12) << deg;
    EXPECT_NEAR(R_ac.determinant(), 1.0, 1e-12) << deg;
    // r3 (the axis, in the reference target's frame) is the truth's Z_w up to sign.
    const Eigen::Vector3d axis_truth = s.truth.axis.R_world_from_target().transpose().col(2);
    EXPECT_NEAR(std::abs(R_ac.col(2).dot(axis_truth)), 1.0, 1e-9) << deg;
  }
}

TEST(AxisCalibrationStages, Theorem3RefusesAMotionWithoutTurn) {
  Eigen::Matrix3d R_ac;
  double t = 0, theta = 0;
  EXPECT_FALSE(theorem3(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), &R_ac, &t, &theta));
  EXPECT_FALSE(theorem3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(10, 0, 0), &R_ac, &t, &theta));
}

TEST(AxisCalibrationStages, ClosedFormFromExactPosesReproducesEveryPose) {
  for (const Scene& s : {gonio::test::dongScene(), gonio::test::obliqueScene()}) {
    const std::vector<double> angles = {0, 12, 27, 41, 55};
    const std::vector<Pose> poses = exactPoses(s, angles);
    const ClosedForm cf = closedFormAxis(poses);
    ASSERT_TRUE(cf.ok);
    ASSERT_EQ(cf.theta.size(), poses.size());
    EXPECT_EQ(cf.theta[0], 0.0);
    EXPECT_GT(cf.axis.t_mm, 0);
    EXPECT_NEAR(cf.axis.t_mm, s.truth.axis.t_mm, 1e-6);
    const double sign = cf.theta[1] > 0 ? 1 : -1;
    for (size_t i = 0; i < poses.size(); ++i) {
      EXPECT_NEAR(sign * cf.theta[i], angles[i] * kDeg, 1e-9) << i;
      EXPECT_LT(poseDistance(poseOf(cf.axis.camFromTarget(cf.theta[i])), poses[i]), 1e-9) << i;
    }
  }
}

TEST(AxisCalibrationStages, ClosedFormRefusesViewsThatDoNotTurn) {
  const Scene s = gonio::test::dongScene();
  EXPECT_FALSE(closedFormAxis(exactPoses(s, {0, 0, 0})).ok);
}

TEST(AxisCalibrationStages, RenumberingFindsTheViewsNumberedFromTheOtherEnd) {
  // In-plane: the axis is the board's normal, so a numbering turned by 180 deg
  // is a turn about a parallel axis; only the translation tells it apart.
  const Scene s = gonio::test::inPlaneScene();
  const auto syms = s.truth.target.symmetries();
  ASSERT_EQ(std::string(syms[1].name), "rotated 180 deg");
  const std::vector<double> angles = {0, 40, 100, 160, 220};
  const std::vector<int> numbering = {0, 0, 1, 0, 1};  // index into syms, per view
  std::vector<LabeledView> views;
  for (size_t i = 0; i < angles.size(); ++i)
    views.push_back(numberedView(s.truth, angles[i] * kDeg, syms[numbering[i]].map, viewName(i)));
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  const CameraAndPoses start = intrinsicsAndPoses(s.truth.target, views, 640, 480, o);
  ASSERT_TRUE(start.error.empty()) << start.error;
  EXPECT_FALSE(start.estimated);

  const Renumbering r = consistentNumbering(s.truth.target, start.poses);
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.symmetry, numbering);
  EXPECT_NEAR(r.max_turn_rad, 160 * kDeg, 1e-6);
  const std::vector<Pose> truth = exactPoses(s, angles);
  for (size_t i = 0; i < truth.size(); ++i)
    EXPECT_LT(poseDistance(r.poses[i], truth[i]), 1e-6) << i;

  const std::vector<std::string> said = renumberViews(s.truth.target, r, &views);
  ASSERT_EQ(said.size(), 2u);
  EXPECT_EQ(said[0], "v2: corners were numbered rotated 180 deg from the reference; renumbered");
  EXPECT_NE(said[1].find("v4:"), std::string::npos);
  // Every corner now carries the id of the target point it is the image of.
  for (size_t i = 0; i < views.size(); ++i) {
    const Eigen::Isometry3d T = s.truth.axis.camFromTarget(angles[i] * kDeg);
    for (size_t k = 0; k < views[i].ids.size(); ++k)
      EXPECT_LT(
          (project(s.truth.camera, T * s.truth.target.point(views[i].ids[k])) - views[i].uv[k])
              .norm(),
          1e-9)
          << i << " " << k;
  }
}

TEST(AxisCalibrationStages, RenumberingRefusesViewsThatDoNotTurn) {
  const Scene s = gonio::test::dongScene();
  const Renumbering r = consistentNumbering(s.truth.target, exactPoses(s, {0, 0, 0}));
  EXPECT_NE(r.error.find("the views do not turn"), std::string::npos) << r.error;
}

// A board symmetric under the 180 deg renumbering shows a view turned by a
// few degrees, numbered from the other end, as a ~180 deg turn about the
// board's normal: that must not pass for the turn the views lack.
TEST(AxisCalibrationStages, RenumberingRefusesViewsThatTurnLessThan3Deg) {
  const Scene s = gonio::test::dongScene();
  for (const std::vector<double>& angles : {std::vector<double>{0, 1, 2}, {0, 0.5, 2.5}}) {
    const Renumbering r = consistentNumbering(s.truth.target, exactPoses(s, angles));
    EXPECT_NE(r.error.find("the views do not turn"), std::string::npos)
        << angles[1] << " " << angles[2] << ": " << r.error;
    EXPECT_TRUE(r.symmetry.empty());
  }
  // The same when the detector numbers the most turned view (or every turned
  // view) from the other end: its detected numbering turns ~178 deg, the
  // physically plausible one 2 deg.
  for (const std::vector<int>& numbering : {std::vector<int>{0, 0, 1}, {0, 1, 1}, {1, 0, 0}}) {
    const Renumbering r =
        consistentNumbering(s.truth.target, numberedPoses(s, {0, 1, 2}, numbering));
    EXPECT_NE(r.error.find("the views do not turn"), std::string::npos)
        << numbering[0] << numbering[1] << numbering[2] << ": " << r.error;
  }
}

TEST(AxisCalibrationStages, RenumberingRefusesNoisyViewsThatTurnLessThan3Deg) {
  // With noise the small turns' axes scatter; the refusal must not depend on it.
  const Scene s = gonio::test::dongScene();
  AxisCalibrationOptions o;
  o.intrinsics = s.truth.camera;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    std::mt19937_64 rng(seed);
    std::vector<LabeledView> views;
    for (double a : {0.0, 1.0, 2.0, 0.5})
      views.push_back(noisyView(s.truth, a * kDeg, 0.5, rng, "v"));
    const CameraAndPoses start = intrinsicsAndPoses(s.truth.target, views, 640, 480, o);
    ASSERT_TRUE(start.error.empty()) << start.error;
    const Renumbering r = consistentNumbering(s.truth.target, start.poses);
    EXPECT_NE(r.error.find("the views do not turn"), std::string::npos) << seed << ": " << r.error;
  }
}

TEST(AxisCalibrationStages, RenumberingStillRenumbersALargeTurnBesideViewsThatBarelyTurn) {
  // Oblique axis: views near the reference beside a far turned view numbered
  // from the other end, which alone tells the axis.
  const Scene s = gonio::test::dongScene();
  const std::vector<double> angles = {0, 1, 2, 75};
  const std::vector<int> numbering = {0, 0, 0, 1};
  const Renumbering r = consistentNumbering(s.truth.target, numberedPoses(s, angles, numbering));
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.symmetry, numbering);
  EXPECT_NEAR(r.max_turn_rad, 75 * kDeg, 1e-6);
  const std::vector<Pose> truth = exactPoses(s, angles);
  for (size_t i = 0; i < truth.size(); ++i)
    EXPECT_LT(poseDistance(r.poses[i], truth[i]), 1e-6) << i;

  // In-plane: the view turned by 180 deg and numbered from the other end
  // looks, as detected, barely turned (only shifted); the other views' axis
  // still renumbers it.
  const Scene p = gonio::test::inPlaneScene();
  const std::vector<double> in_plane = {0, 40, 100, 180};
  const std::vector<int> in_plane_numbering = {0, 0, 0, 1};
  const std::vector<Pose> detected = numberedPoses(p, in_plane, in_plane_numbering);
  const Eigen::AngleAxisd as_detected(detected[3].R * detected[0].R.transpose());
  ASSERT_LT(as_detected.angle(), 3 * kDeg);
  const Renumbering q = consistentNumbering(p.truth.target, detected);
  ASSERT_TRUE(q.error.empty()) << q.error;
  EXPECT_EQ(q.symmetry, in_plane_numbering);
  EXPECT_NEAR(q.max_turn_rad, 180 * kDeg, 1e-6);
}

TEST(AxisCalibrationStages, RelabelingTransformMapsEveryPointToItsRelabeledPoint) {
  const Target target{Target::Type::kCheckerboard, 5, 5, 10.0};
  for (const auto& s : target.symmetries()) {
    const Eigen::Isometry3d G = relabelingTransform(target, s.map);
    EXPECT_NEAR(G.linear().determinant(), 1.0, 1e-12) << s.name;
    for (int k = 0; k < target.numPoints(); ++k) {
      const Eigen::Vector3d q = G * target.point(k);
      EXPECT_LT((q.head<2>() - target.point(s.map[k]).head<2>()).norm(), 1e-9) << s.name;
    }
  }
}

TEST(AxisCalibrationStages, CanonicalFormIsTheSameForEveryParametrisationOfOneGeometry) {
  const Scene s = gonio::test::dongScene();
  const std::vector<double> theta = {0, 0.3, -0.5, 1.1};
  const Eigen::Matrix<double, 19, 19> C = Eigen::Matrix<double, 19, 19>::Identity() * 1e-6;
  const CanonicalForm ref = canonicalForm(s.truth.axis.params(), false, theta, C);
  EXPECT_GT(ref.axis.t_mm, 0);
  EXPECT_FALSE(chooseAxisDirection(ref.axis.axisDirectionInCamera()).flip);

  // The same geometry with Z_w reversed (angles negated), and with t < 0
  // (world turned by pi about Z_w).
  const AxisModel flipped = flippedAxisDirection(s.truth.axis);
  std::vector<double> neg = theta;
  for (double& th : neg) th = -th;
  AxisModel negative_t = s.truth.axis;
  negative_t.rvec_world_from_target =
      rvecFromRotation(Rz(M_PI) * s.truth.axis.R_world_from_target());
  negative_t.rvec_cam_from_world = rvecFromRotation(s.truth.axis.R_cam_from_world() * Rz(-M_PI));
  negative_t.t_mm = -s.truth.axis.t_mm;
  for (const auto& [raw, th] : {std::pair{flipped, neg}, std::pair{negative_t, theta}}) {
    const CanonicalForm c = canonicalForm(raw.params(), false, th, C);
    EXPECT_NEAR(c.axis.t_mm, ref.axis.t_mm, 1e-9);
    for (size_t i = 0; i < theta.size(); ++i) {
      EXPECT_NEAR(c.theta[i], ref.theta[i], 1e-12);
      EXPECT_LT(poseDistance(poseOf(c.axis.camFromTarget(c.theta[i])),
                             poseOf(ref.axis.camFromTarget(ref.theta[i]))),
                1e-9);
    }
  }

  // reverse_direction: the other sign on purpose.
  const CanonicalForm rev = canonicalForm(s.truth.axis.params(), true, theta, C);
  EXPECT_NEAR(rev.axis.axisDirectionInCamera().dot(ref.axis.axisDirectionInCamera()), -1, 1e-12);
  for (size_t i = 0; i < theta.size(); ++i) EXPECT_NEAR(rev.theta[i], -ref.theta[i], 1e-12);
}

TEST(AxisCalibrationStages, CanonicalFormCarriesTheCovarianceAlong) {
  const Scene s = gonio::test::dongScene();
  Eigen::Matrix<double, 19, 19> C = Eigen::Matrix<double, 19, 19>::Zero();
  for (int k = 0; k < 19; ++k) C(k, k) = 1e-6 * (1 + k);
  C(10, 12) = C(12, 10) = 2e-7;
  // Already canonical: the covariance is handed through untouched.
  AxisModel canon = s.truth.axis;
  ASSERT_GT(canon.t_mm, 0);
  if (chooseAxisDirection(canon.axisDirectionInCamera()).flip) canon = flippedAxisDirection(canon);
  const CanonicalForm same = canonicalForm(canon.params(), false, {0, 0.2}, C);
  ASSERT_FALSE(same.direction.flip);
  EXPECT_TRUE(same.covariance == C);

  // Flipped: the variance of a geometric quantity (the axis direction's x,
  // which only changes sign) is the same before and after.
  const AxisModel flipped = flippedAxisDirection(canon);
  const CanonicalForm c = canonicalForm(flipped.params(), false, {0, -0.2}, C);
  ASSERT_TRUE(c.direction.flip);
  const auto g_raw = axisDirectionXGradient(flipped.params());
  const auto g_can = axisDirectionXGradient(c.axis.params());
  const double var_raw = (g_raw * C * g_raw.transpose())(0, 0);
  const double var_can = (g_can * c.covariance * g_can.transpose())(0, 0);
  EXPECT_GT(var_raw, 0);
  EXPECT_NEAR(var_can / var_raw, 1.0, 1e-5);
  EXPECT_TRUE((c.covariance.topLeftCorner<9, 9>() == C.topLeftCorner<9, 9>()));
}
