// Rendering for the adversarial scenes of issue 6 (bench/adversarial.cpp): what a test frame
// shows (FrameSpec), the rigs the calibration views come from, and the writers of the scene
// folders described there.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "gonio/base/units.h"
#include "gonio/cli/scenes.h"
#include "gonio/io/target_file.h"
#include "gonio/vision/render.h"

namespace gonio::bench {

namespace fs = std::filesystem;
using gonio::base::kDeg;
using gonio::cli::ScenePreset;
using gonio::vision::CameraIntrinsics;
using gonio::vision::Target;

// Statuses a frame may get (issue 6 names; `no_target` = no board in the frame).
inline const char* const kRefusedAny =
    "too_few_points|ambiguous|residual|uncertain|ineligible|inconsistent|no_target|"
    "calibration_mismatch";
inline const char* const kOkOrRefused =
    "ok|too_few_points|ambiguous|residual|uncertain|ineligible|inconsistent|no_target|"
    "calibration_mismatch";

struct Options {
  std::string out;
  int width = 640, height = 480;
  int frames = 30;        // test frames per scene
  int calib_frames = 12;  // calibration views, reference included
  int seeds = 20;         // edge-on calibrations
  double blur_px = 0.7, noise_grey = 1.0;
  std::vector<std::string> scenes;  // empty = all
};

// A highlight that moves with the board: centred on a board point, Gaussian, saturating.
struct Specular {
  Eigen::Vector3d point_t;
  double sigma_px = 10, peak_grey = 600;
};

// What one test frame shows.
struct FrameSpec {
  double angle_deg = 0;
  bool has_truth = true;
  bool fault = false;
  std::string expect = "ok";
  CameraIntrinsics camera;  // the camera that takes the frame (moved cameras differ)
  Target target;            // the board on the rig (another board differs)
  double roll_deg = 0;      // camera rolled about its optical axis
  double arc_deg = 0;       // motion blur: the board sweeps this arc during the exposure
  double exposure = 1;
  bool mirrored = false;
  std::optional<Eigen::Isometry3d> second_board;  // a static second board, drawn in front
  std::optional<Specular> specular;
  std::vector<gonio::vision::Occluder> occluders;
};

struct Scene {
  std::string name, kind, calib, description;
  int fault_frame = -1;
  std::map<std::string, std::string> extra;  // more scene.txt keys
  std::vector<FrameSpec> frames;
};

// A rig: the placement the calibration views come from.
struct Rig {
  std::string name;
  ScenePreset preset;
  std::vector<double> calib_deg;
  std::uint64_t seed = 1;
};

inline std::string frameName(char prefix, int i, int digits) {
  std::string n = std::to_string(i);
  return std::string(1, prefix) + std::string(std::max(0, digits - int(n.size())), '0') + n;
}

inline Eigen::Isometry3d camPose(const ScenePreset& s, double angle_deg, double roll_deg) {
  // Rolling the camera by +r about its z axis turns what it sees by -r.
  const Eigen::Isometry3d roll(Eigen::AngleAxisd(-roll_deg * kDeg, Eigen::Vector3d::UnitZ()));
  return roll * s.axis.camFromTarget(angle_deg * kDeg);
}

inline std::vector<Eigen::Vector2d> projectCorners(const CameraIntrinsics& cam, const Target& t,
                                                   const Eigen::Isometry3d& pose) {
  std::vector<Eigen::Vector2d> uv;
  for (int id = 0; id < t.numPoints(); ++id) {
    const Eigen::Vector3d X = pose * t.point(id);
    if (X.z() > 1e-6) uv.push_back(gonio::vision::project(cam, X));
  }
  return uv;
}

inline double visibleFraction(const CameraIntrinsics& cam, const Target& t,
                              const Eigen::Isometry3d& pose) {
  if (pose.linear().col(2).dot(pose.translation()) <= 0) return 0;  // seen from behind
  int n = 0;
  for (const auto& p : projectCorners(cam, t, pose))
    n += p.x() >= 3 && p.y() >= 3 && p.x() <= cam.width - 4 && p.y() <= cam.height - 4;
  return double(n) / t.numPoints();
}

inline cv::Rect2d bounds(const std::vector<Eigen::Vector2d>& uv) {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const auto& p : uv) {
    x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
  }
  return {x0, y0, x1 - x0, y1 - y0};
}

