// The stages of calibrateIntrinsics() on their own: which intrinsics are
// held, the closed-form start, the robust scale schedule, residuals, the
// M-estimator normal matrix and the warnings.
#include "intrinsic_calibration_stages.h"

#include <gtest/gtest.h>

#include "gonio/base/units.h"
#include "synthetic.h"

using namespace gonio::vision;
using namespace gonio::vision::intrinsic_stages;
using gonio::test::Scene;

namespace {

using gonio::base::kDeg;

// Exact views of the board turning about the oblique scene's axis: the board
// tilts by a different amount in each, enough for Zhang's closed form.
std::vector<LabeledView> exactViews(const Scene& s, const std::vector<double>& angles_deg) {
  std::mt19937_64 rng(1);
  std::vector<LabeledView> v;
  for (double a : angles_deg) {
    // (not "v" + std::to_string(): GCC 12 warns about it, wrongly, with -Wrestrict)
    std::string name = "v";
    name += std::to_string(v.size());
    v.push_back(gonio::test::noisyView(s.truth, a * kDeg, 0.0, rng, name));
  }
  return v;
}

// A CRS matrix from a dense one (every entry stored, zeros too).
ceres::CRSMatrix crsOf(const Eigen::MatrixXd& J) {
  ceres::CRSMatrix crs;
  crs.num_rows = int(J.rows());
  crs.num_cols = int(J.cols());
  crs.rows.push_back(0);
  for (int r = 0; r < J.rows(); ++r) {
    for (int c = 0; c < J.cols(); ++c) {
      crs.cols.push_back(c);
      crs.values.push_back(J(r, c));
    }
    crs.rows.push_back(int(crs.cols.size()));
  }
  return crs;
}

}  // namespace

TEST(IntrinsicCalibrationStages, FixedIntrinsicsFollowTheOptions) {
  IntrinsicCalibrationOptions o;
  EXPECT_TRUE(fixedIntrinsics(o).empty());
  o.fix_k3 = true;
  EXPECT_EQ(fixedIntrinsics(o), (std::vector<int>{8}));
  o.fix_tangential = true;
  EXPECT_EQ(fixedIntrinsics(o), (std::vector<int>{6, 7, 8}));
  o.fix_distortion = true;  // overlaps the others: each index once
  EXPECT_EQ(fixedIntrinsics(o), (std::vector<int>{4, 5, 6, 7, 8}));
}

TEST(IntrinsicCalibrationStages, GraduatedScalesHalveFromTwiceTheRmsDownToTheLossScale) {
  EXPECT_EQ(graduatedScales(3.0, 1.0), (std::vector<double>{6.0, 3.0, 1.5, 1.0}));
  EXPECT_EQ(graduatedScales(0.5, 1.0), (std::vector<double>{1.0}));  // already below: c alone
  const std::vector<double> s = graduatedScales(0.37, 0.02);
  ASSERT_GE(s.size(), 2u);
  EXPECT_DOUBLE_EQ(s.front(), 0.74);
  EXPECT_EQ(s.back(), 0.02);
  for (size_t i = 0; i + 2 < s.size(); ++i) EXPECT_DOUBLE_EQ(s[i + 1], 0.5 * s[i]);
  for (size_t i = 0; i + 1 < s.size(); ++i) EXPECT_GT(s[i], 0.02);
}

TEST(IntrinsicCalibrationStages, ClosedFormStartIsNearTheTruthForTiltedViews) {
  const Scene s = gonio::test::obliqueScene();
  const std::vector<LabeledView> views = exactViews(s, {-30, -15, 0, 15, 30});
  const Start st = closedFormStart(s.truth.target, views, 640, 480);
  ASSERT_TRUE(st.ok);
  EXPECT_FALSE(st.generic);
  ASSERT_EQ(st.poses.size(), views.size());
  // No distortion in the start and the principal point at the centre: close, not exact.
  EXPECT_NEAR(st.camera.fx, s.truth.camera.fx, 0.15 * s.truth.camera.fx);
  EXPECT_NEAR(st.camera.fy, s.truth.camera.fy, 0.15 * s.truth.camera.fy);
  EXPECT_DOUBLE_EQ(st.camera.cx, 319.5);
  EXPECT_DOUBLE_EQ(st.camera.cy, 239.5);
  const std::vector<Eigen::Isometry3d> T = camFromTarget(st.poses);
  for (size_t v = 0; v < T.size(); ++v) {
    const Eigen::Isometry3d truth = s.truth.axis.camFromTarget((-30 + 15.0 * v) * kDeg);
    EXPECT_GT(T[v].translation().z(), 0);
    EXPECT_LT((T[v].translation() - truth.translation()).norm(), 0.15 * truth.translation().norm());
  }
}

