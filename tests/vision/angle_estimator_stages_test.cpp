// The stages of AngleEstimator's Algorithm 1 (Dong 2015, sec. 4.C) on their
// own: viewing rays, circle-score candidates (eqs. 18-20), the histogram vote,
// one-to-one matching with refinement at a peak, and the grid-shift rivals.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "gonio/base/units.h"
#include "gonio/vision/angle_estimator.h"
#include "synthetic.h"

namespace gonio::vision {

// Test access to AngleEstimator's private stages (a friend of it).
class AngleEstimatorStages {
 public:
  using Candidate = AngleEstimator::Candidate;
  explicit AngleEstimatorStages(const AngleEstimator& e) : e_(e) {}
  std::vector<Eigen::Vector3d> viewingRays(const std::vector<Eigen::Vector2d>& uv) const {
    return e_.viewingRays(uv);
  }
  std::vector<Candidate> circleCandidates(const std::vector<Eigen::Vector2d>& uv,
                                          double tau_m) const {
    return e_.circleCandidates(uv, e_.viewingRays(uv), tau_m);
  }
  std::vector<int> histogramPeaks(const std::vector<Candidate>& cand) const {
    return e_.histogramPeaks(cand);
  }
  AngleResult hypothesisAtPeak(const std::vector<Candidate>& cand,
                               const std::vector<Eigen::Vector2d>& uv, double theta_peak) const {
    return e_.hypothesisAtPeak(cand, uv, theta_peak);
  }
  std::vector<AngleResult> gridShifts(const AngleResult& best,
                                      const std::vector<Eigen::Vector2d>& uv, bool rematch,
                                      double max_misfit_px) const {
    return e_.gridShifts(best, uv, rematch, max_misfit_px);
  }

 private:
  const AngleEstimator& e_;
};

}  // namespace gonio::vision

using namespace gonio::vision;
using gonio::test::projectAll;
using gonio::test::Scene;
using Candidate = AngleEstimatorStages::Candidate;

namespace {

using gonio::base::kDeg;

double angleDistance(double a, double b) { return std::abs(wrapAngle(a - b)); }

// Histogram bin k <-> (k - 180) deg (as Algorithm 1's search reads it).
double binAngle(int k) { return (k - 180) * kDeg; }

Eigen::Vector3d worldAt(const AxisCalibration& c, int id, double theta) {
  return Rz(theta) * c.axis.targetPointInWorld(c.target.point(id));
}

Eigen::Vector3d cameraCentre(const AxisCalibration& c) {
  return -c.axis.R_cam_from_world().transpose() * c.axis.T_cam_from_world;
}

// Exact (sigma 0) or noisy projections of every target point at theta,
// shuffled; ids[j] is the target point image point j really is.
struct Observed {
  std::vector<Eigen::Vector2d> uv;
  std::vector<int> ids;
};
Observed observe(const AxisCalibration& c, double theta, double sigma, std::mt19937_64& rng) {
  std::vector<Eigen::Vector2d> all;
  projectAll(c, theta, &all);
  std::vector<int> order(all.size());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  std::normal_distribution<double> n(0, sigma);
  Observed o;
  for (int id : order) {
    o.uv.push_back(all[id] + Eigen::Vector2d(n(rng), n(rng)));
    o.ids.push_back(id);
  }
  return o;
}

// `n` candidates whose implied angle is `deg` (for the histogram alone).
void addVotes(std::vector<Candidate>* cand, double deg, int n) {
  for (int k = 0; k < n; ++k) cand->push_back({k, k, 0.0, wrapAngle(deg * kDeg)});
}

// A board in the plane of rotation 2 m from the axis, its rows along the
// direction of rotation, seen from 650 mm above: a one-column shift is nearly
// a turn about the axis (the only misfit: radii change by at most
// 160 * 20 / 2000 mm along a row).
Scene farBoardScene() {
  Scene s = gonio::test::inPlaneScene();
  s.truth.camera.dist = {0, 0, 0, 0, 0};
  auto& a = s.truth.axis;
  a.t_mm = 2000;
  Eigen::Matrix3d R_wt;  // target x along world y (tangential), target y radial, z down
  R_wt << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  a.rvec_world_from_target = rvecFromRotation(R_wt);
  const Eigen::Matrix3d R_cw = Eigen::Vector3d(1, -1, -1).asDiagonal();
  a.rvec_cam_from_world = rvecFromRotation(R_cw);
  a.T_cam_from_world = -R_cw * Eigen::Vector3d(2050, 80, 650);
  return s;
}

}  // namespace