// The paper's outline (squares plus the one-square margin), edges subdivided so that the
// mask follows the lens distortion.
inline std::vector<cv::Point> paperOutline(const CameraIntrinsics& cam, const Target& t,
                                           const Eigen::Isometry3d& pose) {
  const double s = t.square_mm, x0 = -2 * s, y0 = -2 * s, x1 = (t.cols + 1) * s,
               y1 = (t.rows + 1) * s;
  const Eigen::Vector2d c[4] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  std::vector<cv::Point> out;
  for (int e = 0; e < 4; ++e)
    for (int k = 0; k < 16; ++k) {
      const Eigen::Vector2d p = c[e] + (c[(e + 1) % 4] - c[e]) * (k / 16.0);
      const Eigen::Vector3d X = pose * Eigen::Vector3d(p.x(), p.y(), 0);
      const Eigen::Vector2d uv = gonio::vision::project(cam, X);
      out.emplace_back(cvRound(uv.x() * 256), cvRound(uv.y() * 256));
    }
  return out;
}

// The scene's radiance before exposure, optical blur and noise (renderTarget with those
// off), as float grey levels. The wall texture is fixed per rig (seed), as a real wall is.
inline cv::Mat boardRadiance(const FrameSpec& f, const Target& t, const Eigen::Isometry3d& pose,
                             std::uint64_t wall_seed) {
  gonio::vision::RenderOptions ro;
  ro.blur_sigma_px = 0;
  ro.noise_sigma_grey = 0;
  ro.occluders = f.occluders;
  ro.seed = wall_seed;
  cv::Mat r;
  gonio::vision::renderTarget(f.camera, t, pose, ro).image.convertTo(r, CV_32F);
  return r;
}

// Motion blur along the arc: the mean of renders spread evenly over the swept arc.
inline cv::Mat sweptRadiance(const FrameSpec& f, const ScenePreset& s, std::uint64_t wall_seed) {
  const int k = f.arc_deg > 0 ? std::clamp(int(std::ceil(f.arc_deg / 0.05)) + 1, 2, 61) : 1;
  cv::Mat sum;
  for (int i = 0; i < k; ++i) {
    const double a = k == 1 ? f.angle_deg : f.angle_deg + f.arc_deg * (i / (k - 1.0) - 0.5);
    const cv::Mat r = boardRadiance(f, f.target, camPose(s, a, f.roll_deg), wall_seed);
    sum = sum.empty() ? r : sum + r;
  }
  return sum / k;
}

inline void addSecondBoard(const FrameSpec& f, std::uint64_t wall_seed, cv::Mat* radiance) {
  const cv::Mat other = boardRadiance(f, f.target, *f.second_board, wall_seed);
  const std::vector<cv::Point> outline = paperOutline(f.camera, f.target, *f.second_board);
  cv::Mat mask(radiance->size(), CV_8U, cv::Scalar(0));
  const cv::Point* polys[1] = {outline.data()};
  const int npts[1] = {int(outline.size())};
  cv::fillPoly(mask, polys, npts, 1, cv::Scalar(255), cv::LINE_AA, 8);
  cv::Mat m;
  mask.convertTo(m, CV_32F, 1.0 / 255);
  *radiance = radiance->mul(1.0 - m) + other.mul(m);
}

inline void addSpecular(const FrameSpec& f, const ScenePreset& s, cv::Mat* radiance) {
  const Eigen::Vector3d X = camPose(s, f.angle_deg, f.roll_deg) * f.specular->point_t;
  const Eigen::Vector2d c = gonio::vision::project(f.camera, X);
  const double k = -0.5 / (f.specular->sigma_px * f.specular->sigma_px);
  for (int y = 0; y < radiance->rows; ++y) {
    float* row = radiance->ptr<float>(y);
    for (int x = 0; x < radiance->cols; ++x) {
      const double d2 = (x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y());
      row[x] += float(f.specular->peak_grey * std::exp(k * d2));
    }
  }
}

// Exposure, optical blur, sensor noise, 8-bit quantisation (saturating), as renderTarget
// does them, then the mirror.
inline cv::Mat finish(cv::Mat radiance, const FrameSpec& f, const Options& o, std::uint64_t seed) {
  radiance *= f.exposure;
  if (o.blur_px > 0) cv::GaussianBlur(radiance, radiance, cv::Size(), o.blur_px, o.blur_px);
  if (o.noise_grey > 0) {
    cv::Mat noise(radiance.size(), CV_32F);
    cv::RNG(seed).fill(noise, cv::RNG::NORMAL, 0.0, o.noise_grey);
    radiance += noise;
  }
  cv::Mat image;
  radiance.convertTo(image, CV_8U);
  if (f.mirrored) cv::flip(image, image, 1);
  return image;
}

