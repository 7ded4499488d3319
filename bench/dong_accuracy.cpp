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

struct Row {
  double sigma;
  double mean_e_deg = 0, rms_deg = 0, crb_rms_deg = 0, crb_meas_deg = 0;
  int answered = 0, total = 0, gross_ok = 0;
  double calib_ms = 0, est_us = 0;
};

}  // namespace

int main(int argc, char** argv) {
  int trials = 100;
  std::string mode = "both";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--trials") && i + 1 < argc)
      trials = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--mode") && i + 1 < argc)
      mode = argv[++i];
    else {
      std::fprintf(stderr, "usage: dong_accuracy [--trials N] [--mode sequence|known|both]\n");
      return 2;
    }
  }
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
    std::printf("\n### Intrinsics %s (m = 10 + reference, 100 test angles, %d trials)\n\n",
                known ? "known and fixed" : "estimated from the rotation sequence (Dong's way)",
                trials);
    std::printf(
        "| sigma px | mean e (deg) | RMS err (deg) | CRB RMS (deg) | RMS / CRB | CRB test frame "
        "only (deg) | reported sigma RMS (deg) | answered | ok with err > 0.5 deg | blunders (> "
        "0.5 deg and > 5 sigma) | answered, gate sigma <= 0.125 deg | max err gated (deg) | gated "
        "ok with err > 0.5 deg | calib ms | angle us |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (double sigma : sigmas) {
      Row row{sigma};
      double sum_e = 0, sum2 = 0, sum_var = 0, sum_meas = 0, sum_sigma2 = 0, gated_max = 0;
      int blunders = 0, gated_answered = 0, gated_gross = 0;
      int nerr = 0, nvar = 0, ntrial = 0;
      for (int trial = 0; trial < trials; ++trial) {
        std::mt19937_64 rng(1000 * trial + static_cast<int>(sigma * 100) + (known ? 7 : 0));
        std::uniform_real_distribution<double> U(lo, hi);
        std::normal_distribution<double> N(0, 1);
        std::vector<double> calib = {0.0};
        for (int i = 0; i < 10; ++i) calib.push_back(U(rng) * kDeg);
        std::vector<LabeledView> views;
        for (size_t v = 0; v < calib.size(); ++v) {
          LabeledView lv;
          lv.name = "c" + std::to_string(v);
          const auto uv = projectAll(truth, calib[v]);
          for (size_t k = 0; k < uv.size(); ++k) {
            lv.ids.push_back(static_cast<int>(k));
            lv.uv.push_back(uv[k] + sigma * Eigen::Vector2d(N(rng), N(rng)));
          }
          views.push_back(std::move(lv));
        }
        AxisCalibrationOptions o;
        if (known) o.intrinsics = truth.camera;
        const auto t0 = std::chrono::steady_clock::now();
        const AxisCalibrationResult cal = calibrateAxis(truth.target, views, 640, 480, o);
        row.calib_ms +=
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        if (!cal.ok) {
          std::fprintf(stderr, "trial %d sigma %.1f: calibration failed: %s\n", trial, sigma,
                       cal.error.c_str());
          continue;
        }
        ++ntrial;
        const Bound bound = calibrationBound(truth, calib, free_intr);
        // Gates scaled to the simulated noise: the paper's protocol measures
        // every test angle; the default gates are for a real detector (~0.05 px).
        AngleEstimatorOptions eo;
        eo.max_rms_px = 1.5 + 3 * sigma;
        // Answer only where the estimate's own sigma (test frame + calibration)
        // keeps a 0.5 deg error beyond 4 sigma.
        eo.max_sigma_deg = 90;  // gate applied below, so both views come from one run
        eo.outlier_px = 3 + 4 * sigma;
        FrameMeasurerOptions fo;
        fo.estimator = eo;
        const FrameMeasurer est(cal.calibration, fo);
        double e = 0;
        std::chrono::duration<double, std::micro> est_time{0};
        for (int k = 0; k < 100; ++k) {
          const double beta = U(rng) * kDeg;
          auto uv = projectAll(truth, beta);
          for (auto& p : uv) p += sigma * Eigen::Vector2d(N(rng), N(rng));
          std::shuffle(uv.begin(), uv.end(), rng);
          const auto t1 = std::chrono::steady_clock::now();
          const AngleResult r = est.measurePoints(uv);
          est_time += std::chrono::steady_clock::now() - t1;
          ++row.total;
          if (!r.ok()) continue;
          const double err_deg = std::abs(wrapAngle(r.theta_rad - beta)) / kDeg;
          if (err_deg > 0.5 && err_deg > 5 * r.sigma_rad / kDeg) ++blunders;
          if (r.sigma_rad <= kGateDeg * kDeg) {
            ++gated_answered;
            gated_max = std::max(gated_max, err_deg);
            if (err_deg > 0.5) ++gated_gross;
          }
          double meas = 0;  // bound over the answered frames: like with like
          sum_var += testVariance(truth, bound, beta, &meas);
          sum_meas += meas;
          ++nvar;
          sum_sigma2 += r.sigma_rad * r.sigma_rad;
          ++row.answered;
          const double err = std::abs(wrapAngle(r.theta_rad - beta)) / kDeg;
          if (err > 0.5) ++row.gross_ok;
          e = std::max(e, err);
          sum2 += err * err;
          ++nerr;
        }
        row.est_us += est_time.count() / 100;
        sum_e += e;
      }
      row.mean_e_deg = sum_e / std::max(1, ntrial);
      row.rms_deg = std::sqrt(sum2 / std::max(1, nerr));
      row.crb_rms_deg = sigma * std::sqrt(sum_var / std::max(1, nvar)) / kDeg;
      row.crb_meas_deg = sigma * std::sqrt(sum_meas / std::max(1, nvar)) / kDeg;
      row.calib_ms /= trials;
      row.est_us /= std::max(1, ntrial);
      char ratio[32] = "-";
      if (sigma > 0 && nvar > 0)
        std::snprintf(ratio, sizeof ratio, "%.3f", row.rms_deg / row.crb_rms_deg);
      const double rep = std::sqrt(sum_sigma2 / std::max(1, nvar)) / kDeg;
      std::printf(
          "| %.1f | %.4f | %.4f | %.4f | %s | %.4f | %.4f | %d/%d | %d | %d | %d/%d | %.4f | %d | "
          "%.1f | %.0f |\n",
          sigma, row.mean_e_deg, row.rms_deg, row.crb_rms_deg, ratio, row.crb_meas_deg, rep,
          row.answered, row.total, row.gross_ok, blunders, gated_answered, row.total, gated_max,
          gated_gross, row.calib_ms, row.est_us);
      std::fflush(stdout);
    }
  }
  return 0;
}
