#include "gonio/vision/angle_estimator.h"

#include <ceres/jet.h>

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <array>
#include <cmath>
#include <limits>

#include "gonio/vision/angle_sigma.h"
#include "gonio/vision/covariance.h"

namespace gonio::vision {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr int kBins = 361;  // Dong 2015, Algorithm 1: bin k <-> (k - 181) deg, k = 1..361

// Circular distance between two angles (radians), in [0, pi].
double angleDistance(double a, double b) { return std::abs(wrapAngle(a - b)); }

struct Candidate {
  int point;   // image point j
  int target;  // target point i
  double score_mm;
  double theta;
};

}  // namespace

const char* angleStatusName(AngleStatus s) {
  switch (s) {
    case AngleStatus::kOk: return "ok";
    case AngleStatus::kTooFewPoints: return "too_few_points";
    case AngleStatus::kAmbiguous: return "ambiguous";
    case AngleStatus::kResidual: return "residual";
    case AngleStatus::kUncertain: return "uncertain";
    case AngleStatus::kIneligible: return "ineligible";
    case AngleStatus::kNoPoints: return "no_points";
    case AngleStatus::kInconsistent: return "inconsistent";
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
    res.status = AngleStatus::kNoPoints;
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

  for (int pass = 0; pass < 3; ++pass) {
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
    // Drop outliers and re-solve (bounded: 3 passes).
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
double AngleEstimator::gridRatio(const AngleResult& r, const std::vector<Eigen::Vector2d>& uv) const {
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

AngleResult AngleEstimator::gate(AngleResult r, const std::vector<Eigen::Vector2d>& uv) const {
  if (r.status != AngleStatus::kOk && r.status != AngleStatus::kNoPoints) return r;
  if (r.points < options_.min_points) {
    r.status = r.points == 0 ? AngleStatus::kNoPoints : AngleStatus::kTooFewPoints;
    return r;
  }
  r.d_ratio = gridRatio(r, uv);
  if (options_.eligibility_ratio > 0 && r.d_ratio > options_.eligibility_ratio)
    r.status = AngleStatus::kIneligible;
  else if (r.rms_px > options_.max_rms_px)
    r.status = AngleStatus::kResidual;
  else if (r.sigma_rad > options_.max_sigma_deg * kDeg)
    r.status = AngleStatus::kUncertain;
  else
    r.status = AngleStatus::kOk;
  return r;
}

// Re-match by reprojection at theta: each image point to the nearest predicted
// corner within a third of the local grid spacing, one-to-one, then refine.
// Recovers points the circle score rejected and is immune to its ambiguity
// where many target points share a radius.
AngleResult AngleEstimator::rematchAt(const std::vector<Eigen::Vector2d>& uv, double theta) const {
  const int n_targets = static_cast<int>(P_w0_.size());
  const std::vector<Eigen::Vector2d> pred = predict(theta);
  std::vector<int> ids(uv.size(), -1);
  std::vector<double> d2best(n_targets, std::numeric_limits<double>::infinity());
  std::vector<int> owner(n_targets, -1);
  const int cols = calib_.target.cols;
  for (size_t j = 0; j < uv.size(); ++j) {
    int bt = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int t = 0; t < n_targets; ++t) {
      const double dd = (pred[t] - uv[j]).squaredNorm();
      if (dd < bd) bd = dd, bt = t;
    }
    if (bt < 0) continue;
    const int nb = (bt % cols + 1 < cols) ? bt + 1 : bt - 1;  // local spacing at bt
    const double spacing = (pred[nb] - pred[bt]).norm();
    if (bd > (spacing / 3) * (spacing / 3)) continue;
    if (bd < d2best[bt]) {
      if (owner[bt] >= 0) ids[owner[bt]] = -1;
      d2best[bt] = bd, owner[bt] = static_cast<int>(j), ids[j] = bt;
    }
  }
  return refine(uv, ids, theta);
}

// Of the image points inside the outline of the board predicted at r's angle,
// the fraction r matched (1 when none is inside).
double AngleEstimator::insideFraction(const AngleResult& r, const std::vector<Eigen::Vector2d>& uv) const {
  const std::vector<Eigen::Vector2d> pred = predict(r.theta_rad);
  std::vector<cv::Point2f> pts, hull;
  for (const auto& p : pred) pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  cv::convexHull(pts, hull);
  int inside = 0, matched = 0;
  for (size_t j = 0; j < uv.size(); ++j) {
    if (cv::pointPolygonTest(hull, cv::Point2f(static_cast<float>(uv[j].x()), static_cast<float>(uv[j].y())),
                             false) < 0)
      continue;
    ++inside;
    matched += r.match[j] >= 0;
  }
  return inside > 0 ? static_cast<double>(matched) / inside : 1.0;
}

AngleResult AngleEstimator::estimate(const std::vector<Eigen::Vector2d>& uv) const {
  AngleResult out;
  out.match.assign(uv.size(), -1);
  if (uv.empty()) {
    out.status = AngleStatus::kNoPoints;
    return out;
  }
  const int n_targets = static_cast<int>(P_w0_.size());
  const double tau_a = options_.tau_alpha_deg * kDeg;

  // Camera centre and viewing rays in the world frame.
  const Eigen::Matrix3d R_wc = R_cw_.transpose();
  const Eigen::Vector3d C_w = -R_wc * calib_.axis.T_cam_from_world;
  std::vector<Eigen::Vector3d> ray(uv.size());
  for (size_t j = 0; j < uv.size(); ++j) {
    const Eigen::Vector2d xn = unprojectToNormalized(calib_.camera, uv[j]);
    ray[j] = R_wc * Eigen::Vector3d(xn.x(), xn.y(), 1.0);
  }

  // Dong's tau_m = 0.1 d first; where that finds too few consistent matches
  // (noise larger than tau_m in the target plane), widen it twice.
  for (const double widen : {1.0, 2.0, 4.0}) {
    const double tau_m = widen * options_.tau_m_fraction * calib_.target.minSpacing();
    out = AngleResult{};
    out.match.assign(uv.size(), -1);
    // 1. Possible matches by the circle score (Dong 2015, eqs. 18-19), with the
    // angle each implies (eq. 20).
    std::vector<Candidate> cand;
    cand.reserve(uv.size() * 8);
    for (size_t j = 0; j < uv.size(); ++j) {
      const Eigen::Vector3d& d = ray[j];
      if (!uv[j].allFinite() || std::abs(d.z()) < 1e-9) continue;
      double last_z = std::numeric_limits<double>::quiet_NaN();
      Eigen::Vector2d hit(0, 0);
      bool hit_ok = false;
      for (int i = 0; i < n_targets; ++i) {
        const double z = P_w0_[i].z();
        if (z != last_z) {  // target points often share z: reuse the intersection
          last_z = z;
          const double lambda = (z - C_w.z()) / d.z();
          hit_ok = lambda > 0;
          hit = (C_w + lambda * d).head<2>();
        }
        if (!hit_ok) continue;
        const double score = std::abs(hit.norm() - radius_[i]);
        if (score > tau_m) continue;
        const double th = wrapAngle(std::atan2(hit.y(), hit.x()) -
                                    std::atan2(P_w0_[i].y(), P_w0_[i].x()));
        cand.push_back({static_cast<int>(j), i, score, th});
      }
    }
    if (cand.empty()) {
      out.status = AngleStatus::kTooFewPoints;
      continue;
    }

    // 2. Histogram vote: bin k (0-based) <-> (k - 180) deg; each candidate votes
    // for every bin within tau_alpha of its angle (circularly: -180 == 180).
    std::array<int, kBins> H{};
    const int reach = static_cast<int>(std::ceil(options_.tau_alpha_deg)) + 1;
    for (const Candidate& c : cand) {
      const double deg = c.theta / kDeg;
      const int centre = static_cast<int>(std::lround(deg));
      for (int b = centre - reach; b <= centre + reach; ++b) {
        if (std::abs(b - deg) >= options_.tau_alpha_deg) continue;
        int bb = b;
        while (bb < -180) bb += 360;
        while (bb > 180) bb -= 360;
        ++H[bb + 180];
        if (bb == 180) ++H[0];        // -180 and 180 are the same direction
        else if (bb == -180) ++H[360];
      }
    }
    // Peaks: the best bin, then the best ones at least 3 tau_alpha away from it
    // and from each other (candidates for symmetric or repetitive ambiguities).
    std::vector<int> peaks;
    {
      std::array<int, kBins> h = H;
      for (int p = 0; p < 3; ++p) {
        const int k = static_cast<int>(std::max_element(h.begin(), h.end()) - h.begin());
        if (h[k] <= 0) break;
        peaks.push_back(k);
        for (int b = 0; b < kBins; ++b)
          if (angleDistance((b - 180) * kDeg, (k - 180) * kDeg) < 3 * tau_a + 1.5 * kDeg) h[b] = 0;
      }
    }

    // 3. One-to-one matching around each peak, then 4. LM refinement; the peak
    // whose refinement explains most points wins.
    struct Hypothesis {
      AngleResult r;
      int votes;
    };
    std::vector<Hypothesis> hyps;
    for (int k : peaks) {
      const double theta_peak = (k - 180) * kDeg;
      // Best target per image point (Dong's M_j), then keep the best image point
      // per target so the matching is one-to-one both ways.
      std::vector<int> best_t(uv.size(), -1);
      std::vector<double> best_s(uv.size(), std::numeric_limits<double>::infinity());
      for (const Candidate& c : cand) {
        if (angleDistance(c.theta, theta_peak) >= tau_a) continue;
        if (c.score_mm < best_s[c.point]) best_s[c.point] = c.score_mm, best_t[c.point] = c.target;
      }
      std::vector<int> owner(n_targets, -1);
      for (size_t j = 0; j < uv.size(); ++j) {
        const int t = best_t[j];
        if (t < 0) continue;
        if (owner[t] < 0 || best_s[j] < best_s[owner[t]]) owner[t] = static_cast<int>(j);
      }
      std::vector<int> ids(uv.size(), -1);
      for (int t = 0; t < n_targets; ++t)
        if (owner[t] >= 0) ids[owner[t]] = t;
      AngleResult r = refine(uv, ids, theta_peak);
      if (r.status != AngleStatus::kOk) continue;
      AngleResult r2 = rematchAt(uv, r.theta_rad);
      if (r2.status == AngleStatus::kOk && r2.points >= r.points) r = std::move(r2);
      hyps.push_back({std::move(r), H[k]});
    }
    if (hyps.empty()) {
      out.status = AngleStatus::kTooFewPoints;
      continue;
    }
    std::sort(hyps.begin(), hyps.end(), [](const Hypothesis& a, const Hypothesis& b) {
      if (a.r.points != b.r.points) return a.r.points > b.r.points;
      return a.r.rms_px < b.r.rms_px;
    });
    // Grid-shift check: where the board's rows run along the direction of
    // rotation, the board turned by one square's angle looks like itself
    // shifted by one column, and noise can make Algorithm 1 settle there
    // (every id off by one, the angle off by degrees). The true answer then
    // leaves image points inside the predicted board unexplained: try the
    // matching shifted by one column and one row each way.
    double inside = insideFraction(hyps[0].r, uv);
    if (inside < 0.97) {
      const int cols = calib_.target.cols;
      const AngleResult best = hyps[0].r;
      for (const int s : {1, -1, cols, -cols}) {
        std::vector<int> ids(uv.size(), -1);
        for (size_t j = 0; j < uv.size(); ++j) {
          const int t = best.match[j];
          if (t < 0) continue;
          const int u = t + s;
          if (u < 0 || u >= n_targets) continue;
          if ((s == 1 || s == -1) && u / cols != t / cols) continue;  // stays in its row
          ids[j] = u;
        }
        AngleResult r = refine(uv, ids, best.theta_rad);
        if (r.status != AngleStatus::kOk) continue;
        r = rematchAt(uv, r.theta_rad);
        if (r.status != AngleStatus::kOk) continue;
        bool duplicate = false;
        for (const Hypothesis& h : hyps)
          duplicate |= angleDistance(h.r.theta_rad, r.theta_rad) < 0.1 * kDeg;
        if (!duplicate) hyps.push_back({std::move(r), 0});
      }
      std::sort(hyps.begin(), hyps.end(), [](const Hypothesis& a, const Hypothesis& b) {
        if (a.r.points != b.r.points) return a.r.points > b.r.points;
        return a.r.rms_px < b.r.rms_px;
      });
      if (hyps[0].r.theta_rad != best.theta_rad || hyps[0].r.points != best.points)
        inside = insideFraction(hyps[0].r, uv);
    }
    out = std::move(hyps[0].r);

    // Status checks, most fundamental first. The angle stays in theta_rad for
    // diagnostics, but callers must not use it unless status is kOk.
    if (out.points < options_.min_points) {
      out.status = AngleStatus::kTooFewPoints;
      continue;  // a wider tau_m may find more
    }
    if (hyps.size() > 1) {
      const AngleResult& second = hyps[1].r;
      if (second.points >= options_.min_points &&
          second.points >= options_.ambiguity_ratio * out.points &&
          second.rms_px <= options_.max_rms_px &&
          angleDistance(second.theta_rad, out.theta_rad) > 2 * tau_a) {
        out.status = AngleStatus::kAmbiguous;
        return out;  // definitive: the data fit two angles
      }
    }
    // Consistency: the image points inside the predicted board outline must be
    // mostly explained. A wrong angle predicts the board where real corners are
    // not matched to it.
    if (inside < options_.min_inside_fraction) {
      out.status = AngleStatus::kInconsistent;
      continue;
    }
    // Eligibility (Dong 2015, sec. 5.B.1).
    out.d_ratio = gridRatio(out, uv);
    if (options_.eligibility_ratio > 0 && out.d_ratio > options_.eligibility_ratio) {
      out.status = AngleStatus::kIneligible;
      return out;  // definitive: a property of the view
    }
    if (out.rms_px > options_.max_rms_px) {
      out.status = AngleStatus::kResidual;
      continue;
    }
    if (out.sigma_rad > options_.max_sigma_deg * kDeg) {
      out.status = AngleStatus::kUncertain;
      return out;  // definitive: more candidates would not make it surer
    }
    out.status = AngleStatus::kOk;
    return out;
  }
  return out;
}

}  // namespace gonio::vision
