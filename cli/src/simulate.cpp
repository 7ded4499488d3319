#include "gonio/cli/simulate.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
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

// Folder stage: a folder that already holds frames is refused unless
// --overwrite (then they are removed), and the folder and its subfolders made.
Status prepareFolder(const SimulateOptions& o, const fs::path& dir) {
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
  return okStatus();
}

// The scene's random draws, in the order the seed fixes them.
struct Draws {
  std::mt19937_64 rng;
  std::uniform_real_distribution<double> unit{0.0, 1.0};
  std::normal_distribution<double> gauss{0.0, 1.0};
  explicit Draws(unsigned long long seed) : rng(seed) {}
  double uniform() { return unit(rng); }
  Eigen::Vector2d noise2() { return Eigen::Vector2d(gauss(rng), gauss(rng)); }
};

// Angle stage: the calibration angles (the reference at 0, the others
// stratified over the calibration range), the test angles and which test
// frames are occluded.
struct Angles {
  std::vector<double> calib_deg, test_deg;
  std::vector<bool> occluded;
};

Angles drawAngles(const SimulateOptions& o, const ScenePreset& s, Draws& d) {
  double cmin = s.calib_min_deg, cmax = s.calib_max_deg;
  double tmin = s.test_min_deg, tmax = s.test_max_deg;
  if (o.range_min_deg) {
    cmin = tmin = *o.range_min_deg;
    cmax = tmax = *o.range_max_deg;
  }
  Angles a;
  a.calib_deg = {0.0};
  const int m = o.calibration_frames;
  for (int i = 0; i < m - 1; ++i)
    a.calib_deg.push_back(cmin + (i + d.uniform()) * (cmax - cmin) / (m - 1));
  for (int i = 0; i < o.frames; ++i)
    a.test_deg.push_back(wrapDeg(tmin + d.uniform() * (tmax - tmin)));
  std::vector<int> order(o.frames);
  for (int i = 0; i < o.frames; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), d.rng);
  a.occluded.assign(o.frames, false);
  const int n_occ = static_cast<int>(std::lround(o.occluded_fraction * o.frames));
  for (int i = 0; i < n_occ; ++i) a.occluded[order[i]] = true;
  return a;
}

vision::RenderOptions renderOptions(const SimulateOptions& o, Draws& d, std::uint64_t seed) {
  vision::RenderOptions r;
  r.blur_sigma_px = o.blur_px;
  r.noise_sigma_grey = o.noise_grey;
  r.exposure = 1.0 + o.exposure_jitter * (2 * d.uniform() - 1);
  r.seed = seed;
  return r;
}

// The true model in the axis file format (truth_axis.yaml).
CalibrationFile truthFile(const SimulateOptions& o, const ScenePreset& s) {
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
  return truth;
}

Status renderFrame(const SimulateOptions& o, const ScenePreset& s, double theta,
                   const vision::RenderOptions& ro, const fs::path& path) {
  if (o.points_only) return okStatus();
  const auto frame = vision::renderTarget(s.camera, s.target, s.axis.camFromTarget(theta), ro);
  return writePng(path.string(), frame.image);
}

// What the stages write besides the images.
struct SceneFiles {
  CalibrationFile truth;
  std::vector<PointsFrame> calib_points, test_points;
  std::vector<TruthRow> truth_rows;
};

