#include "gonio/cli/simulate.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "gonio/base/units.h"
#include "gonio/io/atomic_file.h"
#include "gonio/io/calibration_file.h"
#include "gonio/io/csv_files.h"
#include "gonio/io/target_file.h"
#include "gonio/vision/render.h"

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary

namespace fs = std::filesystem;

namespace {

using gonio::base::kDeg;

bool insidePolygon(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& poly) {
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto& a = poly[i];
    const auto& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

struct Projection {
  std::vector<Eigen::Vector2d> uv;  // per target id
  std::vector<bool> visible;
};

// Exact projections at theta; a point is visible when in front of the camera,
// at least 3 px inside the image and not under an occluder.
Projection projectAll(const ScenePreset& s, double theta_rad,
                      const std::vector<vision::Occluder>& occluders) {
  Projection p;
  const Eigen::Isometry3d cam_from_target = s.axis.camFromTarget(theta_rad);
  const int n = s.target.numPoints();
  p.uv.resize(n);
  p.visible.assign(n, false);
  for (int id = 0; id < n; ++id) {
    const Eigen::Vector3d X = cam_from_target * s.target.point(id);
    if (X.z() <= 1e-6) continue;
    p.uv[id] = vision::project(s.camera, X);
    const double m = 3;
    bool vis = p.uv[id].x() >= m && p.uv[id].y() >= m && p.uv[id].x() <= s.camera.width - 1 - m &&
               p.uv[id].y() <= s.camera.height - 1 - m;
    for (const auto& o : occluders)
      if (vis && insidePolygon(p.uv[id], o.polygon_px)) vis = false;
    p.visible[id] = vis;
  }
  return p;
}

std::string frameName(char prefix, int i, int total) {
  const int digits = std::max(3, static_cast<int>(std::to_string(std::max(total - 1, 0)).size()));
  std::string n = std::to_string(i);
  std::string name(1, prefix);
  name.append(digits - n.size(), '0').append(n);
  return name;
}

Status writePng(const std::string& path, const cv::Mat& image) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", image, buf)) return Error{path + ": cannot encode PNG"};
  return writeFileAtomically(path, std::string(buf.begin(), buf.end()));
}

}  // namespace

std::string SimulateOptions::validate() const {
  if (out_dir.empty()) return "--out: output folder required";
  if (frames < 0 || frames > 100000) return "--frames must be in 0..100000";
  if (calibration_frames < 3 || calibration_frames > 10000)
    return "--calibration-frames must be in 3..10000";
  if (range_min_deg.has_value() != range_max_deg.has_value())
    return "--range-deg needs two angles A B";
  if (range_min_deg && !(*range_min_deg < *range_max_deg)) return "--range-deg A B needs A < B";
  if (range_min_deg && (*range_min_deg < -180 || *range_max_deg > 180))
    return "--range-deg must lie in [-180, 180]";
  if (!(blur_px >= 0 && blur_px <= 20)) return "--blur must be in 0..20 px";
  if (!(noise_grey >= 0 && noise_grey <= 100)) return "--noise must be in 0..100 grey levels";
  if (!(exposure_jitter >= 0 && exposure_jitter < 1)) return "--exposure-jitter must be in [0, 1)";
  if (!(occluded_fraction >= 0 && occluded_fraction <= 1))
    return "--occluded-fraction must be in [0, 1]";
  if (!(occluder_size > 0 && occluder_size < 1)) return "--occluder-size must be in (0, 1)";
  if (!(point_noise_px >= 0 && point_noise_px <= 50)) return "--point-noise must be in 0..50 px";
  if (spurious_points < 0 || spurious_points > 1000) return "--spurious must be in 0..1000";
  return {};
}

