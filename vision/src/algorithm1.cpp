// Algorithm 1 of Dong 2015 (sec. 4.C), in its stages: possible matches by the
// circle score, a 361-bin histogram vote, one-to-one matching around each
// peak, refinement; plus the grid-shift rivals. The gate (angle_estimator.cpp)
// judges what these stages find.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "gonio/base/units.h"
#include "gonio/vision/angle_estimator.h"

namespace gonio::vision {

namespace {

using gonio::base::kDeg;
constexpr int kBins = 361;  // Dong 2015, Algorithm 1: bin k <-> (k - 181) deg, k = 1..361

double angleDistance(double a, double b) { return std::abs(wrapAngle(a - b)); }

// Most points first, then the smaller residual.
void sortHypotheses(std::vector<AngleResult>* h) {
  std::sort(h->begin(), h->end(), [](const AngleResult& a, const AngleResult& b) {
    if (a.points != b.points) return a.points > b.points;
    return a.rms_px < b.rms_px;
  });
}

// The statuses for which a wider tau_m may find a better matching.
bool widerMayHelp(AngleStatus s) {
  return s == AngleStatus::kTooFewPoints || s == AngleStatus::kInconsistent ||
         s == AngleStatus::kResidual || s == AngleStatus::kCalibrationMismatch;
}

}  // namespace

AngleResult AngleEstimator::estimate(const std::vector<Eigen::Vector2d>& uv) const {
  AngleResult out;
  out.match.assign(uv.size(), -1);
  if (uv.empty()) return out;  // kNoTarget
  const std::vector<Eigen::Vector3d> rays = viewingRays(uv);
  // Dong's tau_m = 0.1 d first; where that finds too few consistent matches
  // (noise larger than tau_m in the target plane), widen it twice.
  std::vector<double> peaks;
  for (const double widen : {1.0, 2.0, 4.0}) {
    const double tau_m = widen * options_.tau_m_fraction * calib_.target.minSpacing();
    out = gate(search(uv, rays, tau_m, &peaks), uv);
    if (!widerMayHelp(out.status)) return out;
  }
  // No angle explains the corners (too few fit, or those that fit leave the
  // rest of the board unexplained): is it the board in an image that moved?
  if (out.status == AngleStatus::kTooFewPoints || out.status == AngleStatus::kInconsistent)
    for (double theta : peaks)
      if (AngleResult m = probeMovedCamera(*this, uv, theta);
          m.status == AngleStatus::kCalibrationMismatch)
        return m;
  return out;
}

// Viewing rays of the image points in the world frame.
std::vector<Eigen::Vector3d> AngleEstimator::viewingRays(
    const std::vector<Eigen::Vector2d>& uv) const {
  const Eigen::Matrix3d R_wc = R_cw_.transpose();
  std::vector<Eigen::Vector3d> ray(uv.size());
  for (size_t j = 0; j < uv.size(); ++j) {
    const Eigen::Vector2d xn = unprojectToNormalized(calib_.camera, uv[j]);
    ray[j] = R_wc * Eigen::Vector3d(xn.x(), xn.y(), 1.0);
  }
  return ray;
}

AngleEvidence AngleEstimator::search(const std::vector<Eigen::Vector2d>& uv,
                                     const std::vector<Eigen::Vector3d>& rays, double tau_m,
                                     std::vector<double>* peak_angles) const {
  AngleEvidence e;
  e.best.match.assign(uv.size(), -1);
  e.best.status = AngleStatus::kTooFewPoints;
  const std::vector<Candidate> cand = circleCandidates(uv, rays, tau_m);
  peak_angles->clear();
  if (cand.empty()) return e;
  std::vector<AngleResult> hyps;
  for (int k : histogramPeaks(cand)) {
    peak_angles->push_back((k - 180) * kDeg);
    AngleResult r = hypothesisAtPeak(cand, uv, (k - 180) * kDeg);
    if (r.status == AngleStatus::kOk) hyps.push_back(std::move(r));
  }
  if (hyps.empty()) return e;
  sortHypotheses(&hyps);
  e.inside_fraction = insideFraction(hyps[0], uv);
  // Grid-shift check: where the board's rows run along the direction of
  // rotation, the board turned by one square's angle looks like itself
  // shifted by one column, and noise can make Algorithm 1 settle there
  // (every id off by one, the angle off by degrees). The true answer then
  // leaves image points inside the predicted board unexplained.
  if (e.inside_fraction < 0.97) {
    const AngleResult first = hyps[0];
    for (AngleResult& r : gridShifts(first, uv, true, std::numeric_limits<double>::infinity())) {
      bool duplicate = false;
      for (const AngleResult& h : hyps)
        duplicate |= angleDistance(h.theta_rad, r.theta_rad) < 0.1 * kDeg;
      if (!duplicate) hyps.push_back(std::move(r));
    }
    sortHypotheses(&hyps);
    if (hyps[0].theta_rad != first.theta_rad || hyps[0].points != first.points)
      e.inside_fraction = insideFraction(hyps[0], uv);
  }
  e.best = std::move(hyps[0]);
  e.rivals.assign(std::make_move_iterator(hyps.begin() + 1), std::make_move_iterator(hyps.end()));
  return e;
}

// 1. Possible matches by the circle score (Dong 2015, eqs. 18-19), with the
// angle each implies (eq. 20).
std::vector<AngleEstimator::Candidate> AngleEstimator::circleCandidates(
    const std::vector<Eigen::Vector2d>& uv, const std::vector<Eigen::Vector3d>& rays,
    double tau_m) const {
  const Eigen::Vector3d C_w = -R_cw_.transpose() * calib_.axis.T_cam_from_world;
  const int n_targets = static_cast<int>(P_w0_.size());
  std::vector<Candidate> cand;
  cand.reserve(uv.size() * 8);
  for (size_t j = 0; j < uv.size(); ++j) {
    const Eigen::Vector3d& d = rays[j];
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
      const double th =
          wrapAngle(std::atan2(hit.y(), hit.x()) - std::atan2(P_w0_[i].y(), P_w0_[i].x()));
      cand.push_back({static_cast<int>(j), i, score, th});
    }
  }
  return cand;
}

