#include "gonio/vision/angle_estimator.h"

#include <ceres/jet.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "gonio/base/units.h"
#include "gonio/vision/angle_sigma.h"
#include "gonio/vision/covariance.h"

namespace gonio::vision {
namespace {

using gonio::base::kDeg;

// Circular distance between two angles (radians), in [0, pi].
double angleDistance(double a, double b) { return std::abs(wrapAngle(a - b)); }

// z with P(N(0, 1) > z) = p, by bisection on erfc (p in (0, 0.5)).
double upperNormalQuantile(double p) {
  double lo = 0, hi = 40;
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(mid / std::sqrt(2.0)) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Upper quantile of chi-square with k degrees of freedom at the normal
// quantile z (Wilson-Hilferty; within 1 % for k >= 10 at z <= 5).
double chiSquareQuantile(double k, double z) {
  const double a = 2.0 / (9.0 * k);
  const double c = 1 - a + z * std::sqrt(a);
  return k * c * c * c;
}

}  // namespace

const char* angleStatusName(AngleStatus s) {
  switch (s) {
    case AngleStatus::kOk:
      return "ok";
    case AngleStatus::kTooFewPoints:
      return "too_few_points";
    case AngleStatus::kAmbiguous:
      return "ambiguous";
    case AngleStatus::kResidual:
      return "residual";
    case AngleStatus::kUncertain:
      return "uncertain";
    case AngleStatus::kIneligible:
      return "ineligible";
    case AngleStatus::kNoTarget:
      return "no_target";
    case AngleStatus::kInconsistent:
      return "inconsistent";
    case AngleStatus::kCalibrationMismatch:
      return "calibration_mismatch";
  }
  return "unknown";
}

std::string AngleEstimatorOptions::validate() const {
  if (!(tau_m_fraction > 0 && tau_m_fraction < 0.5))
    return "tau_m_fraction must be in (0, 0.5) of the grid pitch";
  if (!(tau_alpha_deg > 0 && tau_alpha_deg <= 10)) return "tau_alpha_deg must be in (0, 10]";
  if (min_points < 3) return "min_points must be at least 3";
  if (!(max_rms_px > 0)) return "max_rms_px must be positive";
  if (!(max_sigma_deg > 0)) return "max_sigma_deg must be positive";
  if (eligibility_ratio > 0 && eligibility_ratio < 1)
    return "eligibility_ratio must be >= 1 (or <= 0 to disable the check)";
  if (!(ambiguity_ratio > 0 && ambiguity_ratio <= 1)) return "ambiguity_ratio must be in (0, 1]";
  if (!(outlier_px > 0)) return "outlier_px must be positive";
  if (!(min_inside_fraction >= 0 && min_inside_fraction <= 1))
    return "min_inside_fraction must be in [0, 1]";
  if (!(mismatch_floor_px > 0)) return "mismatch_floor_px must be positive";
  if (!(mismatch_p > 0 && mismatch_p < 0.5)) return "mismatch_p must be in (0, 0.5)";
  return {};
}

AngleEstimator::AngleEstimator(const AxisCalibration& calibration,
                               const AngleEstimatorOptions& options)
    : calib_(calibration), options_(options) {
  R_cw_ = calib_.axis.R_cam_from_world();
  const int n = calib_.target.numPoints();
  P_w0_.resize(n);
  radius_.resize(n);
  for (int i = 0; i < n; ++i) {
    P_w0_[i] = calib_.axis.targetPointInWorld(calib_.target.point(i));
    radius_[i] = P_w0_[i].head<2>().norm();
  }
  mismatch_z_ = upperNormalQuantile(options_.mismatch_p);
  precomputeGridShifts();
  // sigma_cal(theta) = sqrt(g C g^T), g = (J_theta^T J_p) / (J_theta^T J_theta):
  // first-order propagation of the calibration covariance C through the
  // refinement, over all target points (occlusion changes it little).
  if (!calib_.covariance.isZero(0)) {
    using Jet = ceres::Jet<double, 20>;
    const auto ip = calib_.camera.params();
    const auto pp = calib_.axis.params();
    Jet intr[9], pout[10];
    for (int i = 0; i < 9; ++i) intr[i] = Jet(ip[i], i);
    for (int i = 0; i < 10; ++i) pout[i] = Jet(pp[i], 9 + i);
    constexpr int kGrid = 180;  // 2 deg steps
    sigma_cal_grid_.resize(kGrid + 1);
    for (int g = 0; g <= kGrid; ++g) {
      const Jet th(-M_PI + 2 * M_PI * g / kGrid, 19);
      double a = 0;
      Eigen::Matrix<double, 1, 19> b = Eigen::Matrix<double, 1, 19>::Zero();
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d X = calib_.target.point(i);
        const Jet Xt[3] = {Jet(X.x()), Jet(X.y()), Jet(0.0)};
        Jet uv[2];
        projectAxisPoint(intr, pout, th, Xt, uv);
        for (int r = 0; r < 2; ++r) {
          a += uv[r].v[19] * uv[r].v[19];
          b += uv[r].v[19] * uv[r].v.head<19>().transpose();
        }
      }
      const Eigen::Matrix<double, 1, 19> gv = b / a;
      sigma_cal_grid_[g] = std::sqrt(propagateVariance(gv, calib_.covariance));  // may be inf
    }
  }
}

double AngleEstimator::sigmaCal(double theta) const {
  if (sigma_cal_grid_.empty()) return 0;
  const int kGrid = static_cast<int>(sigma_cal_grid_.size()) - 1;
  const double x = (wrapAngle(theta) + M_PI) / (2 * M_PI) * kGrid;
  const int i = std::clamp(static_cast<int>(x), 0, kGrid - 1);
  const double f = x - i;
  if (std::isinf(sigma_cal_grid_[i]) || std::isinf(sigma_cal_grid_[i + 1]))
    return std::numeric_limits<double>::infinity();  // not 0 * inf = NaN, which passes every gate
  return sigma_cal_grid_[i] * (1 - f) + sigma_cal_grid_[i + 1] * f;
}

std::vector<Eigen::Vector2d> AngleEstimator::predict(double theta) const {
  const Eigen::Matrix3d R = R_cw_ * Rz(theta);
  std::vector<Eigen::Vector2d> uv(P_w0_.size());
  for (size_t i = 0; i < P_w0_.size(); ++i)
    uv[i] = project(calib_.camera, R * P_w0_[i] + calib_.axis.T_cam_from_world);
  return uv;
}

namespace {
Eigen::Matrix3d dRz(double theta) {
  return Rz(theta) * (Eigen::Matrix3d() << 0, -1, 0, 1, 0, 0, 0, 0, 0).finished();
}
}  // namespace

Eigen::Vector2d AngleEstimator::residual(const Eigen::Matrix3d& R, const Eigen::Matrix3d& dR,
                                         int id, const Eigen::Vector2d& uv,
                                         Eigen::Vector2d* J) const {
  const Eigen::Vector3d& P = P_w0_[id];
  Eigen::Matrix<double, 2, 3> Jp;
  const Eigen::Vector2d e =
      uv - project(calib_.camera, R * P + calib_.axis.T_cam_from_world, J ? &Jp : nullptr);
  if (J) *J = Jp * (dR * P);
  return e;
}

Eigen::Vector2d AngleEstimator::jacobian(double theta, int id) const {
  Eigen::Vector2d J;
  residual(R_cw_ * Rz(theta), R_cw_ * dRz(theta), id, Eigen::Vector2d::Zero(), &J);
  return J;
}

// Gauss-Newton / LM on the single parameter theta (Dong 2015, sec. 4.C.4) over
// the pairs (uv[k], ids[k]); drops pairs whose residual exceeds outlier_px after
// convergence and re-solves. Fills theta, sigma, points, rms; `inlier` marks the
// pairs kept.
AngleResult AngleEstimator::refine(const std::vector<Eigen::Vector2d>& uv,
                                   const std::vector<int>& ids, double theta0) const {
  AngleResult res;
  res.match.assign(uv.size(), -1);
  const int n_targets = static_cast<int>(P_w0_.size());
  std::vector<char> use(uv.size(), 0);
  int n_use = 0;
  for (size_t k = 0; k < uv.size(); ++k)
    if (ids[k] >= 0 && ids[k] < n_targets && uv[k].allFinite()) use[k] = 1, ++n_use;
  if (n_use == 0) {
    res.status = AngleStatus::kNoTarget;
    return res;
  }
  double theta = theta0;
  double lambda = 1e-3;
  auto cost_at = [&](double th, double* JtJ, double* Jtr, std::vector<double>* r2) {
    const Eigen::Matrix3d R = R_cw_ * Rz(th);
    const Eigen::Matrix3d dR = R_cw_ * dRz(th);
    double cost = 0, a = 0, b = 0;
    for (size_t k = 0; k < uv.size(); ++k) {
      if (!use[k]) continue;
      Eigen::Vector2d J;
      const Eigen::Vector2d e = residual(R, dR, ids[k], uv[k], JtJ ? &J : nullptr);
      cost += e.squaredNorm();
      if (r2) (*r2)[k] = e.squaredNorm();
      if (JtJ) {
        a += J.squaredNorm();
        b += J.dot(e);
      }
    }
    if (JtJ) *JtJ = a, *Jtr = b;
    return cost;
  };

  constexpr int kPasses = 3;  // solves, each but the last followed by an outlier drop
  for (int pass = 0; pass < kPasses; ++pass) {
    double JtJ = 0, Jtr = 0;
    double cost = cost_at(theta, &JtJ, &Jtr, nullptr);
    for (int it = 0; it < 30; ++it) {
      if (JtJ <= 0) break;
      const double step = Jtr / (JtJ * (1 + lambda));
      const double new_cost = cost_at(theta + step, nullptr, nullptr, nullptr);
      if (new_cost < cost) {
        theta += step;
        lambda = std::max(lambda * 0.1, 1e-9);
        const double rel = cost - new_cost;
        cost = cost_at(theta, &JtJ, &Jtr, nullptr);
        if (std::abs(step) < 1e-12 || rel < 1e-14 * (1 + cost)) break;
      } else {
        lambda *= 10;
        if (lambda > 1e8) break;
      }
    }
    // Drop outliers and re-solve; the last pass only solves, so the angle
    // returned is always the one fitted to the points kept.
    if (pass + 1 == kPasses) break;
    std::vector<double> r2(uv.size(), 0);
    cost_at(theta, nullptr, nullptr, &r2);
    bool dropped = false;
    const double lim2 = options_.outlier_px * options_.outlier_px;
    for (size_t k = 0; k < uv.size(); ++k)
      if (use[k] && r2[k] > lim2) use[k] = 0, --n_use, dropped = true;
    if (!dropped || n_use < 2) break;
  }

  double JtJ = 0, Jtr = 0;
  std::vector<double> r2(uv.size(), 0);
  const double cost = cost_at(theta, &JtJ, &Jtr, &r2);
  res.theta_rad = wrapAngle(theta);
  res.points = n_use;
  res.rms_px = n_use > 0 ? std::sqrt(cost / n_use) : 0;  // per point (2-D)
  res.sigma_meas_rad = measurementSigma(cornerNoiseVariance(cost, n_use, calib_.rms_px), JtJ);
  res.sigma_cal_rad = sigmaCal(theta);
  res.sigma_rad = std::hypot(res.sigma_meas_rad, res.sigma_cal_rad);
  for (size_t k = 0; k < uv.size(); ++k)
    if (use[k]) res.match[k] = ids[k];
  res.status = AngleStatus::kOk;
  return res;
}

// Ratio of the longest to the shortest grid edge between matched neighbours
// (Dong 2015, sec. 5.B.1: d_max / d_min).
double AngleEstimator::gridRatio(const AngleResult& r,
                                 const std::vector<Eigen::Vector2d>& uv) const {
  const int n_targets = static_cast<int>(P_w0_.size());
  std::vector<int> where(n_targets, -1);
  for (size_t j = 0; j < uv.size(); ++j)
    if (r.match[j] >= 0) where[r.match[j]] = static_cast<int>(j);
  const int cols = calib_.target.cols;
  double dmin = std::numeric_limits<double>::infinity(), dmax = 0;
  for (int t = 0; t < n_targets; ++t) {
    if (where[t] < 0) continue;
    const int c = t % cols;
    for (int nb : {c + 1 < cols ? t + 1 : -1, t + cols < n_targets ? t + cols : -1}) {
      if (nb < 0 || where[nb] < 0) continue;
      const double d = (uv[where[t]] - uv[where[nb]]).norm();
      dmin = std::min(dmin, d);
      dmax = std::max(dmax, d);
    }
  }
  return dmax > 0 ? dmax / dmin : 0;
}

double AngleEstimator::fitLimitPx(int points) const {
  if (points <= 0) return std::numeric_limits<double>::infinity();
  // Per coordinate the calibration saw sigma^2 = level^2 / 2; a frame's
  // cost / sigma^2 is chi-square with 2n - 1 degrees of freedom (theta fitted).
  const double level = std::max(calib_.rms_px, options_.mismatch_floor_px);
  const double q = chiSquareQuantile(2.0 * points - 1, mismatch_z_);
  return level * std::sqrt(q / (2.0 * points));
}

namespace {
// A rival as good as the answer: as many points (nearly), a fit the noise
// explains, another angle.
bool rivalsAnswer(const AngleResult& rival, const AngleResult& best, const AngleEstimatorOptions& o,
                  double rival_fit_limit_px) {
  return rival.status == AngleStatus::kOk && rival.points >= o.min_points &&
         rival.points >= o.ambiguity_ratio * best.points &&
         rival.rms_px <= std::min(o.max_rms_px, rival_fit_limit_px) &&
         angleDistance(rival.theta_rad, best.theta_rad) > 2 * o.tau_alpha_deg * kDeg;
}
}  // namespace

AngleResult AngleEstimator::gate(AngleEvidence e, const std::vector<Eigen::Vector2d>& uv) const {
  AngleResult& r = e.best;
  if (r.status != AngleStatus::kOk) return r;
  auto judged = [&](AngleStatus s) {
    r.status = s;
    return r;
  };
  if (r.points < options_.min_points) return judged(AngleStatus::kTooFewPoints);
  for (const AngleResult& rival : e.rivals)
    if (rivalsAnswer(rival, r, options_, fitLimitPx(rival.points)))
      return judged(AngleStatus::kAmbiguous);
  // A wrong angle predicts the board where real corners are not matched to it.
  if (e.inside_fraction < options_.min_inside_fraction) return judged(AngleStatus::kInconsistent);
  r.d_ratio = gridRatio(r, uv);  // Dong 2015, sec. 5.B.1
  if (options_.eligibility_ratio > 0 && r.d_ratio > options_.eligibility_ratio)
    return judged(AngleStatus::kIneligible);
  // Residuals the calibration's own corner noise cannot explain: whatever
  // their size, the calibration no longer fits (a moved camera gives 0.3-3 px).
  if (r.rms_px > fitLimitPx(r.points)) return judged(AngleStatus::kCalibrationMismatch);
  // A fit the calibration's noise explains, but too loose to trust (only
  // where the calibration itself was noisier than max_rms_px).
  if (r.rms_px > options_.max_rms_px) return judged(AngleStatus::kResidual);
  if (!(r.sigma_rad <= options_.max_sigma_deg * kDeg)) return judged(AngleStatus::kUncertain);
  return judged(AngleStatus::kOk);
}

AngleResult AngleEstimator::estimateLabeled(const std::vector<Eigen::Vector2d>& uv,
                                            const std::vector<int>& ids, double theta0) const {
  AngleEvidence e;
  e.best = refine(uv, ids, theta0);
  if (e.best.status != AngleStatus::kOk) return e.best;
  int usable = 0;
  for (int id : ids) usable += id >= 0;
  e.inside_fraction = usable > 0 ? static_cast<double>(e.best.points) / usable : 1.0;
  // Every labeled point is inside the predicted board, so a labeling shifted
  // by one column or row competes only through its fit; only the shifts the
  // board's geometry allows at this noise are tried (a generous factor: a
  // partial view can hide part of the misfit).
  e.rivals = gridShifts(e.best, uv, false, 20 * fitLimitPx(e.best.points));
  return gate(std::move(e), uv);
}

// Re-match by reprojection at theta: each image point to the nearest predicted
// corner within a third of the local grid spacing, one-to-one, then refine.
// Recovers points the circle score rejected and is immune to its ambiguity
// where many target points share a radius.
std::vector<int> matchToPrediction(const std::vector<Eigen::Vector2d>& uv,
                                   const std::vector<Eigen::Vector2d>& pred, int cols,
                                   double spacing_divisor) {
  const int n_targets = static_cast<int>(pred.size());
  std::vector<int> ids(uv.size(), -1);
  std::vector<double> d2best(n_targets, std::numeric_limits<double>::infinity());
  std::vector<int> owner(n_targets, -1);
  for (size_t j = 0; j < uv.size(); ++j) {
    int bt = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int t = 0; t < n_targets; ++t) {
      const double dd = (pred[t] - uv[j]).squaredNorm();
      if (dd < bd) bd = dd, bt = t;
    }
    if (bt < 0) continue;
    const int nb = (bt % cols + 1 < cols) ? bt + 1 : bt - 1;  // local spacing at bt
    const double reach = (pred[nb] - pred[bt]).norm() / spacing_divisor;
    if (bd > reach * reach) continue;
    if (bd < d2best[bt]) {
      if (owner[bt] >= 0) ids[owner[bt]] = -1;
      d2best[bt] = bd, owner[bt] = static_cast<int>(j), ids[j] = bt;
    }
  }
  return ids;
}

AngleResult AngleEstimator::rematchAt(const std::vector<Eigen::Vector2d>& uv, double theta) const {
  return refine(uv, matchToPrediction(uv, predict(theta), calib_.target.cols, 3), theta);
}

// Of the image points inside the outline of the board predicted at r's angle,
// the fraction r matched (1 when none is inside).
double AngleEstimator::insideFraction(const AngleResult& r,
                                      const std::vector<Eigen::Vector2d>& uv) const {
  const std::vector<Eigen::Vector2d> pred = predict(r.theta_rad);
  std::vector<cv::Point2f> pts, hull;
  for (const auto& p : pred) pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  cv::convexHull(pts, hull);
  int inside = 0, matched = 0;
  for (size_t j = 0; j < uv.size(); ++j) {
    if (cv::pointPolygonTest(
            hull, cv::Point2f(static_cast<float>(uv[j].x()), static_cast<float>(uv[j].y())),
            false) < 0)
      continue;
    ++inside;
    matched += r.match[j] >= 0;
  }
  return inside > 0 ? static_cast<double>(matched) / inside : 1.0;
}

}  // namespace gonio::vision
