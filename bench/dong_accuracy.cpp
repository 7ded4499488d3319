// Dong 2015, sec. 5.A, reproduced: m = 10 calibration frames at random angles
// in (0, 90) deg plus the reference, Gaussian noise sigma on the image points,
// 100 test angles in (0, 90) deg, e = max |error| over the test angles, mean
// over trials. Beside it: the RMS error and the Cramer-Rao bound on theta
// (first order, calibration noise propagated + the test frame's own noise:
// the bound for this two-stage estimator given these views).
//
//   build/bin/dong_accuracy [--trials N] [--mode sequence|known|both]
#include <ceres/jet.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "gonio/base/units.h"
#include "gonio/cli/scenes.h"
#include "gonio/vision/angle_estimator.h"
#include "gonio/vision/axis_calibration.h"
#include "gonio/vision/frame_measurer.h"

using namespace gonio;
using namespace gonio::vision;

namespace {

using gonio::base::kDeg;
constexpr int kN = 20;
// The gate a user would set for "never more than 0.5 deg off": sigma <= 0.5 / 4.
constexpr double kGateDeg = 0.5 / 4;  // 9 intrinsics + 10 p_out + theta
using Jet = ceres::Jet<double, kN>;

// d(u,v)/d(intr, pout, theta) of every target point at theta (2n x 20).
Eigen::MatrixXd jacobianAll(const AxisCalibration& c, double theta) {
  const auto ip = c.camera.params();
  const auto pp = c.axis.params();
  Jet intr[9], pout[10];
  for (int i = 0; i < 9; ++i) intr[i] = Jet(ip[i], i);
  for (int i = 0; i < 10; ++i) pout[i] = Jet(pp[i], 9 + i);
  const Jet th(theta, 19);
  const int n = c.target.numPoints();
  Eigen::MatrixXd J(2 * n, kN);
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d X = c.target.point(k);
    const Jet Xt[3] = {Jet(X.x()), Jet(X.y()), Jet(0.0)};
    Jet uv[2];
    projectAxisPoint(intr, pout, th, Xt, uv);
    J.row(2 * k) = uv[0].v.transpose();
    J.row(2 * k + 1) = uv[1].v.transpose();
  }
  return J;
}

// Variance of the test-angle estimate per unit noise variance (sigma = 1 px):
// calibration information from the views at `calib_deg` (reference first,
// theta_0 fixed), intrinsics free (`free_intr`: which of the 9) or known.
struct Bound {
  Eigen::MatrixXd cov_p;  // covariance of [free intrinsics, p_out] per unit sigma^2
  std::vector<int> free_intr;
};

Bound calibrationBound(const AxisCalibration& c, const std::vector<double>& calib_rad,
                       const std::vector<int>& free_intr) {
  const int P = static_cast<int>(free_intr.size()) + 10;
  const int m = static_cast<int>(calib_rad.size());
  const int cols = P + (m - 1);
  Eigen::MatrixXd F = Eigen::MatrixXd::Zero(cols, cols);
  for (int v = 0; v < m; ++v) {
    const Eigen::MatrixXd J = jacobianAll(c, calib_rad[v]);
    Eigen::MatrixXd Js = Eigen::MatrixXd::Zero(J.rows(), cols);
    for (size_t i = 0; i < free_intr.size(); ++i) Js.col(i) = J.col(free_intr[i]);
    for (int i = 0; i < 10; ++i) Js.col(free_intr.size() + i) = J.col(9 + i);
    if (v > 0) Js.col(P + v - 1) = J.col(19);
    F += Js.transpose() * Js;
  }
  const Eigen::MatrixXd C = F.ldlt().solve(Eigen::MatrixXd::Identity(cols, cols));
  return {C.topLeftCorner(P, P), free_intr};
}

double testVariance(const AxisCalibration& c, const Bound& b, double theta, double* meas_only) {
  const Eigen::MatrixXd J = jacobianAll(c, theta);
  const Eigen::VectorXd Jt = J.col(19);
  const double a = Jt.squaredNorm();
  const int P = static_cast<int>(b.free_intr.size()) + 10;
  Eigen::MatrixXd Jp(J.rows(), P);
  for (size_t i = 0; i < b.free_intr.size(); ++i) Jp.col(i) = J.col(b.free_intr[i]);
  for (int i = 0; i < 10; ++i) Jp.col(b.free_intr.size() + i) = J.col(9 + i);
  const Eigen::RowVectorXd g = (Jt.transpose() * Jp) / a;
  *meas_only = 1 / a;
  return 1 / a + (g * b.cov_p * g.transpose())(0, 0);
}

std::vector<Eigen::Vector2d> projectAll(const AxisCalibration& c, double theta) {
  const Eigen::Isometry3d T = c.axis.camFromTarget(theta);
  std::vector<Eigen::Vector2d> uv;
  for (int i = 0; i < c.target.numPoints(); ++i)
    uv.push_back(project(c.camera, T * c.target.point(i)));
  return uv;
}