Status simulate(const SimulateOptions& o, const ProgressFn& progress) {
  if (const std::string why = o.validate(); !why.empty()) return Error{why};
  auto scene_r =
      makeScene(o.placement, o.target.value_or(nominalTarget()), o.distortion, o.width, o.height);
  if (!scene_r) return Error{scene_r.error()};
  const ScenePreset& s = scene_r.value();

  const fs::path dir(o.out_dir);
  std::error_code ec;
  std::vector<fs::path> stale;
  for (const char* sub : {"calib", "test"})
    if (fs::is_directory(dir / sub, ec))
      for (const auto& e : fs::directory_iterator(dir / sub, ec))
        if (e.path().extension() == ".png") stale.push_back(e.path());
  if (!stale.empty() && !o.overwrite)
    return Error{o.out_dir + ": already holds simulated frames (" + stale[0].string() +
                 ", ...); use --overwrite or another folder"};
  for (const auto& p : stale) fs::remove(p, ec);
  for (const fs::path& d : {dir, dir / "calib", dir / "test"}) {
    fs::create_directories(d, ec);
    if (ec) return Error{d.string() + ": cannot create folder: " + ec.message()};
  }

  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);

  double cmin = s.calib_min_deg, cmax = s.calib_max_deg;
  double tmin = s.test_min_deg, tmax = s.test_max_deg;
  if (o.range_min_deg) {
    cmin = tmin = *o.range_min_deg;
    cmax = tmax = *o.range_max_deg;
  }
  // Calibration: the reference at 0, the others stratified over [cmin, cmax].
  std::vector<double> calib_deg = {0.0};
  const int m = o.calibration_frames;
  for (int i = 0; i < m - 1; ++i)
    calib_deg.push_back(cmin + (i + unit(rng)) * (cmax - cmin) / (m - 1));
  std::vector<double> test_deg;
  for (int i = 0; i < o.frames; ++i) test_deg.push_back(wrapDeg(tmin + unit(rng) * (tmax - tmin)));
  std::vector<int> order(o.frames);
  for (int i = 0; i < o.frames; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<bool> occluded(o.frames, false);
  const int n_occ = static_cast<int>(std::lround(o.occluded_fraction * o.frames));
  for (int i = 0; i < n_occ; ++i) occluded[order[i]] = true;

  const int total = m + o.frames;
  int done = 0;
  auto renderOptions = [&](std::uint64_t seed) {
    vision::RenderOptions r;
    r.blur_sigma_px = o.blur_px;
    r.noise_sigma_grey = o.noise_grey;
    r.exposure = 1.0 + o.exposure_jitter * (2 * unit(rng) - 1);
    r.seed = seed;
    return r;
  };

  CalibrationFile truth;
  truth.camera = s.camera;
  truth.target = s.target;
  truth.has_target = true;
  truth.axis = s.axis;
  truth.direction_rule = vision::chooseAxisDirection(s.axis.axisDirectionInCamera()).rule;
  truth.has_axis = true;
  truth.provenance.calibration_time = isoTimeNowUtc();
  truth.provenance.source = "gonio simulate --placement " + o.placement + " (the true model)";
  truth.provenance.intrinsics_source = "truth";

  std::vector<PointsFrame> calib_points, test_points;
  for (int i = 0; i < m; ++i) {
    const std::string name = frameName('c', i, m);
    const double theta = calib_deg[i] * kDeg;
    const Projection p = projectAll(s, theta, {});
    PointsFrame f{name, {}, {}, {}};
    for (int id = 0; id < s.target.numPoints(); ++id)
      if (p.visible[id]) {
        f.uv.push_back(p.uv[id] + o.point_noise_px * Eigen::Vector2d(gauss(rng), gauss(rng)));
        f.ids.push_back(id);
      }
    calib_points.push_back(std::move(f));
    truth.provenance.frames.push_back(name);
    truth.frame_angles_deg.push_back(calib_deg[i]);
    auto ro = renderOptions(o.seed * 7919 + i);
    if (!o.points_only) {
      const auto frame = vision::renderTarget(s.camera, s.target, s.axis.camFromTarget(theta), ro);
      const std::string path = (dir / "calib" / (name + ".png")).string();
      if (auto st = writePng(path, frame.image); !st) return st;
    }
    if (progress) progress(++done, total, "calib/" + name + ".png");
  }

  std::vector<TruthRow> truth_rows;
  for (int i = 0; i < o.frames; ++i) {
    const std::string name = frameName('t', i, o.frames);
    const double theta = test_deg[i] * kDeg;
    std::vector<vision::Occluder> occluders;
    if (occluded[i]) {
      const Projection clear = projectAll(s, theta, {});
      occluders.push_back(vision::randomOccluder(clear.uv, o.occluder_size, o.seed * 104729 + i));
    }
    const Projection p = projectAll(s, theta, occluders);
    PointsFrame f{name, {}, {}, {}};
    for (int id = 0; id < s.target.numPoints(); ++id)
      if (p.visible[id])
        f.uv.push_back(p.uv[id] + o.point_noise_px * Eigen::Vector2d(gauss(rng), gauss(rng)));
    for (int k = 0; k < o.spurious_points; ++k)
      f.uv.emplace_back(unit(rng) * (s.camera.width - 1), unit(rng) * (s.camera.height - 1));
    std::shuffle(f.uv.begin(), f.uv.end(), rng);
    f.ids.assign(f.uv.size(), -1);
    if (!f.uv.empty()) test_points.push_back(std::move(f));
    truth_rows.push_back({name, test_deg[i], occluded[i]});
    auto ro = renderOptions(o.seed * 15485863 + i);
    ro.occluders = occluders;
    if (!o.points_only) {
      const auto frame = vision::renderTarget(s.camera, s.target, s.axis.camFromTarget(theta), ro);
      const std::string path = (dir / "test" / (name + ".png")).string();
      if (auto st = writePng(path, frame.image); !st) return st;
    }
    if (progress) progress(++done, total, "test/" + name + ".png");
  }

  if (auto st = writeTargetFile((dir / "target.yaml").string(), s.target); !st) return st;
  if (auto st = writeCalibrationFile((dir / "truth_axis.yaml").string(), truth); !st) return st;
  if (auto st = writeFileAtomically((dir / "truth.csv").string(), truthCsvText(truth_rows)); !st)
    return st;
  if (auto st = writePointsCsv((dir / "calib_points.csv").string(), calib_points); !st) return st;
  if (!test_points.empty())
    if (auto st = writePointsCsv((dir / "test_points.csv").string(), test_points); !st) return st;
  return okStatus();
}

}  // namespace gonio::cli
