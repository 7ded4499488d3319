// Sigma honesty (issue 6): does the 1-sigma each angle reports follow its
// error? Per placement and noise level, RMS(err / sigma) (1 when honest) and
// max |err / sigma|, with the split of sigma into the test frame's share
// (sigma_meas) and the calibration's (sigma_cal), on
//  - rendered image sequences (the `gonio simulate` scenes, rendered in
//    process): per seed one calibration from 12 rendered frames (intrinsics
//    from the sequence; in-plane: the true intrinsics, as calibrate axis needs
//    them there), then unoccluded rendered test frames through detectCorners;
//  - points (bench/dong_accuracy.cpp's protocol): Gaussian noise on the exact
//    projections, m = 10 + reference, intrinsics from the sequence.
// Beside them, two diagnostics from the same detected points: the estimator
// built on the true calibration (no calibration error, sigma_cal = 0) gives
// err_true / sigma_meas_true, the test frame's own honesty; and the part of the
// error the calibration adds, err - err_true, against sigma_cal.
// The sigma gate is off (max_sigma_deg = 90) so no answer is selected by its sigma.
//
// `--only bias`: with the true calibration, whether the corner error on images is
// noise (see runBias).
//
//   build/bin/sigma_honesty [--seeds N] [--frames N] [--trials N] [--only images|points|bias]
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "gonio/base/units.h"
#include "gonio/cli/scenes.h"
#include "gonio/vision/angle_estimator.h"
#include "gonio/vision/axis_calibration.h"
#include "gonio/vision/corner_detect.h"
#include "gonio/vision/render.h"

using namespace gonio;
using namespace gonio::vision;