// What one row adds up over its trials.
struct Tally {
  double sum_e = 0, sum2 = 0, sum_var = 0, sum_meas = 0, sum_sigma2 = 0, gated_max = 0;
  int blunders = 0, gated_answered = 0, gated_gross = 0;
  int nerr = 0, nvar = 0, ntrial = 0;
  int answered = 0, total = 0, gross_ok = 0;
  double calib_ms = 0, est_us = 0;
};

// One trial's random source and distributions, shared by its calibration
// views and its test angles (the draws stay in the protocol's order).
struct Draws {
  std::mt19937_64 rng;
  std::uniform_real_distribution<double> U;
  std::normal_distribution<double> N{0, 1};
};

bool parseArgs(int argc, char** argv, int* trials, std::string* mode) {
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--trials") && i + 1 < argc)
      *trials = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--mode") && i + 1 < argc)
      *mode = argv[++i];
    else {
      std::fprintf(stderr, "usage: dong_accuracy [--trials N] [--mode sequence|known|both]\n");
      return false;
    }
  }
  return true;
}

// The views at the angles `calib` (reference first), noise sigma on every point.
std::vector<LabeledView> calibrationViews(const AxisCalibration& truth,
                                          const std::vector<double>& calib, double sigma,
                                          Draws& d) {
  std::vector<LabeledView> views;
  for (size_t v = 0; v < calib.size(); ++v) {
    LabeledView lv;
    lv.name = "c" + std::to_string(v);
    const auto uv = projectAll(truth, calib[v]);
    for (size_t k = 0; k < uv.size(); ++k) {
      lv.ids.push_back(static_cast<int>(k));
      lv.uv.push_back(uv[k] + sigma * Eigen::Vector2d(d.N(d.rng), d.N(d.rng)));
    }
    views.push_back(std::move(lv));
  }
  return views;
}

// Gates scaled to the simulated noise: the paper's protocol measures
// every test angle; the default gates are for a real detector (~0.05 px).
FrameMeasurerOptions measurerOptions(double sigma) {
  AngleEstimatorOptions eo;
  eo.max_rms_px = 1.5 + 3 * sigma;
  // Answer only where the estimate's own sigma (test frame + calibration)
  // keeps a 0.5 deg error beyond 4 sigma.
  eo.max_sigma_deg = 90;  // gate applied below, so both views come from one run
  eo.outlier_px = 3 + 4 * sigma;
  FrameMeasurerOptions fo;
  fo.estimator = eo;
  return fo;
}

// One answered test angle `beta` with result `r` into the tally.
void tallyAnswer(const AxisCalibration& truth, const Bound& bound, double beta,
                 const AngleResult& r, double* e, Tally* t) {
  const double err_deg = std::abs(wrapAngle(r.theta_rad - beta)) / kDeg;
  if (err_deg > 0.5 && err_deg > 5 * r.sigma_rad / kDeg) ++t->blunders;
  if (r.sigma_rad <= kGateDeg * kDeg) {
    ++t->gated_answered;
    t->gated_max = std::max(t->gated_max, err_deg);
    if (err_deg > 0.5) ++t->gated_gross;
  }
  double meas = 0;  // bound over the answered frames: like with like
  t->sum_var += testVariance(truth, bound, beta, &meas);
  t->sum_meas += meas;
  ++t->nvar;
  t->sum_sigma2 += r.sigma_rad * r.sigma_rad;
  ++t->answered;
  const double err = std::abs(wrapAngle(r.theta_rad - beta)) / kDeg;
  if (err > 0.5) ++t->gross_ok;
  *e = std::max(*e, err);
  t->sum2 += err * err;
  ++t->nerr;
}

// 100 test angles, shuffled noisy points, measured with `est`; returns the
// trial's max error (deg) and adds the mean time per angle to t->est_us.
double testAngles(const AxisCalibration& truth, const FrameMeasurer& est, const Bound& bound,
                  double sigma, Draws& d, Tally* t) {
  double e = 0;
  std::chrono::duration<double, std::micro> est_time{0};
  for (int k = 0; k < 100; ++k) {
    const double beta = d.U(d.rng) * kDeg;
    auto uv = projectAll(truth, beta);
    for (auto& p : uv) p += sigma * Eigen::Vector2d(d.N(d.rng), d.N(d.rng));
    std::shuffle(uv.begin(), uv.end(), d.rng);
    const auto t1 = std::chrono::steady_clock::now();
    const AngleResult r = est.measurePoints(uv);
    est_time += std::chrono::steady_clock::now() - t1;
    ++t->total;
    if (!r.ok()) continue;
    tallyAnswer(truth, bound, beta, r, &e, t);
  }
  t->est_us += est_time.count() / 100;
  return e;
}