// --- viewingRays

TEST(AngleEstimatorStages, ViewingRayOfAnExactProjectionPassesThroughThePoint) {
  const struct {
    Scene s;
    std::vector<double> deg;
  } cases[] = {{gonio::test::inPlaneScene(), {-150, 35, 170}},  // distortion on
               {gonio::test::obliqueScene(), {-20, 0, 25}},     // distortion on
               {gonio::test::dongScene(), {10, 45, 80}}};
  for (const auto& [s, degs] : cases) {
    const AngleEstimator est(s.truth);
    const AngleEstimatorStages st(est);
    const Eigen::Vector3d C = cameraCentre(s.truth);
    for (double deg : degs) {
      std::vector<Eigen::Vector2d> uv;
      ASSERT_TRUE(projectAll(s.truth, deg * kDeg, &uv)) << deg;
      const std::vector<Eigen::Vector3d> rays = st.viewingRays(uv);
      ASSERT_EQ(rays.size(), uv.size());
      for (int i = 0; i < static_cast<int>(uv.size()); ++i) {
        const Eigen::Vector3d to_point = worldAt(s.truth, i, deg * kDeg) - C;
        const Eigen::Vector3d d = rays[i].normalized();
        EXPECT_GT(to_point.dot(d), 0) << deg << " deg, point " << i;  // in front of the camera
        EXPECT_LT(to_point.cross(d).norm(), 1e-6) << deg << " deg, point " << i;
      }
    }
  }
}

// --- circleCandidates

TEST(AngleEstimatorStages, EveryPointsTrueTargetIsACandidateAtItsAngle) {
  for (const Scene& s : {gonio::test::inPlaneScene(), gonio::test::dongScene()}) {
    const AngleEstimator est(s.truth);
    const AngleEstimatorStages st(est);
    const double tau_m = 0.1 * s.truth.target.minSpacing();
    std::mt19937_64 rng(11);
    for (double deg : {37.3, 62.9}) {
      const Observed o = observe(s.truth, deg * kDeg, 0.0, rng);
      const std::vector<Candidate> cand = st.circleCandidates(o.uv, tau_m);
      std::vector<int> found(o.uv.size(), 0);
      for (const Candidate& c : cand) {
        EXPECT_LE(c.score_mm, tau_m);
        // In the plane of its own target the ray hits that target's world
        // position: the score is the difference of the two radii.
        const Eigen::Vector3d P_true = worldAt(s.truth, o.ids[c.point], 0);
        const Eigen::Vector3d P_cand = worldAt(s.truth, c.target, 0);
        if (std::abs(P_cand.z() - P_true.z()) < 1e-9) {
          EXPECT_NEAR(c.score_mm, std::abs(P_true.head<2>().norm() - P_cand.head<2>().norm()),
                      1e-6);
        }
        if (c.target != o.ids[c.point]) continue;
        EXPECT_LT(c.score_mm, 1e-6) << deg << " deg, point " << c.point;
        EXPECT_LT(angleDistance(c.theta, deg * kDeg), 1e-7) << deg << " deg, point " << c.point;
        ++found[c.point];
      }
      for (size_t j = 0; j < o.uv.size(); ++j)
        EXPECT_EQ(found[j], 1) << deg << " deg: target " << o.ids[j] << " not a candidate";
    }
  }
}

TEST(AngleEstimatorStages, NoisyPointsKeepTheirTrueTargetAmongTheCandidates) {
  const Scene s = gonio::test::inPlaneScene();
  const AngleEstimator est(s.truth);
  const AngleEstimatorStages st(est);
  const double tau_m = 0.1 * s.truth.target.minSpacing();  // 2 mm; 0.3 px is about 0.25 mm
  std::mt19937_64 rng(12);
  for (double deg : {-120.0, 15.0, 95.0}) {
    const Observed o = observe(s.truth, deg * kDeg, 0.3, rng);
    std::vector<int> found(o.uv.size(), 0);
    for (const Candidate& c : st.circleCandidates(o.uv, tau_m))
      if (c.target == o.ids[c.point]) ++found[c.point];
    for (size_t j = 0; j < o.uv.size(); ++j) EXPECT_EQ(found[j], 1) << deg << " deg, point " << j;
  }
}

