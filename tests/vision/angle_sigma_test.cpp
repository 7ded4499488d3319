// The reported 1-sigma of an angle follows its error (issue 6): on points with
// known Gaussian noise RMS(err / sigma) is near 1 over many calibrations and
// test frames; a frame whose corners carry a bias reports a larger sigma; an
// undetermined calibration direction gives an infinite sigma (uncertain, never ok).
#include "gonio/vision/angle_sigma.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "gonio/base/units.h"
#include "gonio/vision/angle_estimator.h"
#include "gonio/vision/axis_calibration.h"
#include "synthetic.h"

using namespace gonio::vision;

namespace {

using gonio::base::kDeg;

std::vector<Eigen::Vector2d> noisyShuffled(const AxisCalibration& c, double theta, double sigma,
                                           std::mt19937_64& rng) {
  std::vector<Eigen::Vector2d> uv;
  gonio::test::projectAll(c, theta, &uv);
  std::normal_distribution<double> n(0, sigma);
  for (auto& p : uv) p += Eigen::Vector2d(n(rng), n(rng));
  std::shuffle(uv.begin(), uv.end(), rng);
  return uv;
}

AxisCalibration calibrate(const AxisCalibration& truth, double sigma, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0, 90);
  std::vector<LabeledView> views{gonio::test::noisyView(truth, 0, sigma, rng, "c0")};
  for (int v = 1; v <= 10; ++v)
    views.push_back(gonio::test::noisyView(truth, U(rng) * kDeg, sigma, rng, "c"));
  const AxisCalibrationResult cal = calibrateAxis(truth.target, views, 640, 480);
  EXPECT_TRUE(cal.ok) << cal.error;
  return cal.calibration;
}

TEST(CornerNoise, TheLargerOfTheFrameAndTheCalibrationLevel) {
  // 10 points, sum of squares 19 px^2 over 2 * 10 - 1 = 19 dof: 1 px^2.
  EXPECT_DOUBLE_EQ(cornerNoiseVariance(19.0, 10, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(cornerNoiseVariance(19.0, 10, 1.0), 1.0);  // calibration 0.5 px^2
  EXPECT_DOUBLE_EQ(cornerNoiseVariance(1.9, 10, 1.0), 0.5);   // frame 0.1 px^2
  EXPECT_DOUBLE_EQ(measurementSigma(4.0, 16.0), 0.5);
  EXPECT_TRUE(std::isinf(measurementSigma(1.0, 0.0)));
}

TEST(AngleSigma, FollowsTheErrorOnPointsWithKnownNoise) {
  const auto s = gonio::test::dongScene();
  for (const double sigma_px : {0.1, 1.0}) {
    std::mt19937_64 rng(static_cast<uint64_t>(sigma_px * 100) + 3);
    double sum_z2 = 0, max_z = 0;
    int n = 0;
    for (int trial = 0; trial < 12; ++trial) {
      const AngleEstimator est(calibrate(s.truth, sigma_px, rng), [&] {
        AngleEstimatorOptions o;
        o.max_sigma_deg = 90;
        o.max_rms_px = 1.5 + 3 * sigma_px;
        o.outlier_px = 3 + 4 * sigma_px;
        return o;
      }());
      std::uniform_real_distribution<double> U(0, 90);
      for (int k = 0; k < 25; ++k) {
        const double th = U(rng) * kDeg;
        const AngleResult r = est.estimate(noisyShuffled(s.truth, th, sigma_px, rng));
        ASSERT_TRUE(r.ok()) << angleStatusName(r.status);
        const double z = wrapAngle(r.theta_rad - th) / r.sigma_rad;
        sum_z2 += z * z;
        max_z = std::max(max_z, std::abs(z));
        ++n;
      }
    }
    const double rms_z = std::sqrt(sum_z2 / n);
    EXPECT_GE(rms_z, 0.8) << sigma_px << " px";
    EXPECT_LE(rms_z, 1.25) << sigma_px << " px";
    EXPECT_LE(max_z, 4.0) << sigma_px << " px";
  }
}

TEST(AngleSigma, BiasedCornersGiveALargerSigma) {
  const auto s = gonio::test::dongScene();
  std::mt19937_64 rng(21);
  const AxisCalibration cal = calibrate(s.truth, 0.05, rng);
  const AngleEstimator est(cal);
  const double th = 40 * kDeg;
  const std::vector<Eigen::Vector2d> clean = noisyShuffled(s.truth, th, 0.05, rng);
  // A per-corner bias of 0.3 px in random directions (a poorer detector).
  std::vector<Eigen::Vector2d> biased = clean;
  std::uniform_real_distribution<double> phi(0, 2 * M_PI);
  for (auto& p : biased) {
    const double a = phi(rng);
    p += 0.3 * Eigen::Vector2d(std::cos(a), std::sin(a));
  }
  AngleEstimatorOptions loose;
  loose.max_sigma_deg = 90;
  // 0.3 px of bias is six times what the calibration saw: the moved-camera
  // test would refuse it (rightly); here only the sigma is under test.
  loose.mismatch_floor_px = 1.0;
  const AngleEstimator est_loose(cal, loose);
  const AngleResult a = est_loose.estimate(clean), b = est_loose.estimate(biased);
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok());
  EXPECT_GT(b.sigma_meas_rad, 3 * a.sigma_meas_rad);
  EXPECT_GT(b.sigma_rad, a.sigma_rad);
  // Exact points fit far better than the calibration did: sigma_meas stays at
  // the calibration's noise level (about that of the clean frame), not ~0.
  const AngleResult e = est_loose.estimate(noisyShuffled(s.truth, th, 0.0, rng));
  ASSERT_TRUE(e.ok());
  EXPECT_LT(e.rms_px, 0.01);
  EXPECT_GT(e.sigma_meas_rad, 0.6 * a.sigma_meas_rad);
  EXPECT_LT(e.sigma_meas_rad, 1.6 * a.sigma_meas_rad);
  EXPECT_TRUE(est.estimate(clean).ok());
}

TEST(AngleSigma, UndeterminedCalibrationDirectionIsUncertainNeverOk) {
  const auto s = gonio::test::dongScene();
  std::mt19937_64 rng(5);
  AxisCalibration cal = calibrate(s.truth, 0.1, rng);
  const AngleEstimator finite(cal);
  const std::vector<Eigen::Vector2d> uv = noisyShuffled(s.truth, 30 * kDeg, 0.1, rng);
  const AngleResult r0 = finite.estimate(uv);
  ASSERT_TRUE(r0.ok()) << angleStatusName(r0.status);
  EXPECT_TRUE(std::isfinite(r0.sigma_cal_rad));
  // fx undetermined: the covariance helper's +inf variance, 0 covariances.
  cal.covariance.row(0).setZero();
  cal.covariance.col(0).setZero();
  cal.covariance(0, 0) = std::numeric_limits<double>::infinity();
  AngleEstimatorOptions o;
  o.max_sigma_deg = 1e6;  // even the loosest gate refuses an infinite sigma
  const AngleEstimator est(cal, o);
  const AngleResult r = est.estimate(uv);
  EXPECT_TRUE(std::isinf(r.sigma_cal_rad));
  EXPECT_TRUE(std::isinf(r.sigma_rad));
  EXPECT_EQ(r.status, AngleStatus::kUncertain);
}

}  // namespace
