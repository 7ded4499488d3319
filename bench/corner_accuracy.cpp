// Corner accuracy and speed on rendered images: gonio's detectors against OpenCV's
// findChessboardCornersSB and findChessboardCorners + cornerSubPix, on the same
// images, against the renderer's exact projections. Prints markdown tables.
//
//   corner_accuracy [frames_per_scenario]     (default 12)
//   corner_accuracy --oblique [frames_per_tilt] (default 16): the bias of each detector on
//     strongly foreshortened boards (board normal 0-80 deg from the line of sight), along
//     and across the foreshortened direction (issue 6, finding 7).
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "gonio/base/clock.h"
#include "gonio/vision/corner_detect.h"
#include "gonio/vision/render.h"

using namespace gonio::vision;

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct Scenario {
  std::string name;
  bool distorted = false;
  double spacing_px = 30;  // square size in the image near the board centre
  double tilt_deg = 0;     // out-of-plane tilt (random axis in the board plane)
  double blur = 1.0, noise = 2.0;
  double occluded = 0;   // fraction of the board hidden
  double shift_out = 0;  // fraction of the board pushed out of the image
};

CameraIntrinsics camera(bool distorted, int w = 640, int h = 480) {
  CameraIntrinsics c;
  c.width = w;
  c.height = h;
  c.fx = c.fy = 800.0 * w / 640;
  c.cx = (w - 1) / 2.0 + 1.3;
  c.cy = (h - 1) / 2.0 - 0.8;
  if (distorted) c.dist = {-0.28, 0.10, 0.0012, -0.0008, -0.02};
  return c;
}

struct Frame {
  RenderedFrame r;
  Target target;
  double spacing_px;
};