// 2. Histogram vote: bin k (0-based) <-> (k - 180) deg; each candidate votes
// for every bin within tau_alpha of its angle (circularly: -180 == 180). The
// peaks: the best bin, then the best ones at least 3 tau_alpha away from it
// and from each other (candidates for symmetric or repetitive ambiguities).
std::vector<int> AngleEstimator::histogramPeaks(const std::vector<Candidate>& cand) const {
  std::array<int, kBins> h{};
  const int reach = static_cast<int>(std::ceil(options_.tau_alpha_deg)) + 1;
  for (const Candidate& c : cand) {
    const double deg = c.theta / kDeg;
    const int centre = static_cast<int>(std::lround(deg));
    for (int b = centre - reach; b <= centre + reach; ++b) {
      if (std::abs(b - deg) >= options_.tau_alpha_deg) continue;
      const int bb = ((b + 180) % 360 + 360) % 360 - 180;  // [-180, 180)
      ++h[bb + 180];
      if (bb == -180) ++h[360];  // -180 and 180 are the same direction
    }
  }
  const double tau_a = options_.tau_alpha_deg * kDeg;
  std::vector<int> peaks;
  for (int p = 0; p < 3; ++p) {
    const int k = static_cast<int>(std::max_element(h.begin(), h.end()) - h.begin());
    if (h[k] <= 0) break;
    peaks.push_back(k);
    for (int b = 0; b < kBins; ++b)
      if (angleDistance((b - 180) * kDeg, (k - 180) * kDeg) < 3 * tau_a + 1.5 * kDeg) h[b] = 0;
  }
  return peaks;
}

