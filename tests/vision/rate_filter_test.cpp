// RateFilter::converged(): the rate is published only when the filter has one
// (issue 6, finding 5: a 0 deg/s rate went out as ok at start, after a
// reload and after a jump). The rate's 1-sigma is checked against the real
// error on a trajectory drawn from the filter's own motion model.
#include "gonio/vision/rate_filter.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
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
  // 0.05 deg answers at 500 fps: three of them give a rate of sigma ~60 deg/s;
  // the filter must wait until its covariance says the rate is within 5 deg/s.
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
  // for one frame is no motion the bank can explain.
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

TEST(RateFilterConvergence, AfterALostLockTheRateIsKnownOnlyAsFarAsItsSigmaSays) {
  // No answer for 0.2-0.8 s (the board lost, shorter than reset_gap_s) while
  // the rate fell from 20 to 15, 10 or 0 deg/s: the first answers after it
  // either carry no rate (the bank's sigma is above max_rate_sigma) or a
  // rate within 3 of its sigma of the truth; never the old rate as known.
  int unknown_first = 0;
  for (double after : {15.0, 10.0, 0.0}) {
    for (double gap : {0.2, 0.4, 0.8}) {
      RateFilter f;
      feedRamp(f, 0, 60, 0, 20 * kDeg);
      const double t_lost = 59 / kFps, t_mid = t_lost + gap / 2;
      auto theta = [&](double t) {
        return t < t_mid ? 20 * kDeg * t : 20 * kDeg * t_mid + after * kDeg * (t - t_mid);
      };
      for (int j = 0; j < 6; ++j) {
        const double t = t_lost + gap + j / kFps;
        f.update(t, theta(t), kSigma);
        if (j == 0 && !f.converged()) ++unknown_first;
        if (f.converged()) {
          EXPECT_LT(std::abs(f.rate() - after * kDeg), 3 * f.rateSigma())
              << "gap " << gap << " s, rate after " << after << ", answer " << j;
        }
      }
    }
  }
  EXPECT_GE(unknown_first, 7) << "of 9 lost locks, the first answer after most has no rate";
}

TEST(RateFilterConvergence, OrdinaryMotionNeverRestartsIt) {
  // A 20 deg, 0.5 Hz sine (63 deg/s peak, 197 deg/s^2 peak) with noise at
  // 30 fps: fast motion, yet no jump.
  RateFilter f;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0, kSigma);
  int unknown = 0;
  for (int k = 0; k < 30 * 20; ++k) {
    const double t = k / kFps;
    f.update(t, 20 * kDeg * std::sin(2 * M_PI * 0.5 * t) + noise(rng), kSigma);
    if (k >= 2 && !f.converged()) ++unknown;  // converged from the third answer on
  }
  EXPECT_EQ(f.restarts(), 0);
  EXPECT_EQ(unknown, 0);
}

