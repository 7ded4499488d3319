#include "gonio/vision/angle_estimator.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "gonio/base/units.h"
#include "gonio/vision/axis_calibration.h"
#include "synthetic.h"

using namespace gonio::vision;
using gonio::test::projectAll;
using gonio::test::Scene;

namespace {

using gonio::base::kDeg;

// Image points of the target at theta with noise, in shuffled order (the
// estimator gets no ids), dropping those `keep` rejects.
template <typename Keep>
std::vector<Eigen::Vector2d> observe(const AxisCalibration& c, double theta, double sigma,
                                     std::mt19937_64& rng, Keep keep) {
  std::vector<Eigen::Vector2d> uv, out;
  projectAll(c, theta, &uv);
  std::normal_distribution<double> n(0, sigma);
  for (size_t i = 0; i < uv.size(); ++i)
    if (keep(static_cast<int>(i), uv[i])) out.push_back(uv[i] + Eigen::Vector2d(n(rng), n(rng)));
  std::shuffle(out.begin(), out.end(), rng);
  return out;
}
std::vector<Eigen::Vector2d> observe(const AxisCalibration& c, double theta, double sigma,
                                     std::mt19937_64& rng) {
  return observe(c, theta, sigma, rng, [](int, const Eigen::Vector2d&) { return true; });
}

}  // namespace

// The calibration as if fitted to corners of noise sigma_px per coordinate:
// its reprojection RMS per point is sqrt(2) sigma (the moved-camera test
// compares each frame's residuals with it).
AxisCalibration seenAtNoise(AxisCalibration c, double sigma_px) {
  c.rms_px = std::sqrt(2.0) * sigma_px;
  return c;
}

TEST(AngleEstimator, JacobianMatchesAutodiff) {
  const Scene s = gonio::test::obliqueScene();
  const AngleEstimator est(s.truth);
  const auto ip = s.truth.camera.params();
  const auto pp = s.truth.axis.params();
  using J1 = ceres::Jet<double, 1>;
  std::array<J1, 9> ij;
  std::array<J1, 10> pj;
  for (int i = 0; i < 9; ++i) ij[i] = J1(ip[i]);
  for (int i = 0; i < 10; ++i) pj[i] = J1(pp[i]);
  for (double th : {-0.5, 0.1, 0.9})
    for (int id : {0, 7, 30, 53}) {
      const Eigen::Vector3d X = s.truth.target.point(id);
      const J1 Xt[3] = {J1(X.x()), J1(X.y()), J1(0)};
      J1 uv[2];
      projectAxisPoint(ij.data(), pj.data(), J1(th, 0), Xt, uv);
      const Eigen::Vector2d J = est.jacobian(th, id);
      EXPECT_NEAR(J.x(), uv[0].v[0], 1e-8 * (1 + std::abs(J.x())));
      EXPECT_NEAR(J.y(), uv[1].v[0], 1e-8 * (1 + std::abs(J.y())));
    }
}

TEST(AngleEstimator, NoiseFreeWholeTurn) {
  const Scene s = gonio::test::inPlaneScene();
  const AngleEstimator est(s.truth);
  std::mt19937_64 rng(1);
  for (double deg = -179.5; deg <= 180; deg += 7.25) {
    const AngleResult r = est.estimate(observe(s.truth, deg * kDeg, 0.0, rng));
    ASSERT_EQ(r.status, AngleStatus::kOk) << deg << ": " << angleStatusName(r.status);
    EXPECT_NEAR(wrapAngle(r.theta_rad - deg * kDeg) / kDeg, 0, 1e-7) << deg;
    EXPECT_EQ(r.points, s.truth.target.numPoints());
  }
  // The seam: exactly 180 deg is reported as +180, never -180.
  const AngleResult r = est.estimate(observe(s.truth, M_PI, 0.0, rng));
  ASSERT_TRUE(r.ok());
  EXPECT_GT(r.theta_rad, 0);
}

TEST(AngleEstimator, ReportedSigmaMatchesTheSpreadUnderNoise) {
  const Scene s = gonio::test::dongScene();
  const double sigma_px = 0.5;
  const AngleEstimator est(seenAtNoise(s.truth, sigma_px));
  std::mt19937_64 rng(2);
  double sum2 = 0, sum_sigma = 0;
  const int n = 300;
  for (int k = 0; k < n; ++k) {
    const double th = (10 + 70.0 * k / n) * kDeg;
    const AngleResult r = est.estimate(observe(s.truth, th, sigma_px, rng));
    ASSERT_TRUE(r.ok()) << angleStatusName(r.status);
    const double e = wrapAngle(r.theta_rad - th);
    EXPECT_LT(std::abs(e), 5 * r.sigma_rad);
    sum2 += e * e;
    sum_sigma += r.sigma_rad;
  }
  const double rms = std::sqrt(sum2 / n), mean_sigma = sum_sigma / n;
  EXPECT_NEAR(rms / mean_sigma, 1.0, 0.2);
}