// 3. One-to-one matching around a peak (best target per image point, Dong's
// M_j, then the best image point per target), 4. LM refinement, then the
// reprojection re-match at the refined angle.
AngleResult AngleEstimator::hypothesisAtPeak(const std::vector<Candidate>& cand,
                                             const std::vector<Eigen::Vector2d>& uv,
                                             double theta_peak) const {
  const int n_targets = static_cast<int>(P_w0_.size());
  const double tau_a = options_.tau_alpha_deg * kDeg;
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
  if (r.status != AngleStatus::kOk) return r;
  AngleResult r2 = rematchAt(uv, r.theta_rad);
  if (r2.status == AngleStatus::kOk && r2.points >= r.points) return r2;
  return r;
}

// The labeling of `best` shifted by one column and one row each way, each
// refined (with `rematch`, from best's angle and re-matched by reprojection at
// its own; without, from the turn that maps the board onto its shift). Only
// the shifts whose geometric misfit is at most max_misfit_px are tried.
std::vector<AngleResult> AngleEstimator::gridShifts(const AngleResult& best,
                                                    const std::vector<Eigen::Vector2d>& uv,
                                                    bool rematch, double max_misfit_px) const {
  const int n_targets = static_cast<int>(P_w0_.size());
  const int cols = calib_.target.cols;
  std::vector<AngleResult> out;
  for (int k = 0; k < 4; ++k) {
    if (shift_misfit_px_[k] > max_misfit_px) continue;
    const int s = shift_steps_[k];
    std::vector<int> ids(uv.size(), -1);
    for (size_t j = 0; j < uv.size(); ++j) {
      const int t = best.match[j];
      const int u = t + s;
      if (t < 0 || u < 0 || u >= n_targets) continue;
      if ((s == 1 || s == -1) && u / cols != t / cols) continue;  // stays in its row
      ids[j] = u;
    }
    const double start = rematch ? best.theta_rad : best.theta_rad - shift_turn_rad_[k];
    AngleResult r = refine(uv, ids, start);
    if (r.status == AngleStatus::kOk && rematch) r = rematchAt(uv, r.theta_rad);
    if (r.status == AngleStatus::kOk) out.push_back(std::move(r));
  }
  return out;
}

void AngleEstimator::precomputeGridShifts() {
  const int n = static_cast<int>(P_w0_.size());
  const int cols = calib_.target.cols;
  shift_steps_ = {1, -1, cols, -cols};
  Eigen::Vector3d mean_w = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& P : P_w0_) mean_w += P / std::max(n, 1);
  const Eigen::Vector3d centre = R_cw_ * mean_w + calib_.axis.T_cam_from_world;
  const double px_per_mm = calib_.camera.fx / std::max(centre.z(), 1e-9);
  for (int k = 0; k < 4; ++k) {
    const int s = shift_steps_[k];
    // Turn about Z_w taking P[t] onto P[t + s] (least squares in XY).
    double cross = 0, dot = 0;
    std::vector<std::pair<int, int>> pairs;
    for (int t = 0; t < n; ++t) {
      const int u = t + s;
      if (u < 0 || u >= n || ((s == 1 || s == -1) && u / cols != t / cols)) continue;
      pairs.push_back({t, u});
      const Eigen::Vector2d p = P_w0_[t].head<2>(), q = P_w0_[u].head<2>();
      cross += p.x() * q.y() - p.y() * q.x();
      dot += p.dot(q);
    }
    const double turn = std::atan2(cross, dot);
    double e2 = 0;
    for (const auto& [t, u] : pairs) e2 += (P_w0_[u] - Rz(turn) * P_w0_[t]).squaredNorm();
    // refine() runs theta so that the image of id u lands where id t was:
    // the shifted labeling fits at theta - turn.
    shift_turn_rad_[k] = turn;
    shift_misfit_px_[k] = pairs.empty() ? std::numeric_limits<double>::infinity()
                                        : std::sqrt(e2 / pairs.size()) * px_per_mm;
  }
}

}  // namespace gonio::vision
