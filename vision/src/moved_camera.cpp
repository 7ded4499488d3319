// The moved-camera probe: when no angle explains the corners (too few fit
// within outlier_px), ask whether the board is there but the image moved. The
// corners are matched to the board predicted at a candidate angle, then the
// angle and an image similarity (shift, roll, zoom about the principal point)
// are fitted. If that explains them at the calibration's noise while the
// angle alone cannot, the calibration no longer fits: kCalibrationMismatch.
#include <Eigen/Dense>
#include <cmath>
#include <limits>

#include "gonio/vision/angle_estimator.h"

namespace gonio::vision {
namespace {

struct SimilarityFit {
  double theta = 0;
  double rms_px = std::numeric_limits<double>::infinity();        // with the similarity
  double still_rms_px = std::numeric_limits<double>::infinity();  // the angle alone
};

// Gauss-Newton over (theta, du, dv, roll, log zoom) on the matched pairs;
// numeric Jacobian (a rare path: only frames no angle explains).
SimilarityFit fitAngleAndSimilarity(const AngleEstimator& est,
                                    const std::vector<Eigen::Vector2d>& uv,
                                    const std::vector<int>& ids, double theta0) {
  const CameraIntrinsics& cam = est.calibration().camera;
  const Eigen::Vector2d c(cam.cx, cam.cy);
  auto residuals = [&](const Eigen::Matrix<double, 5, 1>& x) {
    const std::vector<Eigen::Vector2d> pred = est.predict(x[0]);
    const Eigen::Rotation2Dd R(x[3]);
    Eigen::VectorXd r(2 * uv.size());
    r.setZero();
    for (size_t j = 0; j < uv.size(); ++j) {
      if (ids[j] < 0) continue;
      const Eigen::Vector2d p = c + std::exp(x[4]) * (R * (pred[ids[j]] - c)) + x.segment<2>(1);
      r.segment<2>(2 * j) = uv[j] - p;
    }
    return r;
  };
  Eigen::Matrix<double, 5, 1> x;
  x << theta0, 0, 0, 0, 0;
  for (int it = 0; it < 15; ++it) {
    const Eigen::VectorXd r0 = residuals(x);
    Eigen::MatrixXd J(r0.size(), 5);
    for (int k = 0; k < 5; ++k) {
      Eigen::Matrix<double, 5, 1> xh = x;
      const double h = k == 1 || k == 2 ? 1e-3 : 1e-6;
      xh[k] += h;
      J.col(k) = (residuals(xh) - r0) / h;
    }
    const Eigen::Matrix<double, 5, 1> step = (J.transpose() * J).ldlt().solve(J.transpose() * r0);
    x -= step;
    if (!step.allFinite()) return {};
    if (step.norm() < 1e-10) break;
  }
  int n = 0;
  for (int id : ids) n += id >= 0;
  Eigen::Matrix<double, 5, 1> still = Eigen::Matrix<double, 5, 1>::Zero();
  still[0] = x[0];
  const double nn = std::max(n, 1);
  return {x[0], std::sqrt(residuals(x).squaredNorm() / nn),
          std::sqrt(residuals(still).squaredNorm() / nn)};
}

}  // namespace

AngleResult probeMovedCamera(const AngleEstimator& est, const std::vector<Eigen::Vector2d>& uv,
                             double theta0) {
  AngleResult out;
  out.status = AngleStatus::kTooFewPoints;
  const std::vector<int> ids =
      matchToPrediction(uv, est.predict(theta0), est.calibration().target.cols, 2);
  int matched = 0;
  for (int id : ids) matched += id >= 0;
  // Enough of the board that a five-parameter fit means something.
  const int need = std::max({2 * est.options().min_points, 12,
                             static_cast<int>(0.5 * est.calibration().target.numPoints())});
  if (matched < need) return out;
  const SimilarityFit fit = fitAngleAndSimilarity(est, uv, ids, theta0);
  const double limit = est.fitLimitPx(matched);
  // A similarity of the image explains the corners (within a few times the
  // calibration's noise: it is a model of the move, not the move itself), the
  // angle alone does not: the camera moved.
  if (!(fit.rms_px <= 3 * limit && fit.still_rms_px > limit)) return out;
  out.status = AngleStatus::kCalibrationMismatch;
  out.theta_rad = wrapAngle(fit.theta);
  out.points = matched;
  out.rms_px = fit.still_rms_px;
  out.sigma_rad = out.sigma_meas_rad = std::numeric_limits<double>::infinity();
  out.match = ids;
  return out;
}

}  // namespace gonio::vision