TEST(AngleEstimatorStages, APointFarFromTheBoardHasNoCandidate) {
  const Scene s = gonio::test::inPlaneScene();
  const AngleEstimator est(s.truth);
  const AngleEstimatorStages st(est);
  // The board lies in one plane z = z0 of the world: a point of that plane
  // at 1.5 times the largest target radius fits no target circle.
  const int n = s.truth.target.numPoints();
  const double z0 = worldAt(s.truth, 0, 0).z();
  double r_max = 0;
  for (int i = 0; i < n; ++i) {
    ASSERT_NEAR(worldAt(s.truth, i, 0).z(), z0, 1e-9);
    r_max = std::max(r_max, worldAt(s.truth, i, 0).head<2>().norm());
  }
  const Eigen::Vector3d far_w = Rz(0.7) * Eigen::Vector3d(1.5 * r_max, 0, z0);
  const Eigen::Vector3d far_c =
      s.truth.axis.R_cam_from_world() * far_w + s.truth.axis.T_cam_from_world;
  const std::vector<Eigen::Vector2d> uv = {project(s.truth.camera, far_c)};
  EXPECT_TRUE(st.circleCandidates(uv, 0.1 * s.truth.target.minSpacing()).empty());
  // It is seen: a tau_m wider than its distance to the outermost circle
  // (0.5 r_max) makes the outermost target points candidates.
  const std::vector<Candidate> wide = st.circleCandidates(uv, 0.5 * r_max + 1);
  ASSERT_FALSE(wide.empty());
  for (const Candidate& c : wide) {
    const double r_target = worldAt(s.truth, c.target, 0).head<2>().norm();
    EXPECT_NEAR(c.score_mm, 1.5 * r_max - r_target, 1e-6) << c.target;
  }
}

TEST(AngleEstimatorStages, CandidatesGrowWithTauM) {
  const Scene s = gonio::test::dongScene();
  const AngleEstimator est(s.truth);
  const AngleEstimatorStages st(est);
  std::mt19937_64 rng(13);
  const Observed o = observe(s.truth, 45 * kDeg, 0.2, rng);
  std::vector<std::pair<int, int>> previous;
  for (double tau_m : {0.5, 1.0, 3.0, 9.0, 27.0}) {
    std::vector<std::pair<int, int>> pairs;
    for (const Candidate& c : st.circleCandidates(o.uv, tau_m)) {
      EXPECT_LE(c.score_mm, tau_m);
      pairs.emplace_back(c.point, c.target);
    }
    std::sort(pairs.begin(), pairs.end());
    // Every pair of the tighter tau_m is still a candidate, and more join.
    EXPECT_TRUE(std::includes(pairs.begin(), pairs.end(), previous.begin(), previous.end()))
        << tau_m;
    EXPECT_GT(pairs.size(), previous.size()) << tau_m;
    previous = std::move(pairs);
  }
}

// --- histogramPeaks

TEST(AngleEstimatorStages, FirstPeakIsTheTrueAngleAlsoAcrossTheSeam) {
  const Scene s = gonio::test::inPlaneScene();
  const AngleEstimator est(s.truth);
  const AngleEstimatorStages st(est);
  const double tau_a = est.options().tau_alpha_deg * kDeg;
  std::mt19937_64 rng(14);
  for (double deg : {37.3, -122.6, 179.8, -179.8, 180.0}) {
    const Observed o = observe(s.truth, deg * kDeg, 0.0, rng);
    const std::vector<int> peaks =
        st.histogramPeaks(st.circleCandidates(o.uv, 0.1 * s.truth.target.minSpacing()));
    ASSERT_FALSE(peaks.empty()) << deg;
    EXPECT_LT(angleDistance(binAngle(peaks[0]), deg * kDeg), tau_a)
        << deg << " deg: first peak at " << binAngle(peaks[0]) / kDeg;
  }
}

TEST(AngleEstimatorStages, VotesAtPlusAndMinus180AreOneDirection) {
  const AngleEstimator est(gonio::test::inPlaneScene().truth);
  const AngleEstimatorStages st(est);
  // 30 votes each side of the seam outweigh 45 at 90 deg only if the
  // histogram joins -180 and 180.
  std::vector<Candidate> cand;
  addVotes(&cand, 179.8, 30);
  addVotes(&cand, -179.6, 30);
  addVotes(&cand, 90, 45);
  const std::vector<int> peaks = st.histogramPeaks(cand);
  ASSERT_GE(peaks.size(), 2u);
  EXPECT_LT(angleDistance(binAngle(peaks[0]), M_PI), 1 * kDeg) << binAngle(peaks[0]) / kDeg;
  EXPECT_LT(angleDistance(binAngle(peaks[1]), 90 * kDeg), 1 * kDeg) << binAngle(peaks[1]) / kDeg;
}