namespace {

using gonio::base::kDeg;

struct Args {
  int seeds = 4;    // calibrations per image configuration
  int frames = 30;  // test frames per calibration
  int trials = 20;  // calibrations per point noise level
  std::string only;
};

// One answered test frame.
struct Sample {
  double err = 0, sigma = 0, sigma_meas = 0, sigma_cal = 0;  // radians
  double err_true = 0, sigma_meas_true = 0;                  // true calibration
  bool has_true = false;
  double frame_rms_px = 0, calib_rms_px = 0;
};

struct Table {
  std::vector<Sample> s;
  int total = 0;
  int calibrations = 0, flipped = 0;  // of them, with the opposite axis direction
};

// -1 when `cal` turned out with the opposite axis direction to `truth`.
double signAgainstTruth(const AxisCalibration& cal, const AxisCalibration& truth) {
  return cal.axis.axisDirectionInCamera().dot(truth.axis.axisDirectionInCamera()) < 0 ? -1 : 1;
}

double rms(const std::vector<double>& v) {
  double a = 0;
  for (double x : v) a += x * x;
  return v.empty() ? 0 : std::sqrt(a / v.size());
}

double maxAbs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

void printHeader() {
  std::printf(
      "| data | placement | noise | answered | RMS err (deg) | RMS sigma (deg) | RMS sigma_meas "
      "(deg) | RMS sigma_cal (deg) | RMS(err/sigma) | max abs(err/sigma) | true calib: "
      "RMS(err/sigma_meas) | RMS((err - err_true)/sigma_cal) | frame RMS px | calib RMS px | "
      "calibrations (sign flipped) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
}

void printRow(const char* data, const std::string& placement, const std::string& noise,
              const Table& t) {
  std::vector<double> err, sig, sm, sc, z, zt, zc, fr, cr;
  for (const Sample& x : t.s) {
    err.push_back(x.err / kDeg);
    sig.push_back(x.sigma / kDeg);
    sm.push_back(x.sigma_meas / kDeg);
    sc.push_back(x.sigma_cal / kDeg);
    z.push_back(x.err / x.sigma);
    if (x.has_true) {
      zt.push_back(x.err_true / x.sigma_meas_true);
      if (x.sigma_cal > 0) zc.push_back((x.err - x.err_true) / x.sigma_cal);
    }
    fr.push_back(x.frame_rms_px);
    cr.push_back(x.calib_rms_px);
  }
  std::printf(
      "| %s | %s | %s | %zu/%d | %.4f | %.4f | %.4f | %.4f | %.2f | %.1f | %.2f | %.2f | %.4f | "
      "%.4f | %d (%d) |\n",
      data, placement.c_str(), noise.c_str(), t.s.size(), t.total, rms(err), rms(sig), rms(sm),
      rms(sc), rms(z), maxAbs(z), rms(zt), rms(zc), rms(fr), rms(cr), t.calibrations, t.flipped);
  std::fflush(stdout);
}

AngleEstimatorOptions honestyOptions(double point_sigma_px) {
  AngleEstimatorOptions eo;
  eo.max_sigma_deg = 90;     // no selection by sigma
  if (point_sigma_px > 0) {  // dong_accuracy's gates scaled to the simulated noise
    eo.max_rms_px = 1.5 + 3 * point_sigma_px;
    eo.outlier_px = 3 + 4 * point_sigma_px;
  }
  return eo;
}

// Measures `uv` (true angle `beta`) with both estimators and records the answer.
// `sign` is -1 where the calibration chose the opposite axis direction to the
// truth's (issue 6 finding 1, not a sigma matter): its angles are then -beta.
void record(const AngleEstimator& est, const AngleEstimator& est_true, double calib_rms,
            const std::vector<Eigen::Vector2d>& uv, double beta, double sign, Table* t) {
  ++t->total;
  const AngleResult r = est.estimate(uv);
  if (!r.ok()) return;
  Sample x;
  x.err = wrapAngle(r.theta_rad - sign * beta);
  x.sigma = r.sigma_rad;
  x.sigma_meas = r.sigma_meas_rad;
  x.sigma_cal = r.sigma_cal_rad;
  x.frame_rms_px = r.rms_px;
  x.calib_rms_px = calib_rms;
  const AngleResult rt = est_true.estimate(uv);
  if (rt.ok()) {
    x.has_true = true;
    x.err_true = wrapAngle(rt.theta_rad - beta);
    x.sigma_meas_true = rt.sigma_meas_rad;
  }
  t->s.push_back(x);
}

// --- Rendered images ---------------------------------------------------------

struct ImageConfig {
  std::string placement;
  double blur, noise, exposure_jitter;
  std::string distortion;
};

RenderOptions renderOptions(const ImageConfig& c, std::mt19937_64& rng, std::uint64_t seed) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  RenderOptions r;
  r.blur_sigma_px = c.blur;
  r.noise_sigma_grey = c.noise;
  r.exposure = 1.0 + c.exposure_jitter * (2 * unit(rng) - 1);
  r.seed = seed;
  return r;
}

// Calibration from 12 rendered frames: the reference at 0, the others
// stratified over the preset's calibration range (as `gonio simulate`).
std::optional<AxisCalibration> calibrateFromImages(const cli::ScenePreset& s, const ImageConfig& c,
                                                   std::mt19937_64& rng, std::uint64_t seed) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int m = 12;
  std::vector<LabeledView> views;
  for (int i = 0; i < m; ++i) {
    const double step = (s.calib_max_deg - s.calib_min_deg) / (m - 1);
    const double deg = i == 0 ? 0.0 : s.calib_min_deg + (i - 1 + unit(rng)) * step;
    const RenderedFrame f = renderTarget(s.camera, s.target, s.axis.camFromTarget(deg * kDeg),
                                         renderOptions(c, rng, seed * 7919 + i));
    auto board = detectBoardLabeled(f.image, s.target);
    if (!board) {
      if (i == 0) return std::nullopt;
      continue;
    }
    views.push_back({"c" + std::to_string(i), board->ids, board->uv});
  }
  AxisCalibrationOptions o;
  o.loss.type = RobustLossType::kHuber;  // as `gonio calibrate axis`
  o.loss.scale_px = 1.0;
  if (c.placement == "in-plane") o.intrinsics = s.camera;
  const AxisCalibrationResult cal =
      calibrateAxis(s.target, views, s.camera.width, s.camera.height, o);
  if (!cal.ok) {
    std::fprintf(stderr, "%s seed %llu: calibration failed: %s\n", c.placement.c_str(),
                 static_cast<unsigned long long>(seed), cal.error.c_str());
    return std::nullopt;
  }
  return cal.calibration;
}

Table runImages(const ImageConfig& c, const Args& a) {
  Table t;
  for (int seed = 1; seed <= a.seeds; ++seed) {
    auto scene = cli::makeScene(c.placement, cli::nominalTarget(), c.distortion, 640, 480);
    if (!scene) {
      std::fprintf(stderr, "%s\n", scene.error().c_str());
      return t;
    }
    std::mt19937_64 rng(seed * 1000003ULL + static_cast<std::uint64_t>(c.noise * 10));
    const auto cal = calibrateFromImages(scene.value(), c, rng, seed);
    if (!cal) continue;
    const AxisCalibration truth{scene->camera, scene->target, scene->axis};
    const AngleEstimator est(*cal, honestyOptions(0));
    const AngleEstimator est_true(truth, honestyOptions(0));
    const double sign = signAgainstTruth(*cal, truth);
    ++t.calibrations;
    t.flipped += sign < 0;
    std::uniform_real_distribution<double> U(scene->test_min_deg, scene->test_max_deg);
    for (int k = 0; k < a.frames; ++k) {
      const double beta = wrapAngle(U(rng) * kDeg);
      const RenderedFrame f =
          renderTarget(scene->camera, scene->target, scene->axis.camFromTarget(beta),
                       renderOptions(c, rng, seed * 15485863ULL + k));
      std::vector<Eigen::Vector2d> uv;
      for (const Corner& cr : detectCorners(f.image)) uv.push_back(cr.uv);
      record(est, est_true, cal->rms_px, uv, beta, sign, &t);
    }
  }
  return t;
}