Frame makeFrame(const Scenario& s, const CameraIntrinsics& cam, int i) {
  std::mt19937_64 rng(1000 + i * 7919 + std::hash<std::string>{}(s.name) % 1000);
  std::uniform_real_distribution<double> U(-1, 1);
  Frame f;
  f.target = Target{Target::Type::kCheckerboard, 9, 6, 20.0};
  f.spacing_px = s.spacing_px;
  const double Z = cam.fx * f.target.square_mm / s.spacing_px;
  const double ax = M_PI * U(rng);
  const Eigen::Vector3d tilt_axis(std::cos(ax), std::sin(ax), 0);
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(s.tilt_deg * M_PI / 180 * (0.85 + 0.15 * U(rng)), tilt_axis) *
       Eigen::AngleAxisd(0.3 * U(rng), Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  const Eigen::Vector3d centre(4 * 20.0, 2.5 * 20.0, 0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  const double half_w = 4.5 * s.spacing_px / cam.fx * Z;  // board half width, mm at Z
  Eigen::Vector3d at(0.15 * Z * U(rng) * 320 / cam.fx, 0.1 * Z * U(rng) * 240 / cam.fx, Z);
  if (s.shift_out > 0) at.x() = Z * (cam.width / 2.0) / cam.fx + half_w * (1 - 2 * s.shift_out);
  T.translation() = at - R * centre;
  RenderOptions o;
  o.blur_sigma_px = s.blur;
  o.noise_sigma_grey = s.noise;
  o.seed = 77 + i;
  if (s.occluded > 0) {
    std::vector<Eigen::Vector2d> uv;
    for (int id = 0; id < f.target.numPoints(); ++id)
      uv.push_back(project(cam, T * f.target.point(id)));
    o.occluders.push_back(randomOccluder(uv, s.occluded, 99 + i));
  }
  f.r = renderTarget(cam, f.target, T, o);
  return f;
}

struct Stats {
  long visible = 0, matched = 0, spurious = 0, frames = 0, failed_frames = 0;
  double ss = 0, max_err = 0, ms = 0;
  std::vector<double> errs;
  void add(const Frame& f, const std::vector<Eigen::Vector2d>& det, double t_ms) {
    ++frames;
    ms += t_ms;
    if (det.empty()) ++failed_frames;
    const double tol = 1.0;  // a detection within 1 px of a truth point is a match
    std::vector<bool> used(det.size(), false);
    for (size_t id = 0; id < f.r.truth_uv.size(); ++id) {
      if (!f.r.visible[id]) continue;
      ++visible;
      int best = -1;
      double bd = tol;
      for (size_t k = 0; k < det.size(); ++k) {
        const double d = (det[k] - f.r.truth_uv[id]).norm();
        if (d < bd) {
          bd = d;
          best = static_cast<int>(k);
        }
      }
      if (best < 0) continue;
      used[best] = true;
      ++matched;
      ss += bd * bd;
      errs.push_back(bd);
      max_err = std::max(max_err, bd);
    }
    for (size_t k = 0; k < det.size(); ++k) {
      if (used[k]) continue;
      bool near_any = false;  // near an invisible truth point (2-px image margin): not spurious
      for (const auto& t : f.r.truth_uv) near_any |= (det[k] - t).norm() < 2.0;
      spurious += !near_any;
    }
  }
  std::string row(const std::string& scen, const std::string& det) const {
    char buf[512];
    std::vector<double> e = errs;
    std::sort(e.begin(), e.end());
    const double p95 = e.empty() ? 0 : e[std::min(e.size() - 1, size_t(0.95 * e.size()))];
    const long within015 = std::count_if(e.begin(), e.end(), [](double x) { return x <= 0.15; });
    std::snprintf(
        buf, sizeof buf, "| %s | %s | %.1f %% | %.1f %% | %.4f | %.3f | %.3f | %.2f | %.1f |",
        scen.c_str(), det.c_str(), visible ? 100.0 * matched / visible : 0.0,
        visible ? 100.0 * within015 / visible : 0.0, matched ? std::sqrt(ss / matched) : 0.0, p95,
        max_err, frames ? double(spurious) / frames : 0.0, frames ? ms / frames : 0.0);
    return buf;
  }
};

std::vector<Eigen::Vector2d> toEigen(const std::vector<cv::Point2f>& p) {
  std::vector<Eigen::Vector2d> o;
  for (const auto& q : p) o.emplace_back(q.x, q.y);
  return o;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Times one call and adds its detections (empty when it found nothing) to `stats`.
void timed(const Frame& f, Stats* stats, const std::function<std::vector<Eigen::Vector2d>()>& run) {
  const auto t0 = Clock::now();
  const std::vector<Eigen::Vector2d> uv = run();
  stats->add(f, uv, msSince(t0));
}

std::vector<Eigen::Vector2d> cornersUv(const std::vector<Corner>& c) {
  std::vector<Eigen::Vector2d> uv;
  for (const auto& k : c) uv.push_back(k.uv);
  return uv;
}

struct ScenarioStats {
  Stats ours, ours_default, labeled, sb, sb_acc, classic;
};

void measureFrame(const Scenario& s, const Frame& f, ScenarioStats* st) {
  CornerDetectorOptions o;  // told the smallest spacing to expect (Dong's d in pixels)
  o.min_spacing_px = std::min(10.0, 0.6 * s.spacing_px);
  timed(f, &st->ours, [&] { return cornersUv(detectCorners(f.r.image, o)); });
  timed(f, &st->ours_default, [&] { return cornersUv(detectCorners(f.r.image)); });
  if (s.occluded != 0 || s.shift_out != 0) return;  // the full-board detectors need the whole board
  timed(f, &st->labeled, [&] {
    const auto lb = detectBoardLabeled(f.r.image, f.target);
    return lb ? lb->uv : std::vector<Eigen::Vector2d>{};
  });
  const cv::Size pat(f.target.cols, f.target.rows);
  auto sb = [&](int flags) {
    std::vector<cv::Point2f> p;
    const bool ok = cv::findChessboardCornersSB(f.r.image, pat, p, flags);
    return ok ? toEigen(p) : std::vector<Eigen::Vector2d>{};
  };
  timed(f, &st->sb, [&] { return sb(cv::CALIB_CB_NORMALIZE_IMAGE); });
  timed(f, &st->sb_acc, [&] { return sb(cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY); });
  timed(f, &st->classic, [&] {
    std::vector<cv::Point2f> p;
    const bool ok = cv::findChessboardCorners(
        f.r.image, pat, p,
        cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
    if (!ok) return std::vector<Eigen::Vector2d>{};
    const int win = std::clamp(static_cast<int>(0.4 * s.spacing_px), 2, 5);
    cv::cornerSubPix(f.r.image, p, cv::Size(win, win), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 1e-3));
    return toEigen(p);
  });
}

void accuracyTables(int n) {
  const std::vector<Scenario> scenarios = {
      {"fronto 30 px, blur 0.7, noise 1", false, 30, 10, 0.7, 1.0},
      {"distorted, tilt 35, blur 1.0, noise 2", true, 28, 35, 1.0, 2.0},
      {"distorted, oblique 60, blur 1.0, noise 2", true, 30, 60, 1.0, 2.0},
      {"distorted, 12 px squares, blur 0.8, noise 2", true, 12, 25, 0.8, 2.0},
      {"distorted, tilt 40, blur 1.3, noise 3", true, 28, 40, 1.3, 3.0},
      {"distorted, blur 0.5, noise 1", true, 30, 20, 0.5, 1.0},
      {"40 % occluded, blur 1.0, noise 2", true, 28, 25, 1.0, 2.0, 0.4},
      {"half outside the image, blur 1.0, noise 2", true, 28, 25, 1.0, 2.0, 0, 0.45},
  };
  std::printf(
      "Rendered 640x480 frames, 9x6 inner corners, %d frames per scenario; lens k1 = -0.28 "
      "where distorted.\n\n",
      n);
  std::printf(
      "| scenario | detector | found (<1 px) | within 0.15 px | RMS px | p95 px | max px | "
      "spurious / frame | ms / frame |\n|---|---|---|---|---|---|---|---|---|\n");
  for (const Scenario& s : scenarios) {
    const CameraIntrinsics cam = camera(s.distorted);
    ScenarioStats st;
    for (int i = 0; i < n; ++i) measureFrame(s, makeFrame(s, cam, i), &st);
    std::printf("%s\n", st.ours.row(s.name, "gonio detectCorners").c_str());
    std::printf("%s\n",
                st.ours_default.row(s.name, "gonio detectCorners, default options").c_str());
    if (st.labeled.frames) {
      std::printf("%s\n", st.labeled.row(s.name, "gonio detectBoardLabeled").c_str());
      std::printf("%s\n", st.sb.row(s.name, "OpenCV SB").c_str());
      std::printf("%s\n", st.sb_acc.row(s.name, "OpenCV SB + ACCURACY").c_str());
      std::printf("%s\n", st.classic.row(s.name, "OpenCV classic + cornerSubPix").c_str());
    }
    std::fflush(stdout);
  }
}

// Median wall and thread-CPU time of `reps` calls, ms.
std::pair<double, double> timeIt(int reps, const std::function<void()>& f) {
  std::vector<double> wall, cpu;
  for (int i = 0; i < reps; ++i) {
    // Thread CPU time too: on a loaded 2-core machine wall time also counts the other
    // processes' slices.
    const std::int64_t c0 = gonio::base::threadCpuNs();
    const auto t0 = Clock::now();
    f();
    wall.push_back(msSince(t0));
    cpu.push_back(static_cast<double>(gonio::base::threadCpuNs() - c0) * 1e-6);
  }
  return std::pair{median(wall), median(cpu)};
}

// Speed, one thread, median of repeated runs on one rendered frame per size.
void speedTable() {
  std::printf(
      "\n| operation | image | median wall ms | median thread CPU ms |\n|---|---|---|---|\n");
  for (int scale : {1, 2}) {
    const CameraIntrinsics cam = camera(true, 640 * scale, 480 * scale);
    Scenario s{"speed", true, 28.0 * scale, 30, 1.0, 2.0};
    Frame f;
    int i = 0;
    const auto tr = timeIt(5, [&] { f = makeFrame(s, cam, i++); });
    const auto td = timeIt(30, [&] { detectCorners(f.r.image); });
    std::vector<Eigen::Vector2d> pred;
    for (const auto& p : f.r.truth_uv) pred.push_back(p + Eigen::Vector2d(0.7, -0.5));
    const auto tf = timeIt(30, [&] {
      std::vector<bool> ok;
      refineCorners(f.r.image, pred, 3.0, &ok);
    });
    const std::string size = std::to_string(cam.width) + "x" + std::to_string(cam.height);
    std::printf("| renderTarget (supersample 4, distorted) | %s | %.1f | %.1f |\n", size.c_str(),
                tr.first, tr.second);
    std::printf("| detectCorners (rendered board) | %s | %.2f | %.2f |\n", size.c_str(), td.first,
                td.second);
    std::printf("| refineCorners (54 points, radius 3 px) | %s | %.2f | %.2f |\n", size.c_str(),
                tf.first, tf.second);
  }
}

const char* const kPhotos[] = {"01", "02", "03", "04", "05", "06", "07",
                               "08", "09", "11", "12", "13", "14"};
// The photographs travel with the source tree; a missing one is an error, not a skipped row.
cv::Mat photo(const char* n) {
  const std::string path =
      std::string(GONIO_SOURCE_DIR) + "/tests/data/opencv-left/left" + n + ".jpg";
  cv::Mat g = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (g.empty()) {
    std::fprintf(stderr, "corner_accuracy: cannot read the photograph %s\n", path.c_str());
    std::exit(1);
  }
  return g;
}

// Real photos: cluttered lab scenes (OpenCV's left01..14), where most of the time goes
// into rejecting X-like clutter.
void photoSpeedRow() {
  std::vector<double> rw, rc;
  for (const char* n : kPhotos) {
    const cv::Mat g = photo(n);
    if (g.empty()) continue;
    const auto t = timeIt(10, [&] { detectCorners(g); });
    rw.push_back(t.first);
    rc.push_back(t.second);
  }
  if (!rw.empty())
    std::printf("| detectCorners (opencv-left photos, median over %zu) | 640x480 | %.2f | %.2f |\n",
                rw.size(), median(rw), median(rc));
}

// Unlabeled detection on the photos: SB's corners (one set per photo where SB and
// detectBoardLabeled both found the board, in kPhotos order) stand in for the truth.
void photoUnlabeledTable(const std::vector<std::vector<cv::Point2f>>& v_sb) {
  std::printf(
      "\nopencv-left photos: detectCorners against SB's corners (1.5 px)\n\n"
      "| min_spacing_px | board corners found | spurious per photo |\n|---|---|---|\n");
  for (double ms : {6.0, 10.0, 20.0}) {
    long found = 0, spur = 0, total = 0;
    int k = 0;
    for (const char* n : kPhotos) {
      const cv::Mat g = photo(n);
      if (g.empty() || k >= static_cast<int>(v_sb.size())) continue;
      CornerDetectorOptions o;
      o.min_spacing_px = ms;
      const std::vector<Corner> c = detectCorners(g, o);
      const auto& sb = v_sb[k++];
      total += sb.size();
      for (const Corner& q : c) {
        bool on_board = false;
        for (const auto& p : sb) on_board |= std::hypot(p.x - q.uv.x(), p.y - q.uv.y()) < 1.5;
        found += on_board;
        spur += !on_board;
      }
    }
    std::printf("| %.0f | %ld / %ld | %.1f |\n", ms, found, total, double(spur) / k);
  }
}

// Real photos, no ground truth: the reprojection RMS of cv::calibrateCamera over all
// 13 views with each detector's corners (same views, same model) ranks them.
void photoTables() {
  const Target t{Target::Type::kCheckerboard, 9, 6, 25.0};
  std::vector<cv::Point3f> obj;
  for (int id = 0; id < t.numPoints(); ++id)
    obj.emplace_back(t.point(id).x(), t.point(id).y(), 0.f);
  std::vector<std::vector<cv::Point2f>> v_sb, v_csp, v_ours;
  cv::Size size;
  for (const char* n : kPhotos) {
    const cv::Mat g = photo(n);
    if (g.empty()) continue;
    size = g.size();
    std::vector<cv::Point2f> sb;
    if (!cv::findChessboardCornersSB(g, {t.cols, t.rows}, sb, cv::CALIB_CB_NORMALIZE_IMAGE))
      continue;
    const auto b = detectBoardLabeled(g, t);
    if (!b) continue;
    std::vector<cv::Point2f> csp = sb, ours;
    cv::cornerSubPix(g, csp, {5, 5}, {-1, -1},
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
    for (const auto& p : b->uv) ours.emplace_back(p.x(), p.y());
    v_sb.push_back(sb);
    v_csp.push_back(csp);
    v_ours.push_back(ours);
  }
  if (v_sb.empty()) return;
  photoUnlabeledTable(v_sb);
  std::printf(
      "\nopencv-left photos (%zu views, 9x6): cv::calibrateCamera reprojection RMS "
      "with each detector's corners\n\n| corners | RMS px |\n|---|---|\n",
      v_sb.size());
  const std::vector<std::vector<cv::Point3f>> objs(v_sb.size(), obj);
  for (auto [name, views] :
       {std::pair{"OpenCV SB", &v_sb}, std::pair{"OpenCV SB + cornerSubPix 11x11 window", &v_csp},
        std::pair{"gonio detectBoardLabeled", &v_ours}}) {
    cv::Mat K, dist;
    std::vector<cv::Mat> rv, tv;
    std::printf("| %s | %.4f |\n", name, cv::calibrateCamera(objs, *views, size, K, dist, rv, tv));
  }
}

}  // namespace

int obliqueMain(int frames);  // below

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "--oblique")
    return obliqueMain(argc > 2 ? std::max(1, std::atoi(argv[2])) : 16);
  const int n = argc > 1 ? std::max(1, std::atoi(argv[1])) : 12;
  cv::setNumThreads(1);  // one core: the measure thread's budget
  accuracyTables(n);
  speedTable();
  photoSpeedRow();
  photoTables();
  return 0;
}

// ---------------------------------------------------------------------------
// Bias on strongly foreshortened boards (issue 6, finding 7: the side view).
// The side view's camera (1024x768, f = 1280 px) and board (8 x 6, 30 mm) at 650 mm:
// ~59 px squares face on, ~10 px across the foreshortened direction at 80 deg. Each
// corner's error is split along the foreshortened direction (the image direction of
// the board's compressed axis there, pointing away from the camera, i.e. towards the
// smaller squares) and across it. The mean over many corners and frames is the bias:
// noise averages out, a detector bias does not.
namespace {

// The along error is also fitted as m + k s, s = the corner's distance from the board's
// centre towards the far side (px): k scales the apparent foreshortening, the part of a
// bias that becomes an angle error (cos theta' = (1 + k) cos theta; a common shift m is
// absorbed by the pose).
struct BiasStats {
  long n = 0, missed = 0;
  double sa = 0, saa = 0, sc = 0, scc = 0, s1 = 0, s2 = 0, sas = 0;
  void add(double along, double across, double s) {
    ++n;
    sa += along, saa += along * along, sc += across, scc += across * across;
    s1 += s, s2 += s * s, sas += along * s;
  }
  std::string cells() const {
    if (n < 2) return "0 | - | - | - | - | -";
    const double k = (sas - s1 * sa / n) / (s2 - s1 * s1 / n);
    char b[200];
    std::snprintf(b, sizeof b, "%ld | %+.4f | %.4f | %+.4f | %.4f | %+.1f", n, sa / n,
                  std::sqrt(saa / n), sc / n, std::sqrt(scc / n), k * 1e6);
    return b;
  }
};

struct ObliqueFrame {
  RenderedFrame r;
  std::vector<Eigen::Vector2d> along;  // unit, per target point
  double min_spacing = 1e9;            // smallest grid spacing in the image
};

ObliqueFrame makeObliqueFrame(const CameraIntrinsics& cam, const Target& t, double tilt_deg,
                              double blur, double noise, int i) {
  std::mt19937_64 rng(4242 + 7919 * i + static_cast<int>(tilt_deg * 10));
  std::uniform_real_distribution<double> U(-1, 1);
  const double roll = M_PI * U(rng), sign = i % 2 ? 1 : -1;
  const Eigen::AngleAxisd tilt(sign * tilt_deg * M_PI / 180, Eigen::Vector3d::UnitX());
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()) * tilt).toRotationMatrix();
  const Eigen::Vector3d centre(3.5 * t.square_mm, 2.5 * t.square_mm, 0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(40 * U(rng), 30 * U(rng), 650 + 30 * U(rng)) - R * centre;
  RenderOptions o;
  o.blur_sigma_px = blur;
  o.noise_sigma_grey = noise;
  o.seed = 500 + i;
  ObliqueFrame f;
  f.r = renderTarget(cam, t, T, o);
  for (int id = 0; id < t.numPoints(); ++id) {
    const int c = id % t.cols, r = id / t.cols;
    const int r0 = std::max(0, r - 1), r1 = std::min(t.rows - 1, r + 1);
    const Eigen::Vector3d x0 = T * t.point(r0 * t.cols + c), x1 = T * t.point(r1 * t.cols + c);
    const auto& uv = f.r.truth_uv;
    Eigen::Vector2d a = (uv[r1 * t.cols + c] - uv[r0 * t.cols + c]).normalized();
    if (x1.z() < x0.z()) a = -a;  // towards the far side
    f.along.push_back(a);
    if (r + 1 < t.rows) f.min_spacing = std::min(f.min_spacing, (uv[id + t.cols] - uv[id]).norm());
    if (c + 1 < t.cols) f.min_spacing = std::min(f.min_spacing, (uv[id + 1] - uv[id]).norm());
  }
  return f;
}

// Matches each visible truth point to the nearest detection within 1 px.
void addBias(const ObliqueFrame& f, const std::vector<Eigen::Vector2d>& det, BiasStats* s) {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& p : f.r.truth_uv) centre += p / f.r.truth_uv.size();
  for (size_t id = 0; id < f.r.truth_uv.size(); ++id) {
    if (!f.r.visible[id]) continue;
    double bd = 1.0;
    int best = -1;
    for (size_t k = 0; k < det.size(); ++k) {
      const double d = (det[k] - f.r.truth_uv[id]).norm();
      if (d < bd) bd = d, best = static_cast<int>(k);
    }
    if (best < 0) {
      ++s->missed;
      continue;
    }
    const Eigen::Vector2d e = det[best] - f.r.truth_uv[id];
    const Eigen::Vector2d a = f.along[id], c(-a.y(), a.x());
    s->add(e.dot(a), e.dot(c), (f.r.truth_uv[id] - centre).dot(a));
  }
}

