// RateFilter::converged(): the rate is published only when the filter has one
// (issue 6, finding 5: a 0 deg/s rate went out as ok at start, after a
// reload and after a jump). The rate's 1-sigma is checked against the real
// error on a trajectory drawn from the filter's own motion model.
#include "gonio/vision/rate_filter.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "gonio/base/units.h"

using namespace gonio::vision;

namespace {

using gonio::base::kDeg;
constexpr double kFps = 30;
constexpr double kSigma = 0.003 * kDeg;  // a tracked answer's sigma (bench/README.md)

// Feeds a ramp theta = theta0 + rate * t at kFps from frame k0 to k1 (exclusive).
void feedRamp(RateFilter& f, int k0, int k1, double theta0, double rate, double sigma = kSigma) {
  for (int k = k0; k < k1; ++k) {
    const double t = k / kFps;
    f.update(t, theta0 + rate * t, sigma);
  }
}

// Updates until converged() (at most `limit`); returns how many it took.
int updatesUntilConverged(RateFilter& f, int k0, double theta0, double rate, int limit) {
  for (int n = 1; n <= limit; ++n) {
    const double t = (k0 + n - 1) / kFps;
    f.update(t, theta0 + rate * t, kSigma);
    if (f.converged()) return n;
  }
  return -1;
}

}  // namespace

TEST(RateFilterConvergence, UnknownAtStartKnownAfterMinUpdates) {
  RateFilter f;
  EXPECT_FALSE(f.converged());
  EXPECT_TRUE(std::isinf(f.rateSigma())) << "an empty filter has no rate";
  const double rate = 12 * kDeg;
  f.update(0, 0, kSigma);
  EXPECT_FALSE(f.converged()) << "one measurement gives no rate";
  EXPECT_TRUE(std::isinf(f.rateSigma()));
  EXPECT_EQ(f.rate(), 0.0);  // the placeholder that must never go out as a standstill
  f.update(1 / kFps, rate / kFps, kSigma);
  EXPECT_TRUE(f.initialised());
  EXPECT_FALSE(f.converged()) << "two measurements: below min_updates (3)";
  f.update(2 / kFps, 2 * rate / kFps, kSigma);
  ASSERT_TRUE(f.converged()) << "rate sigma " << f.rateSigma() / kDeg << " deg/s";
  EXPECT_EQ(f.updates(), 3);
  EXPECT_LT(f.rateSigma(), RateFilterOptions{}.max_rate_sigma_rad_s);
  EXPECT_NEAR(f.rate(), rate, 3 * f.rateSigma());
  feedRamp(f, 3, 60, 0, rate);
  EXPECT_TRUE(f.converged());
  EXPECT_NEAR(f.rate() / kDeg, 12, 0.01);
  EXPECT_EQ(f.restarts(), 0);
}

TEST(RateFilterConvergence, WaitsForTheRateSigmaOnNoisyAnswers) {
  // 0.05 deg answers at 500 fps: two of them give a rate of sigma ~35 deg/s;
  // the filter must wait until its covariance says the rate is within 1 deg/s.
  RateFilterOptions o;
  RateFilter f(o);
  std::mt19937_64 rng(7);
  const double sigma = 0.05 * kDeg, fps = 500, rate = 20 * kDeg;
  std::normal_distribution<double> noise(0, sigma);
  int first = -1;
  double sigma_before = 0;
  for (int k = 0; k < 500 && first < 0; ++k) {
    const double t = k / fps;
    sigma_before = f.rateSigma();
    f.update(t, rate * t + noise(rng), sigma);
    if (f.converged()) first = k + 1;
  }
  ASSERT_GT(first, o.min_updates) << "converged on the minimum count despite a rate sigma of "
                                  << sigma_before / kDeg << " deg/s";
  EXPECT_GT(sigma_before, o.max_rate_sigma_rad_s);
  EXPECT_LE(f.rateSigma(), o.max_rate_sigma_rad_s);
  EXPECT_NEAR(f.rate(), rate, 4 * f.rateSigma());
}