TEST(IntrinsicCalibrationStages, ClosedFormStartFallsBackToAGenericPinholeForParallelViews) {
  // Fronto-parallel views (the board only shifted): Zhang's closed form is
  // degenerate (Zhang 2000, sec. 3.3).
  const Scene s = gonio::test::obliqueScene();
  CameraIntrinsics pinhole = s.truth.camera;
  pinhole.dist = {0, 0, 0, 0, 0};
  std::vector<LabeledView> views(3);
  for (int v = 0; v < 3; ++v)
    for (int k = 0; k < s.truth.target.numPoints(); ++k) {
      const Eigen::Vector3d shift(-100 + 20 * v, -60 + 10 * v, 600 + 100 * v);
      views[v].ids.push_back(k);
      views[v].uv.push_back(project(pinhole, s.truth.target.point(k) + shift));
    }
  const Start st = closedFormStart(s.truth.target, views, 640, 480);
  ASSERT_TRUE(st.ok);
  EXPECT_TRUE(st.generic);
  EXPECT_EQ(st.camera.fx, 640);
  EXPECT_EQ(st.camera.fy, 640);
  EXPECT_EQ(st.camera.cx, 319.5);
  EXPECT_EQ(st.camera.cy, 239.5);
}

TEST(IntrinsicCalibrationStages, ClosedFormStartNamesTheViewWithoutAPose) {
  const Scene s = gonio::test::obliqueScene();
  std::vector<LabeledView> views = exactViews(s, {-20, 0, 20});
  // Every point of view 1 at one pixel: no planar pose.
  for (auto& uv : views[1].uv) uv = Eigen::Vector2d(320, 240);
  const Start st = closedFormStart(s.truth.target, views, 640, 480);
  EXPECT_FALSE(st.ok);
  EXPECT_EQ(st.failed_view, 1u);
}

TEST(IntrinsicCalibrationStages, ResidualsReportRmsPerViewAndTheDownweightedPoints) {
  const Scene s = gonio::test::obliqueScene();
  std::vector<LabeledView> views = exactViews(s, {-20, 0, 20});
  std::vector<PoseParams> poses;
  for (double a : {-20.0, 0.0, 20.0}) {
    const Eigen::Isometry3d T = s.truth.axis.camFromTarget(a * kDeg);
    const Eigen::AngleAxisd aa(T.linear());
    const Eigen::Vector3d r = aa.axis() * aa.angle();
    poses.push_back(
        {r.x(), r.y(), r.z(), T.translation().x(), T.translation().y(), T.translation().z()});
  }
  views[2].uv[5].x() += 3.0;  // one outlier of 3 px
  RobustLossOptions huber{RobustLossType::kHuber, 1.0};
  const auto intr = s.truth.camera.params();
  const Residuals r = reprojectionResiduals(s.truth.target, views, huber, intr.data(), poses);
  const size_t n = views[0].ids.size();
  ASSERT_EQ(r.points, 3 * n);
  EXPECT_LT(r.view_rms_px[0], 1e-9);
  EXPECT_LT(r.view_rms_px[1], 1e-9);
  EXPECT_NEAR(r.view_rms_px[2], std::sqrt(9.0 / n), 1e-9);
  EXPECT_NEAR(r.rms_px, std::sqrt(9.0 / (3 * n)), 1e-9);
  ASSERT_EQ(r.downweighted.size(), 1u);
  EXPECT_EQ(r.downweighted[0].view, 2);
  EXPECT_EQ(r.downweighted[0].id, views[2].ids[5]);
  EXPECT_NEAR(r.downweighted[0].residual_px, 3.0, 1e-9);
  EXPECT_NEAR(r.downweighted[0].weight, 1.0 / 3.0, 1e-9);  // Huber: c / |r|
}