// Calibration stage: unoccluded frames with their labeled points.
Status writeCalibrationFrames(const SimulateOptions& o, const ScenePreset& s, const Angles& a,
                              const fs::path& dir, Draws& d, SceneFiles* files,
                              const std::function<void(const std::string&)>& done) {
  const int m = o.calibration_frames;
  for (int i = 0; i < m; ++i) {
    const std::string name = frameName('c', i, m);
    const double theta = a.calib_deg[i] * kDeg;
    const Projection p = projectAll(s, theta, {});
    PointsFrame f{name, {}, {}, {}};
    for (int id = 0; id < s.target.numPoints(); ++id)
      if (p.visible[id]) {
        f.uv.push_back(p.uv[id] + o.point_noise_px * d.noise2());
        f.ids.push_back(id);
      }
    files->calib_points.push_back(std::move(f));
    files->truth.provenance.frames.push_back(name);
    files->truth.frame_angles_deg.push_back(a.calib_deg[i]);
    const auto ro = renderOptions(o, d, o.seed * 7919 + i);
    if (auto st = renderFrame(o, s, theta, ro, dir / "calib" / (name + ".png")); !st) return st;
    done("calib/" + name + ".png");
  }
  return okStatus();
}

// Test stage: frames (some occluded) with their unlabeled, shuffled points
// and spurious ones.
Status writeTestFrames(const SimulateOptions& o, const ScenePreset& s, const Angles& a,
                       const fs::path& dir, Draws& d, SceneFiles* files,
                       const std::function<void(const std::string&)>& done) {
  for (int i = 0; i < o.frames; ++i) {
    const std::string name = frameName('t', i, o.frames);
    const double theta = a.test_deg[i] * kDeg;
    std::vector<vision::Occluder> occluders;
    if (a.occluded[i]) {
      const Projection clear = projectAll(s, theta, {});
      occluders.push_back(vision::randomOccluder(clear.uv, o.occluder_size, o.seed * 104729 + i));
    }
    const Projection p = projectAll(s, theta, occluders);
    PointsFrame f{name, {}, {}, {}};
    for (int id = 0; id < s.target.numPoints(); ++id)
      if (p.visible[id]) f.uv.push_back(p.uv[id] + o.point_noise_px * d.noise2());
    // (One expression, as before the stages, so the draws keep their order.)
    for (int k = 0; k < o.spurious_points; ++k)
      f.uv.emplace_back(d.uniform() * (s.camera.width - 1), d.uniform() * (s.camera.height - 1));
    std::shuffle(f.uv.begin(), f.uv.end(), d.rng);
    f.ids.assign(f.uv.size(), -1);
    if (!f.uv.empty()) files->test_points.push_back(std::move(f));
    files->truth_rows.push_back({name, a.test_deg[i], a.occluded[i]});
    auto ro = renderOptions(o, d, o.seed * 15485863 + i);
    ro.occluders = occluders;
    if (auto st = renderFrame(o, s, theta, ro, dir / "test" / (name + ".png")); !st) return st;
    done("test/" + name + ".png");
  }
  return okStatus();
}

Status writeSceneFiles(const fs::path& dir, const ScenePreset& s, const SceneFiles& f) {
  if (auto st = writeTargetFile((dir / "target.yaml").string(), s.target); !st) return st;
  if (auto st = writeCalibrationFile((dir / "truth_axis.yaml").string(), f.truth); !st) return st;
  if (auto st = writeFileAtomically((dir / "truth.csv").string(), truthCsvText(f.truth_rows)); !st)
    return st;
  if (auto st = writePointsCsv((dir / "calib_points.csv").string(), f.calib_points); !st) return st;
  if (!f.test_points.empty())
    if (auto st = writePointsCsv((dir / "test_points.csv").string(), f.test_points); !st) return st;
  return okStatus();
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
  if (auto st = prepareFolder(o, dir); !st) return st;

  Draws draws(o.seed);
  const Angles angles = drawAngles(o, s, draws);
  const int total = o.calibration_frames + o.frames;
  int done = 0;
  auto frameDone = [&](const std::string& item) {
    if (progress) progress(++done, total, item);
  };
  SceneFiles files;
  files.truth = truthFile(o, s);
  if (auto st = writeCalibrationFrames(o, s, angles, dir, draws, &files, frameDone); !st) return st;
  if (auto st = writeTestFrames(o, s, angles, dir, draws, &files, frameDone); !st) return st;
  return writeSceneFiles(dir, s, files);
}

}  // namespace gonio::cli