TEST(AngleEstimator, OcclusionAndSpuriousPoints) {
  const Scene s = gonio::test::inPlaneScene();
  const AngleEstimator est(seenAtNoise(s.truth, 0.3));
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(0, 1);
  int answered = 0, trials = 0;
  for (double deg = -175; deg <= 180; deg += 11) {
    ++trials;
    // 40 % of the points hidden behind a straight edge at a random place and
    // direction, plus 12 spurious points anywhere in the image.
    const double phi = U(rng) * 2 * M_PI;
    std::vector<Eigen::Vector2d> all;
    projectAll(s.truth, deg * kDeg, &all);
    std::vector<double> proj;
    for (const auto& p : all) proj.push_back(p.x() * std::cos(phi) + p.y() * std::sin(phi));
    std::vector<double> sorted = proj;
    std::sort(sorted.begin(), sorted.end());
    const double cut = sorted[static_cast<size_t>(0.4 * sorted.size())];
    auto uv = observe(s.truth, deg * kDeg, 0.3, rng,
                      [&](int id, const Eigen::Vector2d&) { return proj[id] >= cut; });
    for (int k = 0; k < 12; ++k) uv.emplace_back(U(rng) * 640, U(rng) * 480);
    const AngleResult r = est.estimate(uv);
    if (!r.ok()) continue;
    ++answered;
    EXPECT_LT(std::abs(wrapAngle(r.theta_rad - deg * kDeg)) / kDeg, 0.1) << deg;
    EXPECT_GE(r.points, 28);
  }
  EXPECT_EQ(answered, trials);
}

TEST(AngleEstimator, FewPointsGiveNoAngle) {
  const Scene s = gonio::test::dongScene();
  const AngleEstimator est(s.truth);
  std::mt19937_64 rng(4);
  auto uv = observe(s.truth, 0.6, 0.2, rng, [](int id, const Eigen::Vector2d&) { return id < 4; });
  const AngleResult r = est.estimate(uv);
  EXPECT_EQ(r.status, AngleStatus::kTooFewPoints);
  EXPECT_EQ(est.estimate({}).status, AngleStatus::kNoTarget);
}

TEST(AngleEstimator, RandomPointsAreNeverAnAngle) {
  const Scene s = gonio::test::inPlaneScene();
  const AngleEstimator est(s.truth);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(0, 1);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<Eigen::Vector2d> uv;
    const int n = 20 + trial % 60;
    for (int k = 0; k < n; ++k) uv.emplace_back(U(rng) * 640, U(rng) * 480);
    EXPECT_FALSE(est.estimate(uv).ok()) << trial;
  }
}

TEST(AngleEstimator, WrongTargetIsNeverAnOkAngle) {
  // Calibrated for the in-plane scene's 9 x 6 board of 20 mm squares, shown another board
  // on the same axis (other squares, other size, or both) at every 5 deg of a whole turn,
  // three noise draws each: no answer may be ok, right or wrong angle. The calibrated
  // board in the same frames is the control: it must be ok, so the gates are not simply
  // refusing everything.
  const Scene s = gonio::test::inPlaneScene();
  constexpr double kNoisePx = 0.2;
  const AngleEstimator est(seenAtNoise(s.truth, kNoisePx));
  const std::vector<Target> wrong = {
      {Target::Type::kCheckerboard, 9, 6, 25.0},   // same size, larger squares
      {Target::Type::kCheckerboard, 9, 6, 16.0},   // same size, smaller squares
      {Target::Type::kCheckerboard, 7, 5, 25.0},   // smaller board, larger squares
      {Target::Type::kCheckerboard, 11, 8, 17.0},  // larger board, smaller squares
  };
  std::mt19937_64 rng(6);
  int frames = 0, right_ok = 0;
  for (double deg = -175; deg <= 180; deg += 5) {
    for (int draw = 0; draw < 3; ++draw) {
      ++frames;
      if (est.estimate(observe(s.truth, deg * kDeg, kNoisePx, rng)).ok()) ++right_ok;
      for (const Target& t : wrong) {
        AxisCalibration shown = s.truth;
        shown.target = t;
        const AngleResult r = est.estimate(observe(shown, deg * kDeg, kNoisePx, rng));
        EXPECT_FALSE(r.ok()) << t.cols << "x" << t.rows << " of " << t.square_mm << " mm at " << deg
                             << " deg (draw " << draw << "): ok at " << r.theta_rad / kDeg
                             << " deg";
      }
    }
  }
  EXPECT_GE(right_ok, frames * 95 / 100) << right_ok << " of " << frames;
}