TEST(RateFilterConvergence, RateSigmaMatchesTheErrorOnItsOwnModel) {
  // Truth drawn from a single model's own motion model (white jerk of the
  // density its bandwidth sets): the reported rate sigma must then be the
  // rate's real error.
  RateFilterOptions o;
  o.models = 1;
  o.bandwidth_hz = 4;
  RateFilter f(o);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01(0, 1);
  const double dt = 1 / kFps, q = kSigma * kSigma * dt * std::pow(2 * M_PI * 4, 6);
  // Exact discretisation of white jerk over dt, by its Cholesky factor.
  Eigen::Matrix3d Q;
  Q << std::pow(dt, 5) / 20, std::pow(dt, 4) / 8, std::pow(dt, 3) / 6, std::pow(dt, 4) / 8,
      std::pow(dt, 3) / 3, dt * dt / 2, std::pow(dt, 3) / 6, dt * dt / 2, dt;
  const Eigen::Matrix3d L = (q * Q).llt().matrixL();
  Eigen::Vector3d x(0, 10 * kDeg, 0);
  Eigen::Matrix3d F;
  F << 1, dt, dt * dt / 2, 0, 1, dt, 0, 0, 1;
  double s2 = 0, worst = 0;
  int count = 0;
  for (int k = 0; k < 30 * 200; ++k) {
    x = F * x + L * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
    f.update(k * dt, x[0] + kSigma * n01(rng), kSigma);
    if (k < 100) continue;
    const double z = (f.rate() - x[1]) / f.rateSigma();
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

// Issue 12: the rate judged by its total error (noise and lag) against the
// true rate of synthetic trajectories, next to causal frame differencing of
// the same noisy angles. Bounds from bench/README.md "Issue 12" (sigma
// 0.003 deg), with a margin for the shorter runs here.
namespace {

struct Trajectory {
  const char* name;
  double (*theta)(double);
  double (*omega)(double);
};

// Rate profile of a reversal: +-10 deg/s, turning over half a cosine of
// 0.3 s every 2 s (bounded jerk, like a rig's drive).
double reversalRate(double t) {
  const double p = std::fmod(t, 4.0), r = 10 * kDeg;
  if (p < 1.7) return r;
  if (p < 2.0) return r * std::cos(M_PI * (p - 1.7) / 0.3);
  if (p < 3.7) return -r;
  return -r * std::cos(M_PI * (p - 3.7) / 0.3);
}
double reversalAngle(double t) {
  const double p = std::fmod(t, 4.0), r = 10 * kDeg, k = 0.3 / M_PI;
  if (p < 1.7) return r * p;
  if (p < 2.0) return r * 1.7 + r * k * std::sin((p - 1.7) / k);
  if (p < 3.7) return r * 1.7 - r * (p - 2.0);
  return -r * k * std::sin((p - 3.7) / k);
}

const Trajectory kTrajectories[] = {
    {"hold", [](double) { return 0.3; }, [](double) { return 0.0; }},
    {"ramp 10 deg/s", [](double t) { return 10 * kDeg * t; }, [](double) { return 10 * kDeg; }},
    {"sine 0.5 Hz 8 deg", [](double t) { return 8 * kDeg * std::sin(M_PI * t); },
     [](double t) { return 8 * kDeg * M_PI * std::cos(M_PI * t); }},
    {"sine 2 Hz 1 deg", [](double t) { return kDeg * std::sin(4 * M_PI * t); },
     [](double t) { return kDeg * 4 * M_PI * std::cos(4 * M_PI * t); }},
    {"reversals", reversalAngle, reversalRate},
};

struct Errors {
  double filter = 0, differencing = 0, honesty = 0;  // RMS (rad/s, rad/s, 1)
  int unknown = 0;                                   // samples without a rate after warm-up
};

// 12 s of the trajectory at fps; the first second is warm-up.
Errors totalErrors(const Trajectory& tr, double fps, unsigned seed) {
  RateFilter f;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, kSigma);
  double prev = 0, s_f = 0, s_d = 0, s_z = 0;
  int n = 0;
  Errors e;
  for (int k = 0; k < 12 * fps; ++k) {
    const double t = k / fps, z = tr.theta(t) + noise(rng), truth = tr.omega(t);
    f.update(t, z, kSigma);
    if (t >= 1) {
      if (!f.converged()) {
        ++e.unknown;
      } else {
        s_f += std::pow(f.rate() - truth, 2);
        s_z += std::pow((f.rate() - truth) / f.rateSigma(), 2);
        s_d += std::pow((z - prev) * fps - truth, 2);
        ++n;
      }
    }
    prev = z;
  }
  e.filter = std::sqrt(s_f / n), e.differencing = std::sqrt(s_d / n),
  e.honesty = std::sqrt(s_z / n);
  return e;
}

}  // namespace

TEST(RateFilterTotalError, FarBelowFrameDifferencingOnEveryMotion) {
  // {fps, the largest ratio to frame differencing on any motion}: the bench
  // measures at most 0.39 (20 fps), 0.50 (60) and 0.29 (200).
  for (const auto& [fps, bound] : {std::pair{20.0, 0.45}, {60.0, 0.6}, {200.0, 0.36}}) {
    for (const Trajectory& tr : kTrajectories) {
      const Errors e = totalErrors(tr, fps, 5);
      EXPECT_EQ(e.unknown, 0) << tr.name << " at " << fps << " fps";
      EXPECT_LT(e.filter, bound * e.differencing)
          << tr.name << " at " << fps << " fps: filter " << e.filter / kDeg
          << " deg/s, differencing " << e.differencing / kDeg;
    }
  }
}

TEST(RateFilterTotalError, TheOldFilterLostToDifferencingOnASine) {
  // The motivating case of issue 12, now won: a 2 Hz, 1 deg sine at 200 fps,
  // where the constant-velocity filter's lag (2.1 deg/s RMS) was worse than
  // frame differencing's noise (0.9). The bank's error is 0.29 of it in the bench.
  const Errors e = totalErrors(kTrajectories[3], 200, 9);
  EXPECT_LT(e.filter, e.differencing / 2.5) << e.filter / kDeg << " vs " << e.differencing / kDeg;
  EXPECT_LT(e.filter / kDeg, 0.45);
}

TEST(RateFilterTotalError, NoDelayOnAConstantAcceleration) {
  // theta = a t^2 / 2: a filter with a delay D reads a (t - D). The
  // bank's models have none (constant acceleration or jerk); allow a tenth
  // of a frame.
  const double fps = 60, a = 50 * kDeg;
  RateFilter f;
  double sum = 0;
  int n = 0;
  for (int k = 0; k < 10 * fps; ++k) {
    const double t = k / fps;
    f.update(t, 0.5 * a * t * t, kSigma);
    if (t > 2 && f.converged()) sum += a * t - f.rate(), ++n;
  }
  ASSERT_GT(n, 0);
  const double delay_s = sum / n / a;
  EXPECT_LT(std::abs(delay_s), 0.1 / fps) << "delay " << delay_s * 1e3 << " ms";
}

TEST(RateFilterTotalError, SigmaRoughlyHonestOnSmoothMotion) {
  // RMS(error / sigma) over a hold, a ramp and the 0.5 Hz sine at 60 fps. The
  // bench's range over every motion and frame rate is 0.4-2.9 (not met
  // everywhere: holds read low, the 2 Hz sine at 200 fps high); on these it
  // must stay within [0.5, 1.5].
  for (int i = 0; i < 3; ++i) {
    const Errors e = totalErrors(kTrajectories[i], 60, 3);
    EXPECT_GT(e.honesty, 0.5) << kTrajectories[i].name;
    EXPECT_LT(e.honesty, 1.5) << kTrajectories[i].name;
  }
}