std::vector<Eigen::Vector2d> cvToEigen(const std::vector<cv::Point2f>& p) {
  std::vector<Eigen::Vector2d> o;
  for (const auto& q : p) o.emplace_back(q.x, q.y);
  return o;
}

}  // namespace

int obliqueMain(int frames) {
  cv::setNumThreads(1);
  CameraIntrinsics cam;
  cam.width = 1024, cam.height = 768, cam.fx = cam.fy = 1280, cam.cx = 515.2, cam.cy = 388.7;
  const std::array<double, 5> mild = {-0.08, 0.02, 0, 0, 0};  // `gonio simulate --distortion mild`
  const Target t{Target::Type::kCheckerboard, 8, 6, 30.0};
  const char* names[] = {"gonio detectCorners (measure)", "gonio refineCorners (tracking)",
                         "gonio detectBoardLabeled (calibration)", "OpenCV SB + ACCURACY",
                         "OpenCV SB + cornerSubPix"};
  std::printf(
      "1024x768, f = 1280 px, 8 x 6 board of 30 mm at ~650 mm, %d frames per row; "
      "error = detected - true, px; along = the foreshortened direction (+ towards "
      "the far side), across = perpendicular to it; k: the fit along = m + k s, s = "
      "distance from the board centre towards the far side, px.\n\n",
      frames);
  std::printf(
      "| tilt deg | blur px | noise grey | distortion | smallest spacing px | detector | "
      "corners | mean along | RMS along | mean across | RMS across | scale k (1e-6) |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  struct Config {
    double blur, noise;
    bool distorted;
  };
  for (const Config& cfg :
       {Config{0.9, 2.0, false}, Config{0.9, 0.0, false}, Config{0.9, 2.0, true}})
    for (double tilt : {0.0, 30.0, 50.0, 60.0, 70.0, 75.0, 80.0}) {
      const double blur = cfg.blur, noise = cfg.noise;
      cam.dist = cfg.distorted ? mild : std::array<double, 5>{};
      BiasStats st[5];
      double spacing = 0;
      for (int i = 0; i < frames; ++i) {
        const ObliqueFrame f = makeObliqueFrame(cam, t, tilt, blur, noise, i);
        spacing += f.min_spacing / frames;
        std::vector<Eigen::Vector2d> uv;
        for (const Corner& c : detectCorners(f.r.image)) uv.push_back(c.uv);
        addBias(f, uv, &st[0]);
        std::vector<Eigen::Vector2d> pred;
        for (const auto& p : f.r.truth_uv) pred.push_back(p + Eigen::Vector2d(0.7, -0.5));
        std::vector<bool> ok;
        const auto ref = refineCorners(f.r.image, pred, 3.0, &ok);
        uv.clear();
        for (size_t k = 0; k < ref.size(); ++k)
          if (ok[k]) uv.push_back(ref[k]);
        addBias(f, uv, &st[1]);
        const auto lb = detectBoardLabeled(f.r.image, t);
        addBias(f, lb ? lb->uv : std::vector<Eigen::Vector2d>{}, &st[2]);
        std::vector<cv::Point2f> p;
        const bool found = cv::findChessboardCornersSB(
            f.r.image, {t.cols, t.rows}, p, cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY);
        addBias(f, found ? cvToEigen(p) : std::vector<Eigen::Vector2d>{}, &st[3]);
        if (found) {
          const int win = std::clamp(static_cast<int>(0.4 * f.min_spacing), 2, 5);
          const cv::TermCriteria stop(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 1e-3);
          cv::cornerSubPix(f.r.image, p, cv::Size(win, win), cv::Size(-1, -1), stop);
        }
        addBias(f, found ? cvToEigen(p) : std::vector<Eigen::Vector2d>{}, &st[4]);
      }
      for (int d = 0; d < 5; ++d)
        std::printf("| %.0f | %.1f | %.0f | %s | %.1f | %s | %s |\n", tilt, blur, noise,
                    cfg.distorted ? "mild" : "none", spacing, names[d], st[d].cells().c_str());
      std::fflush(stdout);
    }
  return 0;
}