// One trial: calibrate from 10 random views + the reference, then the test angles.
void runTrial(const AxisCalibration& truth, bool known, const std::vector<int>& free_intr,
              double lo, double hi, double sigma, int trial, Tally* t) {
  Draws d{std::mt19937_64(1000 * trial + static_cast<int>(sigma * 100) + (known ? 7 : 0)),
          std::uniform_real_distribution<double>(lo, hi)};
  std::vector<double> calib = {0.0};
  for (int i = 0; i < 10; ++i) calib.push_back(d.U(d.rng) * kDeg);
  const std::vector<LabeledView> views = calibrationViews(truth, calib, sigma, d);
  AxisCalibrationOptions o;
  if (known) o.intrinsics = truth.camera;
  const auto t0 = std::chrono::steady_clock::now();
  const AxisCalibrationResult cal = calibrateAxis(truth.target, views, 640, 480, o);
  t->calib_ms +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!cal.ok) {
    std::fprintf(stderr, "trial %d sigma %.1f: calibration failed: %s\n", trial, sigma,
                 cal.error.c_str());
    return;
  }
  ++t->ntrial;
  const Bound bound = calibrationBound(truth, calib, free_intr);
  const FrameMeasurer est(cal.calibration, measurerOptions(sigma));
  t->sum_e += testAngles(truth, est, bound, sigma, d, t);
}

void printHeader(bool known, int trials) {
  std::printf("\n### Intrinsics %s (m = 10 + reference, 100 test angles, %d trials)\n\n",
              known ? "known and fixed" : "estimated from the rotation sequence (Dong's way)",
              trials);
  std::printf(
      "| sigma px | mean e (deg) | RMS err (deg) | CRB RMS (deg) | RMS / CRB | CRB test frame "
      "only (deg) | reported sigma RMS (deg) | answered | ok with err > 0.5 deg | blunders (> "
      "0.5 deg and > 5 sigma) | answered, gate sigma <= 0.125 deg | max err gated (deg) | gated "
      "ok with err > 0.5 deg | calib ms | angle us |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
}

void printRow(double sigma, int trials, const Tally& t) {
  const double mean_e_deg = t.sum_e / std::max(1, t.ntrial);
  const double rms_deg = std::sqrt(t.sum2 / std::max(1, t.nerr));
  const double crb_rms_deg = sigma * std::sqrt(t.sum_var / std::max(1, t.nvar)) / kDeg;
  const double crb_meas_deg = sigma * std::sqrt(t.sum_meas / std::max(1, t.nvar)) / kDeg;
  const double calib_ms = t.calib_ms / trials;
  const double est_us = t.est_us / std::max(1, t.ntrial);
  char ratio[32] = "-";
  if (sigma > 0 && t.nvar > 0) std::snprintf(ratio, sizeof ratio, "%.3f", rms_deg / crb_rms_deg);
  const double rep = std::sqrt(t.sum_sigma2 / std::max(1, t.nvar)) / kDeg;
  std::printf(
      "| %.1f | %.4f | %.4f | %.4f | %s | %.4f | %.4f | %d/%d | %d | %d | %d/%d | %.4f | %d | "
      "%.1f | %.0f |\n",
      sigma, mean_e_deg, rms_deg, crb_rms_deg, ratio, crb_meas_deg, rep, t.answered, t.total,
      t.gross_ok, t.blunders, t.gated_answered, t.total, t.gated_max, t.gated_gross, calib_ms,
      est_us);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  int trials = 100;
  std::string mode = "both";
  if (!parseArgs(argc, argv, &trials, &mode)) return 2;
  auto scene = cli::makeScene("dong", cli::nominalTarget());
  if (!scene) {
    std::fprintf(stderr, "dong_accuracy: %s\n", scene.error().c_str());
    return 1;
  }
  AxisCalibration truth{scene->camera, scene->target, scene->axis};
  const double lo = scene->calib_min_deg, hi = scene->calib_max_deg;
  const std::vector<double> sigmas = {0, 0.1, 0.5, 1, 1.5, 2, 2.5, 3, 3.5, 4};
  std::vector<std::string> modes;
  if (mode == "both" || mode == "sequence") modes.push_back("sequence");
  if (mode == "both" || mode == "known") modes.push_back("known");

  for (const std::string& md : modes) {
    const bool known = md == "known";
    std::vector<int> free_intr;
    if (!known) free_intr = {0, 1, 2, 3, 4, 5, 6, 7};  // k3 fixed (AxisCalibrationOptions::fix_k3)
    printHeader(known, trials);
    for (double sigma : sigmas) {
      Tally t;
      for (int trial = 0; trial < trials; ++trial)
        runTrial(truth, known, free_intr, lo, hi, sigma, trial, &t);
      printRow(sigma, trials, t);
    }
  }
  return 0;
}