TEST(AngleEstimatorStages, ASecondClusterIsASecondPeakAtLeast3TauAlphaAway) {
  const AngleEstimator est(gonio::test::inPlaneScene().truth);
  const AngleEstimatorStages st(est);
  const double tau_a = est.options().tau_alpha_deg * kDeg;
  std::vector<Candidate> cand;
  addVotes(&cand, 30.2, 40);
  addVotes(&cand, 32.8, 30);  // the shoulder of the first: within 3 tau_alpha, no peak
  addVotes(&cand, -100.4, 20);
  const std::vector<int> peaks = st.histogramPeaks(cand);
  ASSERT_EQ(peaks.size(), 2u);
  EXPECT_LT(angleDistance(binAngle(peaks[0]), 30.2 * kDeg), tau_a);
  EXPECT_LT(angleDistance(binAngle(peaks[1]), -100.4 * kDeg), tau_a);
  EXPECT_GE(angleDistance(binAngle(peaks[0]), binAngle(peaks[1])), 3 * tau_a);
  EXPECT_TRUE(st.histogramPeaks({}).empty());
}

// --- hypothesisAtPeak

TEST(AngleEstimatorStages, ExactPointsAtTheTruePeakGetTheirIdsAndAngle) {
  for (const Scene& s : {gonio::test::inPlaneScene(), gonio::test::dongScene()}) {
    const AngleEstimator est(s.truth);
    const AngleEstimatorStages st(est);
    std::mt19937_64 rng(15);
    for (double deg : {37.3, 62.9}) {
      const Observed o = observe(s.truth, deg * kDeg, 0.0, rng);
      const auto cand = st.circleCandidates(o.uv, 0.1 * s.truth.target.minSpacing());
      const AngleResult r = st.hypothesisAtPeak(cand, o.uv, std::lround(deg) * kDeg);
      ASSERT_EQ(r.status, AngleStatus::kOk) << deg;
      EXPECT_EQ(r.match, o.ids) << deg;
      EXPECT_EQ(r.points, s.truth.target.numPoints()) << deg;
      EXPECT_LT(angleDistance(r.theta_rad, deg * kDeg), 1e-6) << deg;
    }
  }
}

TEST(AngleEstimatorStages, SpuriousPointsAtTheTruePeakStayUnmatched) {
  const Scene s = gonio::test::inPlaneScene();
  const AngleEstimator est(s.truth);
  const AngleEstimatorStages st(est);
  std::mt19937_64 rng(16);
  std::uniform_real_distribution<double> U(0, 1);
  const int n = s.truth.target.numPoints();
  for (double deg : {-140.7, 12.4, 100.1}) {
    Observed o = observe(s.truth, deg * kDeg, 0.2, rng);
    for (int k = 0; k < (3 * n + 9) / 10; ++k) {  // 30 % spurious points anywhere in the image
      o.uv.emplace_back(U(rng) * 640, U(rng) * 480);
      o.ids.push_back(-1);
    }
    const auto cand = st.circleCandidates(o.uv, 0.1 * s.truth.target.minSpacing());
    const AngleResult r = st.hypothesisAtPeak(cand, o.uv, std::lround(deg) * kDeg);
    ASSERT_EQ(r.status, AngleStatus::kOk) << deg;
    EXPECT_EQ(r.match, o.ids) << deg;
    EXPECT_LT(angleDistance(r.theta_rad, deg * kDeg), 5 * r.sigma_rad) << deg;
  }
}

TEST(AngleEstimatorStages, TheRematchRecoversACornerTheCircleScoreRejected) {
  const Scene s = gonio::test::inPlaneScene();
  const AngleEstimator est(s.truth);
  const AngleEstimatorStages st(est);
  const double tau_m = 1.0;  // mm
  std::mt19937_64 rng(19);
  for (double deg : {-75.2, 48.6}) {
    Observed o = observe(s.truth, deg * kDeg, 0.0, rng);
    // Image point 0 seen 1.5 mm farther from the axis than its target point:
    // outside tau_m of its circle, yet under 3 px (outlier_px) from where
    // the board at the true angle puts it.
    const int id = o.ids[0];
    Eigen::Vector3d X = worldAt(s.truth, id, deg * kDeg);
    X.head<2>() *= 1 + 1.5 / X.head<2>().norm();
    o.uv[0] = project(s.truth.camera,
                      s.truth.axis.R_cam_from_world() * X + s.truth.axis.T_cam_from_world);
    const auto cand = st.circleCandidates(o.uv, tau_m);
    for (const Candidate& c : cand) ASSERT_FALSE(c.point == 0 && c.target == id) << deg;
    const AngleResult r = st.hypothesisAtPeak(cand, o.uv, std::lround(deg) * kDeg);
    ASSERT_EQ(r.status, AngleStatus::kOk) << deg;
    EXPECT_EQ(r.match, o.ids) << deg;
    EXPECT_LT(angleDistance(r.theta_rad, deg * kDeg), 0.01 * kDeg) << deg;
  }
}