// --- Is the corner error noise? ---------------------------------------------
// With the true calibration: each test angle rendered with 8 noise draws. The
// error of the angle from the corners averaged over the draws is what a
// deterministic per-corner bias alone does; beside it the single frames' error,
// both against the single frames' sigma_meas. Bias that sigma_meas (which
// treats the residuals as independent noise) does not cover shows as an
// averaged-corner ratio near or above 1.
struct BiasRow {
  double single = 0, averaged = 0;
  int angles = 0;
};

BiasRow runBias(const ImageConfig& c) {
  BiasRow row;
  auto scene = cli::makeScene(c.placement, cli::nominalTarget(), c.distortion, 640, 480);
  if (!scene) return row;
  const AxisCalibration truth{scene->camera, scene->target, scene->axis};
  const AngleEstimator est(truth, honestyOptions(0));
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> U(scene->test_min_deg, scene->test_max_deg);
  double s2 = 0, a2 = 0;
  int ns = 0;
  for (int k = 0; k < 12; ++k) {
    const double th = wrapAngle(U(rng) * kDeg);
    std::vector<Eigen::Vector2d> sum(truth.target.numPoints(), Eigen::Vector2d::Zero());
    std::vector<int> seen(truth.target.numPoints(), 0);
    double var = 0;
    int ok = 0;
    for (int draw = 0; draw < 8; ++draw) {
      RenderOptions ro = renderOptions(c, rng, 1000 * k + draw);
      ro.exposure = 1;  // only the noise differs between the draws
      const RenderedFrame f =
          renderTarget(truth.camera, truth.target, truth.axis.camFromTarget(th), ro);
      std::vector<Eigen::Vector2d> uv;
      for (const Corner& cr : detectCorners(f.image)) uv.push_back(cr.uv);
      const AngleResult r = est.estimate(uv);
      if (!r.ok()) continue;
      ++ok;
      var += r.sigma_meas_rad * r.sigma_meas_rad;
      const double z = wrapAngle(r.theta_rad - th) / r.sigma_meas_rad;
      s2 += z * z, ++ns;
      for (size_t j = 0; j < uv.size(); ++j)
        if (r.match[j] >= 0) sum[r.match[j]] += uv[j], ++seen[r.match[j]];
    }
    std::vector<Eigen::Vector2d> avg;
    for (size_t i = 0; i < sum.size(); ++i)
      if (ok > 0 && seen[i] == ok) avg.push_back(sum[i] / ok);
    const AngleResult ra = est.estimate(avg);
    if (!ra.ok()) continue;
    const double za = wrapAngle(ra.theta_rad - th) / std::sqrt(var / ok);
    a2 += za * za, ++row.angles;
  }
  row.single = ns ? std::sqrt(s2 / ns) : 0;
  row.averaged = row.angles ? std::sqrt(a2 / row.angles) : 0;
  return row;
}

// --- Points (Dong 2015 sec. 5.A, as bench/dong_accuracy.cpp) -----------------

std::vector<Eigen::Vector2d> projectAll(const AxisCalibration& c, double theta) {
  const Eigen::Isometry3d T = c.axis.camFromTarget(theta);
  std::vector<Eigen::Vector2d> uv;
  for (int i = 0; i < c.target.numPoints(); ++i)
    uv.push_back(project(c.camera, T * c.target.point(i)));
  return uv;
}