inline cv::Mat renderFrame(const FrameSpec& f, const Rig& rig, const Options& o,
                           std::uint64_t seed) {
  cv::Mat radiance = sweptRadiance(f, rig.preset, rig.seed);
  if (f.second_board) addSecondBoard(f, rig.seed, &radiance);
  if (f.specular) addSpecular(f, rig.preset, &radiance);
  return finish(radiance, f, o, seed);
}

inline void writeImage(const fs::path& path, const cv::Mat& image) {
  if (!cv::imwrite(path.string(), image))
    throw std::runtime_error(path.string() + ": cannot write");
}

inline fs::path freshFolder(const fs::path& dir) {
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

inline void writeRig(const Rig& rig, const Options& o) {
  const fs::path dir = fs::path(o.out) / ("_calib_" + rig.name);
  freshFolder(dir / "calib");
  FrameSpec f;
  f.camera = rig.preset.camera;
  f.target = rig.preset.target;
  for (size_t i = 0; i < rig.calib_deg.size(); ++i) {
    f.angle_deg = rig.calib_deg[i];
    writeImage(dir / "calib" / (frameName('c', int(i), 2) + ".png"),
               renderFrame(f, rig, o, rig.seed * 7919 + i));
  }
  if (auto st = gonio::io::writeTargetFile((dir / "target.yaml").string(), rig.preset.target); !st)
    throw std::runtime_error(st.error());
}

inline void writeScene(const Scene& sc, const Rig& rig, const Options& o) {
  const fs::path dir = fs::path(o.out) / sc.name;
  freshFolder(dir / "test");
  std::ostringstream truth;
  truth << "frame,angle_deg,has_truth,fault,expect\n";
  for (size_t i = 0; i < sc.frames.size(); ++i) {
    const FrameSpec& f = sc.frames[i];
    const std::string name = frameName('t', int(i), 3);
    writeImage(dir / "test" / (name + ".png"), renderFrame(f, rig, o, rig.seed * 15485863 + i));
    char angle[32];
    std::snprintf(angle, sizeof angle, "%.6f", std::remainder(f.angle_deg, 360.0));
    truth << name << ',' << angle << ',' << f.has_truth << ',' << f.fault << ',' << f.expect
          << '\n';
  }
  std::ofstream(dir / "truth.csv") << truth.str();
  std::ofstream meta(dir / "scene.txt");
  meta << "name=" << sc.name << "\nkind=" << sc.kind << "\ncalib=_calib_" << sc.calib
       << "\nfault_frame=" << sc.fault_frame << "\ndescription=" << sc.description << '\n';
  for (const auto& [k, v] : sc.extra) meta << k << '=' << v << '\n';
}

// ---- rigs ----

inline Rig makeRig(const std::string& name, const std::string& placement, const Options& o,
                   std::uint64_t seed, const std::string& distortion = "mild") {
  auto s =
      gonio::cli::makeScene(placement, gonio::cli::nominalTarget(), distortion, o.width, o.height);
  if (!s) throw std::runtime_error(s.error());
  Rig rig{name, s.value(), {0.0}, seed};
  // The reference at 0, the others stratified over the calibration range (jittered by seed).
  cv::RNG rng(seed * 2654435761u + 17);
  const int m = o.calib_frames;
  const double lo = rig.preset.calib_min_deg, hi = rig.preset.calib_max_deg;
  for (int i = 0; i < m - 1; ++i)
    rig.calib_deg.push_back(lo + (i + rng.uniform(0.0, 1.0)) * (hi - lo) / (m - 1));
  return rig;
}

// A back-and-forth sweep over [lo, hi], the way a surface is exercised on a rig.
inline std::vector<double> sweep(int n, double lo, double hi) {
  std::vector<double> a;
  for (int i = 0; i < n; ++i)
    a.push_back(lo + (hi - lo) * 0.5 * (1 - std::cos(2 * M_PI * (i + 0.5) / n)));
  return a;
}

inline std::vector<FrameSpec> cleanFrames(const Rig& rig, const std::vector<double>& angles) {
  std::vector<FrameSpec> out;
  for (double a : angles) {
    FrameSpec f;
    f.angle_deg = a;
    f.camera = rig.preset.camera;
    f.target = rig.preset.target;
    out.push_back(f);
  }
  return out;
}

inline double ramp(int i, int n, double a, double b) {
  return n < 2 ? a : a + (b - a) * i / (n - 1.0);
}
inline double geomRamp(int i, int n, double a, double b) {
  return n < 2 ? a : a * std::pow(b / a, i / (n - 1.0));
}

}  // namespace gonio::bench