TEST(AngleEstimator, SymmetricBoardOnTheAxisIsAmbiguous) {
  // The axis through the board's centre, board in the plane of rotation: the
  // image at theta and theta + 180 is the same point set.
  Scene s = gonio::test::inPlaneScene();
  s.truth.target = {Target::Type::kCheckerboard, 8, 6, 20.0};
  s.truth.axis.rvec_world_from_target =
      rvecFromRotation(Eigen::Matrix3d(Eigen::Vector3d(1, -1, -1).asDiagonal()));
  // target centre (70, 50) at the axis: origin at (-70, 50) in world => rotate the
  // world so the origin lies on +X_w: t = |(-70, 50)|, then R_wt gets Rz(-atan2).
  const double ang = std::atan2(50.0, -70.0);
  s.truth.axis.t_mm = std::hypot(70.0, 50.0);
  s.truth.axis.rvec_world_from_target =
      rvecFromRotation(Rz(-ang) * rotationFromRvec(s.truth.axis.rvec_world_from_target));
  s.truth.axis.rvec_cam_from_world =
      rvecFromRotation(rotationFromRvec(s.truth.axis.rvec_cam_from_world) * Rz(ang));
  // check the centre really is on the axis
  const Eigen::Vector3d c = s.truth.axis.targetPointInWorld({70, 50, 0});
  ASSERT_LT(c.head<2>().norm(), 1e-9);
  const AngleEstimator est(seenAtNoise(s.truth, 0.1));
  std::mt19937_64 rng(7);
  for (double deg : {-120.0, 10.0, 75.0}) {
    const AngleResult r = est.estimate(observe(s.truth, deg * kDeg, 0.1, rng));
    EXPECT_EQ(r.status, AngleStatus::kAmbiguous) << deg << " " << angleStatusName(r.status);
  }
}

TEST(AngleEstimator, ObliqueViewsBeyondTheEligibilityRatioAreRefused) {
  const Scene s = gonio::test::obliqueScene();
  AngleEstimatorOptions o;
  o.eligibility_ratio = 1.5;  // Dong 2015, sec. 5.B.1
  const AngleEstimator strict(seenAtNoise(s.truth, 0.1), o);
  o.eligibility_ratio = 0;  // check disabled
  const AngleEstimator lax(seenAtNoise(s.truth, 0.1), o);
  std::mt19937_64 rng(8);
  const auto uv = observe(s.truth, 50 * kDeg, 0.1, rng);  // nearly edge-on
  const AngleResult r = strict.estimate(uv);
  EXPECT_EQ(r.status, AngleStatus::kIneligible);
  EXPECT_GT(r.d_ratio, 1.5);
  EXPECT_TRUE(lax.estimate(uv).ok());
}

TEST(AngleEstimator, RefineFromLabeledPoints) {
  const Scene s = gonio::test::obliqueScene();
  const AngleEstimator est(s.truth);
  std::vector<Eigen::Vector2d> uv;
  projectAll(s.truth, -0.3, &uv);
  std::vector<int> ids(uv.size());
  for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
  const AngleResult r = est.refine(uv, ids, -0.25);
  EXPECT_NEAR(r.theta_rad, -0.3, 1e-9);
  EXPECT_EQ(r.points, static_cast<int>(uv.size()));
}

TEST(AngleEstimator, OptionsAreValidated) {
  AngleEstimatorOptions o;
  EXPECT_TRUE(o.validate().empty());
  o.eligibility_ratio = 0.5;
  EXPECT_FALSE(o.validate().empty());
  o = {};
  o.min_points = 1;
  EXPECT_FALSE(o.validate().empty());
}

TEST(AngleEstimator, CalibratedFromNoisyPointsFrom0p1To4Px) {
  // Calibrate from noisy points, measure noisy points: every ok angle lies
  // within 5 reported sigma (sigma includes the calibration's uncertainty).
  const Scene s = gonio::test::dongScene();
  for (const double sigma_px : {0.1, 1.0, 4.0}) {
    std::mt19937_64 rng(static_cast<uint64_t>(sigma_px * 10) + 11);
    std::vector<LabeledView> views;
    for (double deg : {0, 9, 18, 27, 36, 45, 54, 63, 72, 81, 88})
      views.push_back(gonio::test::noisyView(s.truth, deg * kDeg, sigma_px, rng, "c"));
    AxisCalibrationOptions co;
    co.intrinsics = s.truth.camera;
    const AxisCalibrationResult cal = calibrateAxis(s.truth.target, views, 640, 480, co);
    ASSERT_TRUE(cal.ok) << cal.error;
    AngleEstimatorOptions o;
    o.max_rms_px = 1.5 + 3 * sigma_px;
    o.outlier_px = 3 + 4 * sigma_px;
    o.max_sigma_deg = 5;
    const AngleEstimator est(cal.calibration, o);
    int ok = 0;
    const int n = 60;
    for (int k = 0; k < n; ++k) {
      const double th = (2 + 86.0 * k / n) * kDeg;
      const AngleResult r = est.estimate(observe(s.truth, th, sigma_px, rng));
      if (!r.ok()) continue;
      ++ok;
      EXPECT_LT(std::abs(wrapAngle(r.theta_rad - th)), 5 * r.sigma_rad)
          << "sigma " << sigma_px << " px, theta " << th / kDeg;
    }
    EXPECT_GE(ok, sigma_px <= 1 ? n : n / 2) << "sigma " << sigma_px << " px";
  }
}