Table runPoints(double sigma, const Args& a) {
  Table t;
  auto scene = cli::makeScene("dong", cli::nominalTarget());
  if (!scene) return t;
  const AxisCalibration truth{scene->camera, scene->target, scene->axis};
  std::uniform_real_distribution<double> U(scene->calib_min_deg, scene->calib_max_deg);
  std::normal_distribution<double> N(0, 1);
  for (int trial = 0; trial < a.trials; ++trial) {
    std::mt19937_64 rng(1000 * trial + static_cast<int>(sigma * 100));
    std::vector<LabeledView> views;
    for (int v = 0; v <= 10; ++v) {
      const auto uv = projectAll(truth, v == 0 ? 0.0 : U(rng) * kDeg);
      LabeledView lv{"c" + std::to_string(v), {}, {}};
      for (size_t k = 0; k < uv.size(); ++k) {
        lv.ids.push_back(static_cast<int>(k));
        lv.uv.push_back(uv[k] + sigma * Eigen::Vector2d(N(rng), N(rng)));
      }
      views.push_back(std::move(lv));
    }
    const AxisCalibrationResult cal = calibrateAxis(truth.target, views, 640, 480);
    if (!cal.ok) continue;
    const AngleEstimator est(cal.calibration, honestyOptions(sigma));
    // The true calibration as one fitted at this noise would report it (its
    // rms_px feeds the moved-camera test and the corner noise).
    AxisCalibration truth_seen = truth;
    truth_seen.rms_px = std::sqrt(2.0) * sigma;
    const AngleEstimator est_true(truth_seen, honestyOptions(sigma));
    const double sign = signAgainstTruth(cal.calibration, truth);
    ++t.calibrations;
    t.flipped += sign < 0;
    for (int k = 0; k < 100; ++k) {
      const double beta = U(rng) * kDeg;
      auto uv = projectAll(truth, beta);
      for (auto& p : uv) p += sigma * Eigen::Vector2d(N(rng), N(rng));
      std::shuffle(uv.begin(), uv.end(), rng);
      record(est, est_true, cal.calibration.rms_px, uv, beta, sign, &t);
    }
  }
  return t;
}

bool parseArgs(int argc, char** argv, Args* a) {
  for (int i = 1; i < argc; ++i) {
    auto next = [&](int* v) { return i + 1 < argc && (*v = std::atoi(argv[++i])) > 0; };
    if (!std::strcmp(argv[i], "--seeds")) {
      if (!next(&a->seeds)) return false;
    } else if (!std::strcmp(argv[i], "--frames")) {
      if (!next(&a->frames)) return false;
    } else if (!std::strcmp(argv[i], "--trials")) {
      if (!next(&a->trials)) return false;
    } else if (!std::strcmp(argv[i], "--only") && i + 1 < argc) {
      a->only = argv[++i];
      if (a->only != "images" && a->only != "points" && a->only != "bias") return false;
    } else {
      return false;
    }
  }
  return true;
}

std::vector<ImageConfig> imageConfigs() {
  return {
      {"dong", 0.5, 1, 0.2, "mild"},       {"dong", 0.9, 2, 0.3, "strong"},
      {"dong", 1.3, 3, 0.3, "mild"},       {"oblique", 0.5, 1, 0.2, "mild"},
      {"oblique", 0.9, 2, 0.3, "strong"},  {"oblique", 1.3, 3, 0.3, "mild"},
      {"edge-on", 0.5, 1, 0.2, "mild"},    {"edge-on", 0.9, 2, 0.3, "mild"},
      {"edge-on", 1.3, 3, 0.3, "mild"},    {"in-plane", 0.5, 1, 0.2, "mild"},
      {"in-plane", 0.9, 2, 0.3, "strong"}, {"in-plane", 1.3, 3, 0.3, "mild"},
  };
}

std::string noiseLabel(const ImageConfig& c) {
  char noise[64];
  std::snprintf(noise, sizeof noise, "blur %.1f, grey %.0f, %s", c.blur, c.noise,
                c.distortion.c_str());
  return noise;
}

void printBiasTable() {
  std::printf(
      "| placement | noise | test angles | single frames: RMS(err/sigma_meas) | corners averaged "
      "over 8 draws: RMS(err/sigma_meas) |\n|---|---|---|---|---|\n");
  for (const ImageConfig& c : imageConfigs()) {
    const BiasRow r = runBias(c);
    std::printf("| %s | %s | %d | %.2f | %.2f |\n", c.placement.c_str(), noiseLabel(c).c_str(),
                r.angles, r.single, r.averaged);
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (!parseArgs(argc, argv, &a)) {
    std::fprintf(stderr,
                 "usage: sigma_honesty [--seeds N] [--frames N] [--trials N] "
                 "[--only images|points|bias]\n");
    return 2;
  }
  if (a.only == "bias") {
    printBiasTable();
    return 0;
  }
  printHeader();
  if (a.only != "points")
    for (const ImageConfig& c : imageConfigs())
      printRow("images", c.placement, noiseLabel(c), runImages(c, a));
  if (a.only != "images") {
    for (double sigma : {0.1, 0.5, 1.0, 2.0, 4.0}) {
      char noise[32];
      std::snprintf(noise, sizeof noise, "%.1f px", sigma);
      printRow("points", "dong", noise, runPoints(sigma, a));
    }
  }
  return 0;
}