TEST(IntrinsicCalibrationStages, MEstimatorNormalIsTheLeastSquaresOneWithoutALoss) {
  // 3 observations (6 rows), 2 parameters.
  Eigen::MatrixXd J(6, 2);
  J << 1, 0, 0, 2, 1, 1, -1, 3, 0.5, 0, 2, -1;
  const std::vector<double> r = {0.1, -0.2, 0.3, 0.05, -0.1, 0.2};
  const MEstimatorNormal ls = mEstimatorNormal(r, crsOf(J), nullptr, 3, 2);
  EXPECT_LT((ls.H - J.transpose() * J).norm(), 1e-12);
  double sum_sq = 0;
  for (double x : r) sum_sq += x * x;
  EXPECT_NEAR(ls.sigma2, sum_sq / (6 - 2), 1e-15);
  // No degrees of freedom left: sigma2 = 0 (reported, not divided by zero).
  EXPECT_EQ(mEstimatorNormal(r, crsOf(J), nullptr, 1, 2).sigma2, 0.0);
}

TEST(IntrinsicCalibrationStages, MEstimatorNormalLetsARedescendingLossIgnoreAnOutlier) {
  Eigen::MatrixXd J(6, 2);
  J << 1, 0, 0, 2, 1, 1, -1, 3, 0.5, 0, 2, -1;
  const std::vector<double> inliers = {0.1, -0.2, 0.3, 0.05, -0.1, 0.2};
  std::vector<double> r = inliers;
  r[4] = 40.0;  // observation 2 is an outlier
  const std::unique_ptr<ceres::LossFunction> welsch(
      makeLossFunction({RobustLossType::kWelsch, 1.0}));
  const MEstimatorNormal m = mEstimatorNormal(r, crsOf(J), welsch.get(), 3, 2);
  // The outlier's rows carry (almost) no weight: H is that of the two inliers.
  const Eigen::MatrixXd J2 = J.topRows(4);
  const MEstimatorNormal in = mEstimatorNormal(inliers, crsOf(J2), welsch.get(), 2, 2);
  EXPECT_LT((m.H - in.H).norm(), 1e-9 * in.H.norm());
  EXPECT_GT(m.sigma2, 0);
  EXPECT_LT(m.sigma2, 0.1);  // not blown up by the 40 px residual
}

TEST(IntrinsicCalibrationStages, MaxNormalAngleIsTheLargestTiltBetweenTwoViews) {
  std::vector<Eigen::Isometry3d> T(3, Eigen::Isometry3d::Identity());
  T[1].linear() = Eigen::AngleAxisd(12 * kDeg, Eigen::Vector3d::UnitX()).matrix();
  T[2].linear() = Eigen::AngleAxisd(-25 * kDeg, Eigen::Vector3d::UnitX()).matrix();
  EXPECT_NEAR(maxNormalAngleDeg(T), 37.0, 1e-9);
  // A turn about the normal does not tilt the plane.
  T[1].linear() = Eigen::AngleAxisd(80 * kDeg, Eigen::Vector3d::UnitZ()).matrix();
  T[2] = Eigen::Isometry3d::Identity();
  EXPECT_NEAR(maxNormalAngleDeg(T), 0.0, 1e-6);
}

TEST(IntrinsicCalibrationStages, WarningsNameWhatIsWrong) {
  CovarianceEstimate ce;
  ce.null_dims = 1;
  ce.weakest_direction = Eigen::VectorXd::Zero(4);
  ce.weakest_direction[0] = 0.7;  // fx
  ce.weakest_direction[3] = 0.7;  // cy
  WarningInput in;
  in.ce = &ce;
  in.free_index = {0, 1, 2, 3};
  in.max_normal_angle_deg = 2.0;
  in.views = 3;
  in.points = 100;
  IntrinsicCalibrationResult r;
  r.camera.fx = r.camera.fy = 800;
  r.stddev[0] = 16;  // 2 % of fx
  r.stddev[1] = 1;
  r.downweighted.resize(11);
  appendWarnings(in, &r);
  ASSERT_EQ(r.warnings.size(), 5u);
  EXPECT_NE(r.warnings[0].find("do not determine fx, cy"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[1].find("largest tilt between two views 2.0 deg"), std::string::npos);
  EXPECT_NE(r.warnings[2].find("only 3 views"), std::string::npos);
  EXPECT_NE(r.warnings[3].find("fx is poorly determined: +/- 16.0 px (2.0 %"), std::string::npos)
      << r.warnings[3];
  EXPECT_NE(r.warnings[4].find("11 of 100 points were down-weighted"), std::string::npos);

  // Well determined, well tilted, enough views: nothing to say.
  ce.null_dims = 0;
  ce.reciprocal_condition = 1e-3;
  in.max_normal_angle_deg = 30;
  in.views = 12;
  r.warnings.clear();
  r.stddev[0] = 1;
  r.downweighted.resize(10);
  appendWarnings(in, &r);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings[0];
}