TEST(RateFilterConvergence, AJumpMakesTheRateUnknownUntilItReconverges) {
  RateFilter f;
  const double rate = 20 * kDeg;
  feedRamp(f, 0, 60, 0, rate);
  ASSERT_TRUE(f.converged());
  // A step of 10 deg between two frames (tare, a bump, a re-lock): 300 deg/s
  // for one frame is no constant-velocity motion.
  const double t = 60 / kFps, jumped = rate * t + 10 * kDeg;
  f.update(t, jumped, kSigma);
  EXPECT_FALSE(f.converged());
  EXPECT_EQ(f.restarts(), 1);
  EXPECT_EQ(f.updates(), 1);
  EXPECT_TRUE(std::isinf(f.rateSigma()));
  EXPECT_EQ(updatesUntilConverged(f, 61, 10 * kDeg, rate, 50), 2) << "3 updates from the jump";
  EXPECT_NEAR(f.rate(), rate, 3 * f.rateSigma());
}

TEST(RateFilterConvergence, ResetAndGapsMakeTheRateUnknown) {
  RateFilter f;
  feedRamp(f, 0, 30, 0, 5 * kDeg);
  ASSERT_TRUE(f.converged());
  f.reset();  // what goniod does on a calibration reload
  EXPECT_FALSE(f.converged());
  EXPECT_FALSE(f.initialised());
  EXPECT_TRUE(std::isinf(f.rateSigma()));
  EXPECT_EQ(updatesUntilConverged(f, 30, 0, 5 * kDeg, 50), 3);

  // No answer for longer than reset_gap_s (1 s): the old rate says nothing now.
  const double t = 35 / kFps + 1.5;
  f.update(t, 0.1, kSigma);
  EXPECT_FALSE(f.converged());
  EXPECT_EQ(f.updates(), 1);
  EXPECT_EQ(f.restarts(), 1);
}

TEST(RateFilterConvergence, OrdinaryMotionNeverRestartsIt) {
  // A 20 deg, 0.5 Hz sine (63 deg/s peak, 197 deg/s^2 peak) with noise at
  // 30 fps: far beyond the model's 1 deg/s^2 accelerations, yet no jump.
  RateFilter f;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0, kSigma);
  int unknown = 0;
  for (int k = 0; k < 30 * 20; ++k) {
    const double t = k / kFps;
    f.update(t, 20 * kDeg * std::sin(2 * M_PI * 0.5 * t) + noise(rng), kSigma);
    if (k >= 2 && !f.converged()) ++unknown;
  }
  EXPECT_EQ(f.restarts(), 0);
  EXPECT_EQ(unknown, 0);
}

TEST(RateFilterConvergence, RateSigmaMatchesTheErrorOnItsOwnModel) {
  // Truth drawn from the filter's model (white acceleration of density q):
  // the reported rate sigma must then be the rate's real error.
  RateFilterOptions o;
  o.accel_noise_rad_s2 = 5 * kDeg;
  RateFilter f(o);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01(0, 1);
  const double dt = 1 / kFps, q = o.accel_noise_rad_s2 * o.accel_noise_rad_s2;
  // Exact discretisation: [theta, omega] gets noise with covariance q [dt^3/3 dt^2/2; dt^2/2 dt].
  const double l11 = std::sqrt(q * dt * dt * dt / 3), l21 = q * dt * dt / 2 / l11;
  const double l22 = std::sqrt(q * dt - l21 * l21);
  double theta = 0, omega = 10 * kDeg, s2 = 0, worst = 0;
  int count = 0;
  for (int k = 0; k < 30 * 200; ++k) {
    const double a = n01(rng), b = n01(rng);
    theta += omega * dt + l11 * a;
    omega += l21 * a + l22 * b;
    f.update(k * dt, theta + kSigma * n01(rng), kSigma);
    if (k < 100) continue;
    const double z = (f.rate() - omega) / f.rateSigma();
    s2 += z * z;
    worst = std::max(worst, std::abs(z));
    ++count;
  }
  const double rms = std::sqrt(s2 / count);
  EXPECT_GT(rms, 0.85);
  EXPECT_LT(rms, 1.15);
  EXPECT_LT(worst, 5.0);
  EXPECT_EQ(f.restarts(), 0);
}

TEST(RateFilterOptions, ExplainsWhatIsWrong) {
  EXPECT_EQ(RateFilterOptions{}.validate(), "");
  RateFilterOptions o;
  o.min_updates = 1;
  EXPECT_NE(o.validate().find("min_updates"), std::string::npos) << o.validate();
  o = {};
  o.max_rate_sigma_rad_s = 0;
  EXPECT_NE(o.validate().find("max_rate_sigma"), std::string::npos) << o.validate();
  o.max_rate_sigma_rad_s = std::nan("");
  EXPECT_NE(o.validate().find("max_rate_sigma"), std::string::npos) << o.validate();
}