// --- gridShifts

TEST(AngleEstimatorStages, ColumnShiftOfAFarBoardIsOneSquaresTurnAway) {
  const Scene s = farBoardScene();
  const AngleEstimator est(s.truth);
  const AngleEstimatorStages st(est);
  const int n = s.truth.target.numPoints(), cols = s.truth.target.cols;
  // One square along the rows at the board's middle radius.
  const double square_turn =
      s.truth.target.minSpacing() / worldAt(s.truth, n / 2, 0).head<2>().norm();
  std::mt19937_64 rng(17);
  for (double deg : {-2.0, 0.0, 3.0}) {
    const Observed o = observe(s.truth, deg * kDeg, 0.0, rng);
    const AngleResult best = est.refine(o.uv, o.ids, deg * kDeg);
    ASSERT_TRUE(best.ok());
    // As tracking asks: only the shifts the geometry allows. Shifting the
    // rows (radially) is no turn at all, so just the two column shifts.
    const std::vector<AngleResult> h =
        st.gridShifts(best, o.uv, false, 20 * est.fitLimitPx(best.points));
    ASSERT_EQ(h.size(), 2u) << deg;
    for (int k = 0; k < 2; ++k) {
      const int step = k == 0 ? 1 : -1;
      // The labeling shifted by +1 fits where id t + 1 lies where t was:
      // the board turned back by one square.
      EXPECT_NEAR(wrapAngle(h[k].theta_rad - deg * kDeg), -step * square_turn, 0.02 * square_turn)
          << deg << " deg, step " << step;
      EXPECT_EQ(h[k].points, n - n / cols) << deg << " deg, step " << step;
      for (size_t j = 0; j < o.uv.size(); ++j) {
        const int t = o.ids[j], col = t % cols;
        const bool in_row = col + step >= 0 && col + step < cols;
        EXPECT_EQ(h[k].match[j], in_row ? t + step : -1) << deg << " deg, step " << step;
      }
    }
  }
}

TEST(AngleEstimatorStages, BoardInThePlaneOfRotationHasNoShiftAtTrackingsLimit) {
  const Scene s = gonio::test::inPlaneScene();
  const AngleEstimator est(s.truth);
  const AngleEstimatorStages st(est);
  std::mt19937_64 rng(18);
  const double deg = 35;
  const Observed o = observe(s.truth, deg * kDeg, 0.0, rng);
  const AngleResult best = est.refine(o.uv, o.ids, deg * kDeg);
  ASSERT_TRUE(best.ok());
  const double limit_px = 20 * est.fitLimitPx(best.points);
  // Why none: the board around the axis turns as a whole; no turn moves it
  // by one square. Refined without dropping outliers, from every start in
  // +-20 deg, the column-shifted labeling is left far above tracking's limit.
  AngleEstimatorOptions keep_all;
  keep_all.outlier_px = 1e9;
  const AngleEstimator lax(s.truth, keep_all);
  const int cols = s.truth.target.cols;
  std::vector<int> shifted(o.ids.size(), -1);
  for (size_t j = 0; j < o.ids.size(); ++j)
    if (o.ids[j] % cols + 1 < cols) shifted[j] = o.ids[j] + 1;
  double best_rms = std::numeric_limits<double>::infinity();
  for (double start = -20; start <= 20; start += 1)
    best_rms = std::min(best_rms, lax.refine(o.uv, shifted, (deg + start) * kDeg).rms_px);
  EXPECT_GT(best_rms, 2 * limit_px);
  EXPECT_TRUE(st.gridShifts(best, o.uv, false, limit_px).empty());
  // Without the limit (as Algorithm 1's search probes them) every shift is
  // refined; the +1 column's keeps only ids shifted by one.
  const std::vector<AngleResult> all =
      st.gridShifts(best, o.uv, false, std::numeric_limits<double>::infinity());
  ASSERT_EQ(all.size(), 4u);
  for (size_t j = 0; j < o.uv.size(); ++j)
    EXPECT_TRUE(all[0].match[j] == -1 || all[0].match[j] == shifted[j]) << j;
}
