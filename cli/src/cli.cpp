// The `gonio` command line: argument parsing (CLI11) and the subcommands.
// Each subcommand reads and validates all its input, does the work, and only
// then writes its output file atomically; any error is one line on stderr.
#include "gonio/cli/cli.h"

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>

#include "gonio/base/units.h"
#include "gonio/cli/report.h"
#include "gonio/cli/simulate.h"
#include "gonio/io/calibration_file.h"
#include "gonio/io/csv_files.h"
#include "gonio/io/image_folder.h"
#include "gonio/io/target_file.h"
#include "gonio/vision/angle_estimator.h"
#include "gonio/vision/axis_calibration.h"
#include "gonio/vision/calibration_distance.h"
#include "gonio/vision/corner_detect.h"
#include "gonio/vision/frame_measurer.h"
#include "gonio/vision/intrinsic_calibration.h"

#ifndef GONIO_VERSION
#define GONIO_VERSION "unknown"
#endif

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary

namespace {

namespace fs = std::filesystem;
using gonio::base::kRadToDeg;

// stderr: progress (one line per item, or one \r-updated line on a tty),
// warnings and the error line.
class Console {
 public:
  explicit Console(bool quiet) : quiet_(quiet), tty_(::isatty(2) == 1) {}
  ~Console() { finish(); }
  void progress(const std::string& verb, int i, int n, const std::string& item) {
    if (quiet_) return;
    if (tty_) {
      std::fprintf(stderr, "\r%s %d/%d %s\033[K", verb.c_str(), i, n, item.c_str());
      open_ = true;
      if (i == n) finish();
    } else {
      std::fprintf(stderr, "%s %d/%d %s\n", verb.c_str(), i, n, item.c_str());
    }
  }
  // Informational lines (silenced by --quiet like progress).
  void info(const std::string& msg) {
    if (quiet_) return;
    finish();
    std::fprintf(stderr, "%s\n", msg.c_str());
  }
  void warn(const std::string& msg) {
    finish();
    std::fprintf(stderr, "gonio: warning: %s\n", msg.c_str());
  }
  void error(const std::string& msg) {
    finish();
    std::string line = msg;
    for (char& c : line)
      if (c == '\n' || c == '\r') c = ' ';
    std::fprintf(stderr, "gonio: error: %s\n", line.c_str());
  }
  void finish() {
    if (open_) std::fputc('\n', stderr);
    open_ = false;
  }

 private:
  bool quiet_;
  bool tty_;
  bool open_ = false;
};

// A failure with its exit code.
struct Failure {
  int code;
  std::string message;
};
Failure usage(std::string m) { return {kExitUsage, std::move(m)}; }
Failure input(std::string m) { return {kExitInput, std::move(m)}; }

// Frames come from a folder of images or from a points CSV, never both.
struct FrameSource {
  std::string images;
  std::string points;
  std::string name() const { return images.empty() ? points : images; }
};

std::optional<Failure> checkSource(const FrameSource& s) {
  if (s.images.empty() && s.points.empty()) return usage("give --images DIR or --points P.csv");
  if (!s.images.empty() && !s.points.empty())
    return usage("give either --images or --points, not both");
  return std::nullopt;
}

// The output's folder must exist before any long work starts.
std::optional<Failure> checkOutput(const std::string& out) {
  fs::path dir = fs::path(out).parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return input(out + ": cannot write: directory " + dir.string() + " does not exist");
  if (fs::is_directory(out, ec)) return input(out + ": cannot write: is a directory");
  return std::nullopt;
}

std::optional<Failure> parseSize(const std::string& s, int* w, int* h) {
  int a = 0, b = 0;
  char x = 0, extra = 0;
  if (std::sscanf(s.c_str(), "%d%c%d%c", &a, &x, &b, &extra) != 3 || (x != 'x' && x != 'X') ||
      a <= 0 || b <= 0)
    return usage("--image-size / --size: expected WIDTHxHEIGHT in pixels (e.g. 640x480), got '" +
                 s + "'");
  *w = a;
  *h = b;
  return std::nullopt;
}

std::optional<Failure> parseLoss(const std::string& name, double scale,
                                 vision::RobustLossOptions* loss) {
  const auto t = vision::parseRobustLossType(name);
  if (!t) return usage("--loss: unknown loss '" + name + "' (none, huber, cauchy, welsch)");
  if (!(scale > 0) || !std::isfinite(scale))
    return usage("--loss-scale: must be a positive number of pixels");
  loss->type = *t;
  loss->scale_px = scale;
  return std::nullopt;
}

// --- calibration input ----------------------------------------------------

struct LabeledInput {
  std::vector<vision::LabeledView> views;
  int width = 0, height = 0;  // images only
};

constexpr int kMinPointsPerView = 6;

// `reference`: the first frame (name order / file order) is the axis
// calibration's reference and must be usable.
Result<LabeledInput> loadLabeledViews(const vision::Target& target, const FrameSource& src,
                                      bool strict, bool reference, Console& console) {
  LabeledInput in;
  auto skip = [&](const std::string& what, bool first) -> std::optional<Error> {
    if (first && reference) return Error{what + " (the reference frame: the first in name order)"};
    if (strict) return Error{what + " (--strict)"};
    console.warn(what + "; skipped");
    return std::nullopt;
  };
  if (!src.images.empty()) {
    auto files = listImages(src.images);
    if (!files) return Error{files.error()};
    const int n = static_cast<int>(files->size());
    for (int i = 0; i < n; ++i) {
      const ImageFile& f = files->at(i);
      console.progress("calibrate: detecting", i + 1, n, fs::path(f.path).filename().string());
      auto img = loadGreyImage(f.path);
      if (!img) return Error{img.error()};
      if (in.width == 0) {
        in.width = img->cols;
        in.height = img->rows;
      } else if (img->cols != in.width || img->rows != in.height) {
        return Error{f.path + ": image is " + std::to_string(img->cols) + "x" +
                     std::to_string(img->rows) + ", the others " + std::to_string(in.width) + "x" +
                     std::to_string(in.height)};
      }
      std::string why;
      auto board = vision::detectBoardLabeled(img.value(), target, &why);
      if (!board) {
        if (auto e =
                skip(f.path + ": no board found" + (why.empty() ? "" : " (" + why + ")"), i == 0))
          return *e;
        continue;
      }
      in.views.push_back({f.frame, board->ids, board->uv});
    }
  } else {
    auto frames = readPointsCsv(src.points, &target);
    if (!frames) return Error{frames.error()};
    for (size_t i = 0; i < frames->size(); ++i) {
      const PointsFrame& f = frames->at(i);
      for (size_t k = 0; k < f.ids.size(); ++k)
        if (f.ids[k] < 0)
          return Error{src.points + ":" + std::to_string(f.lines[k]) +
                       ": id missing (calibration points must be labeled)"};
      if (static_cast<int>(f.uv.size()) < kMinPointsPerView) {
        if (auto e = skip(src.points + ": frame '" + f.name + "' has only " +
                              std::to_string(f.uv.size()) + " points (need " +
                              std::to_string(kMinPointsPerView) + ")",
                          i == 0))
          return *e;
        continue;
      }
      in.views.push_back({f.name, f.ids, f.uv});
    }
  }
  if (in.views.size() < 3)
    return Error{src.name() + ": only " + std::to_string(in.views.size()) +
                 " usable frame(s) with the board, need at least 3"};
  return in;
}

CalibrationProvenance provenanceFor(const std::string& source,
                                    const std::vector<vision::LabeledView>& views, double rms,
                                    const std::vector<double>& view_rms,
                                    const vision::RobustLossOptions& loss) {
  CalibrationProvenance p;
  p.calibration_time = isoTimeNowUtc();
  p.gonio_version = GONIO_VERSION;
  p.source = source;
  p.rms_px = rms;
  p.loss = loss;
  for (const auto& v : views) p.frames.push_back(v.name);
  if (view_rms.size() == views.size()) p.per_view_rms_px = view_rms;
  return p;
}

// --- subcommands ----------------------------------------------------------

// A calibration whose reprojection RMS is above this is refused, not written.
constexpr double kDefaultMaxCalibrationRmsPx = 1.0;

std::optional<Failure> checkRms(const std::string& source, double rms_px, double max_rms_px) {
  if (!(rms_px <= max_rms_px))
    return input(source + ": calibration failed: reprojection RMS " + std::to_string(rms_px) +
                 " px is above --max-rms-px " + std::to_string(max_rms_px) +
                 " (wrong target size, mislabeled points, or a degenerate sequence)");
  return std::nullopt;
}

struct IntrinsicsArgs {
  std::string target, out, loss = "huber", image_size;
  double loss_scale = 1.0, max_rms_px = kDefaultMaxCalibrationRmsPx;
  FrameSource src;
  bool strict = false, fix_k3 = false, fix_tangential = false;
};

std::optional<Failure> cmdIntrinsics(const IntrinsicsArgs& a, Console& console) {
  if (auto f = checkSource(a.src)) return f;
  vision::IntrinsicCalibrationOptions opts;
  if (auto f = parseLoss(a.loss, a.loss_scale, &opts.loss)) return f;
  opts.fix_k3 = a.fix_k3;
  opts.fix_tangential = a.fix_tangential;
  int w = 0, h = 0;
  if (!a.image_size.empty()) {
    if (auto f = parseSize(a.image_size, &w, &h)) return f;
  } else if (!a.src.points.empty()) {
    return usage("--image-size WxH is needed with --points (the points file has no image size)");
  }
  if (auto f = checkOutput(a.out)) return f;
  auto target = readTargetFile(a.target);
  if (!target) return input(target.error());
  auto in = loadLabeledViews(target.value(), a.src, a.strict, false, console);
  if (!in) return input(in.error());
  if (in->width > 0) {
    if (w > 0 && (w != in->width || h != in->height))
      return input(a.src.images + ": images are " + std::to_string(in->width) + "x" +
                   std::to_string(in->height) + ", --image-size says " + a.image_size);
    w = in->width;
    h = in->height;
  }
  console.info("calibrate: bundle adjustment over " + std::to_string(in->views.size()) + " views");
  const auto res = vision::calibrateIntrinsics(target.value(), in->views, w, h, opts);
  if (!res.ok) return input(a.src.name() + ": intrinsic calibration failed: " + res.error);
  for (const auto& wmsg : res.warnings) console.warn(wmsg);
  if (auto f = checkRms(a.src.name(), res.rms_px, a.max_rms_px)) return f;
  CalibrationFile file;
  file.camera = res.camera;
  file.target = target.value();
  file.has_target = true;
  file.provenance = provenanceFor(a.src.name(), in->views, res.rms_px, res.view_rms_px, opts.loss);
  file.provenance.intrinsics_stddev = res.stddev;
  file.provenance.intrinsics_source = a.src.images.empty() ? "points" : "images";
  file.provenance.warnings = res.warnings;
  if (auto st = writeCalibrationFile(a.out, file); !st) return input(st.error());
  std::printf(
      "%s: %zu frames, rms %.4f px, fx %.3f fy %.3f cx %.3f cy %.3f, k1 %.5f k2 %.5f "
      "p1 %.6f p2 %.6f k3 %.5f, %zu observations down-weighted\n",
      a.out.c_str(), in->views.size(), res.rms_px, res.camera.fx, res.camera.fy, res.camera.cx,
      res.camera.cy, res.camera.dist[0], res.camera.dist[1], res.camera.dist[2], res.camera.dist[3],
      res.camera.dist[4], res.downweighted.size());
  return std::nullopt;
}

struct AxisArgs {
  std::string target, intrinsics, out, loss = "huber", image_size, direction = "auto";
  double loss_scale = 1.0, max_rms_px = kDefaultMaxCalibrationRmsPx;
  FrameSource src;
  bool strict = false, refine_intrinsics = false, fix_tangential = false, estimate_k3 = false;
};

// Given intrinsics that fit the axis views clearly worse than the same
// intrinsics refined on them (where the sequence determines them) are off
// where these views are, e.g. k3 extrapolated beyond the intrinsics' own
// views; the angles then carry a scale error (bench/README.md, side view).
void warnIfGivenIntrinsicsMisfit(const vision::Target& target, const LabeledInput& in, int w, int h,
                                 const vision::AxisCalibrationOptions& opts,
                                 vision::AxisCalibrationResult* res) {
  if (!opts.intrinsics || opts.refine_intrinsics) return;
  vision::AxisCalibrationOptions refined = opts;
  refined.refine_intrinsics = true;
  const auto probe = vision::calibrateAxis(target, in.views, w, h, refined);
  if (!probe.ok || !(res->rms_px > 1.3 * probe.rms_px && res->rms_px - probe.rms_px > 0.005))
    return;
  char msg[400];
  std::snprintf(msg, sizeof msg,
                "the given intrinsics fit these views at %.4f px RMS, refined on them at %.4f px: "
                "they are off where the board is in these views, and the angles will carry a scale "
                "error; use --refine-intrinsics, or calibrate intrinsics from views that cover the "
                "image where the board turns",
                res->rms_px, probe.rms_px);
  res->warnings.push_back(msg);
}

std::optional<Failure> cmdAxis(const AxisArgs& a, Console& console) {
  if (auto f = checkSource(a.src)) return f;
  vision::AxisCalibrationOptions opts;
  if (auto f = parseLoss(a.loss, a.loss_scale, &opts.loss)) return f;
  if (a.refine_intrinsics && a.intrinsics.empty())
    return usage(
        "--refine-intrinsics needs --intrinsics INTR.yaml (without it the intrinsics are "
        "estimated from the sequence anyway)");
  opts.refine_intrinsics = a.refine_intrinsics;
  opts.fix_tangential = a.fix_tangential;
  opts.fix_k3 = !a.estimate_k3;
  opts.reverse_direction = a.direction == "reverse";
  int w = 0, h = 0;
  if (!a.image_size.empty())
    if (auto f = parseSize(a.image_size, &w, &h)) return f;
  if (!a.src.points.empty() && a.intrinsics.empty() && a.image_size.empty())
    return usage("--image-size WxH (or --intrinsics) is needed with --points");
  if (auto f = checkOutput(a.out)) return f;
  auto target = readTargetFile(a.target);
  if (!target) return input(target.error());
  if (!a.intrinsics.empty()) {
    auto intr = readCalibrationFile(a.intrinsics);
    if (!intr) return input(intr.error());
    if (w > 0 && (w != intr->camera.width || h != intr->camera.height))
      return input(a.intrinsics + ": calibration is for " + std::to_string(intr->camera.width) +
                   "x" + std::to_string(intr->camera.height) + ", --image-size says " +
                   a.image_size);
    opts.intrinsics = intr->camera;
    w = intr->camera.width;
    h = intr->camera.height;
  }
  auto in = loadLabeledViews(target.value(), a.src, a.strict, true, console);
  if (!in) return input(in.error());
  if (in->width > 0) {
    if (w > 0 && (w != in->width || h != in->height))
      return input(a.src.images + ": images are " + std::to_string(in->width) + "x" +
                   std::to_string(in->height) + " but " +
                   (a.intrinsics.empty()
                        ? "--image-size says " + a.image_size
                        : a.intrinsics + " is for " + std::to_string(w) + "x" + std::to_string(h)));
    w = in->width;
    h = in->height;
  }
  if (const std::string why = opts.validate(); !why.empty()) return usage(why);
  console.info("calibrate: axis bundle adjustment over " + std::to_string(in->views.size()) +
               " views");
  auto res = vision::calibrateAxis(target.value(), in->views, w, h, opts);
  if (!res.ok) return input(a.src.name() + ": axis calibration failed: " + res.error);
  warnIfGivenIntrinsicsMisfit(target.value(), in.value(), w, h, opts, &res);
  // A detector numbers the corners from either end; renumbering is routine.
  for (const auto& r : res.relabeled) console.info("calibrate: " + r);
  for (const auto& wmsg : res.warnings) console.warn(wmsg);
  if (auto f = checkRms(a.src.name(), res.rms_px, a.max_rms_px)) return f;
  CalibrationFile file;
  file.camera = res.calibration.camera;
  file.target = target.value();
  file.has_target = true;
  file.axis = res.calibration.axis;
  file.covariance = res.calibration.covariance;
  file.direction_rule = res.direction.rule;
  file.direction_reversed = opts.reverse_direction;
  file.has_axis = true;
  file.provenance = provenanceFor(a.src.name(), in->views, res.rms_px, res.view_rms_px, opts.loss);
  file.provenance.intrinsics_stddev = res.intrinsics_stddev;
  file.provenance.intrinsics_source =
      a.intrinsics.empty() ? "sequence" : (a.refine_intrinsics ? "given, refined" : "given");
  file.provenance.warnings = res.warnings;
  for (double t : res.theta_rad) file.frame_angles_deg.push_back(t * kRadToDeg);
  for (double t : res.theta_stddev_rad) file.frame_angle_stddev_deg.push_back(t * kRadToDeg);
  if (file.frame_angles_deg.size() != in->views.size())
    return input(a.src.name() + ": axis calibration returned " +
                 std::to_string(file.frame_angles_deg.size()) + " angles for " +
                 std::to_string(in->views.size()) + " views");
  if (file.frame_angle_stddev_deg.size() != in->views.size()) file.frame_angle_stddev_deg.clear();
  if (auto st = writeCalibrationFile(a.out, file); !st) return input(st.error());
  std::printf(
      "%s: %zu frames, rms %.4f px, angle range %.2f deg, fx %.3f fy %.3f cx %.3f cy %.3f\n",
      a.out.c_str(), in->views.size(), res.rms_px, res.angle_range_deg, res.calibration.camera.fx,
      res.calibration.camera.fy, res.calibration.camera.cx, res.calibration.camera.cy);
  return std::nullopt;
}

struct MeasureArgs {
  std::string calibration, out;
  FrameSource src;
  vision::AngleEstimatorOptions est;
  vision::CornerDetectorOptions det;
};

// Every image of the folder through the FrameMeasurer (full detection: the
// frames are independent), one row each.
std::optional<Failure> measureImages(const MeasureArgs& a, const CalibrationFile& cal,
                                     vision::FrameMeasurer* fm, Console& console,
                                     std::vector<AngleRow>* rows) {
  auto files = listImages(a.src.images);
  if (!files) return input(files.error());
  const int n = static_cast<int>(files->size());
  for (int i = 0; i < n; ++i) {
    const ImageFile& f = files->at(i);
    console.progress("measure:", i + 1, n, fs::path(f.path).filename().string());
    auto img = loadGreyImage(f.path);
    if (!img) return input(img.error());
    if (img->cols != cal.camera.width || img->rows != cal.camera.height)
      return input(f.path + ": image is " + std::to_string(img->cols) + "x" +
                   std::to_string(img->rows) + ", the calibration " + a.calibration + " is for " +
                   std::to_string(cal.camera.width) + "x" + std::to_string(cal.camera.height));
    rows->push_back(angleRowFromResult(f.frame, fm->measure(img.value()).result));
  }
  return std::nullopt;
}

std::optional<Failure> measurePointsFile(const MeasureArgs& a, const vision::FrameMeasurer& fm,
                                         Console& console, std::vector<AngleRow>* rows) {
  auto frames = readPointsCsv(a.src.points);
  if (!frames) return input(frames.error());
  const int n = static_cast<int>(frames->size());
  for (int i = 0; i < n; ++i) {
    const PointsFrame& f = frames->at(i);
    if (n >= 50 && (i + 1) % 50 == 0) console.progress("measure:", i + 1, n, f.name);
    rows->push_back(angleRowFromResult(f.name, fm.measurePoints(f.uv)));
  }
  return std::nullopt;
}

// The moved-camera summary: how many frames the calibration does not fit
// (calibration_mismatch or residual, as goniod's alarm counts them), and where
// that alarm (kAlarmFrames consecutive ones) would have risen.
void warnIfCalibrationMisfits(const std::vector<AngleRow>& rows) {
  constexpr int kAlarmFrames = 5;  // goniod's default mismatch_alarm_frames
  vision::MismatchAlarm alarm(kAlarmFrames);
  int misfits = 0;
  std::string first, alarm_at;
  for (const AngleRow& r : rows) {
    const bool mismatch = r.status == "calibration_mismatch", residual = r.status == "residual";
    const auto s = mismatch           ? vision::AngleStatus::kCalibrationMismatch
                   : residual         ? vision::AngleStatus::kResidual
                   : r.status == "ok" ? vision::AngleStatus::kOk
                                      : vision::AngleStatus::kNoTarget;
    if ((mismatch || residual) && misfits++ == 0) first = r.frame;
    if (alarm.update(s) && alarm_at.empty()) alarm_at = r.frame;
  }
  if (misfits == 0) return;
  std::fprintf(stderr,
               "gonio: warning: the calibration no longer fits the images: %d of %zu frames "
               "calibration_mismatch or residual (first: %s%s%s); the camera moved, zoomed or "
               "rolled since calibration, or the lens changed: recalibrate\n",
               misfits, rows.size(), first.c_str(),
               alarm_at.empty() ? "" : "; goniod's alarm from ", alarm_at.c_str());
}

std::optional<Failure> cmdMeasure(const MeasureArgs& a, Console& console) {
  if (auto f = checkSource(a.src)) return f;
  vision::FrameMeasurerOptions fo;
  fo.estimator = a.est;
  fo.tracker.detector = a.det;
  fo.tracking = false;
  if (const std::string why = fo.validate(); !why.empty()) return usage(why);
  if (auto f = checkOutput(a.out)) return f;
  auto cal = readAxisCalibrationFile(a.calibration);
  if (!cal) return input(cal.error());
  vision::FrameMeasurer fm(cal->axisCalibration(), fo);
  std::vector<AngleRow> rows;
  const auto failed = a.src.images.empty() ? measurePointsFile(a, fm, console, &rows)
                                           : measureImages(a, cal.value(), &fm, console, &rows);
  if (failed) return failed;
  if (auto st = writeAnglesCsv(a.out, rows); !st) return input(st.error());
  int ok = 0;
  for (const auto& r : rows) ok += r.status == "ok";
  std::printf("%s: %zu frames, %d with an angle\n", a.out.c_str(), rows.size(), ok);
  warnIfCalibrationMisfits(rows);
  return std::nullopt;
}

std::optional<Failure> cmdDiff(const std::string& a, const std::string& b, int grid) {
  if (grid < 2 || grid > 1000) return usage("--grid must be in 2..1000");
  auto ca = readCalibrationFile(a);
  if (!ca) return input(ca.error());
  auto cb = readCalibrationFile(b);
  if (!cb) return input(cb.error());
  if (ca->camera.width != cb->camera.width || ca->camera.height != cb->camera.height)
    return input(a + " and " + b + ": image sizes differ (" + std::to_string(ca->camera.width) +
                 "x" + std::to_string(ca->camera.height) + " vs " +
                 std::to_string(cb->camera.width) + "x" + std::to_string(cb->camera.height) + ")");
  const auto d = vision::calibrationDistance(ca->camera, cb->camera, grid);
  std::printf("%.6f px  (D-bar: max over a %dx%d grid; mean %.6f px)\n", d.max_px, grid, grid,
              d.mean_px);
  if (ca->has_axis && cb->has_axis) {
    const auto& ta = ca->target;
    const auto& tb = cb->target;
    if (ta.cols != tb.cols || ta.rows != tb.rows || ta.square_mm != tb.square_mm) {
      std::printf("axis: not compared (the targets differ)\n");
      return std::nullopt;
    }
    // Where the two models put the target's corners, over A's calibration range.
    double lo = -180, hi = 180;
    if (!ca->frame_angles_deg.empty()) {
      lo = *std::min_element(ca->frame_angles_deg.begin(), ca->frame_angles_deg.end());
      hi = *std::max_element(ca->frame_angles_deg.begin(), ca->frame_angles_deg.end());
    }
    // The two calibrations may number the corners from different ends (the
    // detector's choice for the reference frame), so compare under the
    // relabeling of the grid that fits best.
    double best_max = 0, best_mean = -1;
    for (const auto& relabel : ta.symmetries()) {
      double max_px = 0, sum_px = 0;
      int n = 0;
      constexpr int kSteps = 90;
      for (int k = 0; k <= kSteps; ++k) {
        const double theta = (lo + k * (hi - lo) / kSteps) / kRadToDeg;
        const Eigen::Isometry3d A = ca->axis.camFromTarget(theta),
                                B = cb->axis.camFromTarget(theta);
        for (int id = 0; id < ta.numPoints(); ++id) {
          const Eigen::Vector3d xa = A * ta.point(id), xb = B * ta.point(relabel.map[id]);
          if (xa.z() <= 0 || xb.z() <= 0) continue;
          const Eigen::Vector2d ua = vision::project(ca->camera, xa);
          if (ua.x() < 0 || ua.y() < 0 || ua.x() > ca->camera.width - 1 ||
              ua.y() > ca->camera.height - 1)
            continue;
          const double dist = (vision::project(cb->camera, xb) - ua).norm();
          max_px = std::max(max_px, dist);
          sum_px += dist;
          ++n;
        }
      }
      if (n > 0 && (best_mean < 0 || sum_px / n < best_mean)) {
        best_mean = sum_px / n;
        best_max = max_px;
      }
    }
    if (best_mean >= 0)
      std::printf(
          "axis: %.6f px max, %.6f px mean between the predicted corners over %.2f..%.2f deg\n",
          best_max, best_mean, lo, hi);
  }
  return std::nullopt;
}

std::optional<Failure> cmdReport(const std::string& truth_path, const std::string& angles_path,
                                 double wrong_deg) {
  if (!(wrong_deg > 0)) return usage("--wrong-deg must be positive");
  auto truth = readTruthCsv(truth_path);
  if (!truth) return input(truth.error());
  auto angles = readAnglesCsv(angles_path);
  if (!angles) return input(angles.error());
  const auto rep = compareToTruth(truth.value(), angles.value(), wrong_deg);
  std::fputs(formatAccuracyTable(rep).c_str(), stdout);
  return std::nullopt;
}

struct SimulateArgs {
  SimulateOptions o;
  std::string target, size = "640x480";
  std::vector<double> range;
};

std::optional<Failure> cmdSimulate(SimulateArgs a, Console& console) {
  if (!a.range.empty()) {
    if (a.range.size() != 2) return usage("--range-deg needs two angles A B");
    a.o.range_min_deg = a.range[0];
    a.o.range_max_deg = a.range[1];
  }
  if (auto f = parseSize(a.size, &a.o.width, &a.o.height)) return f;
  bool known = false;
  for (const auto& n : placementNames()) known = known || n == a.o.placement;
  if (!known) {
    std::string names;
    for (const auto& n : placementNames()) names += (names.empty() ? "" : ", ") + n;
    return usage("--placement: unknown placement '" + a.o.placement + "' (" + names + ")");
  }
  known = false;
  for (const auto& n : distortionNames()) known = known || n == a.o.distortion;
  if (!known) return usage("--distortion: unknown '" + a.o.distortion + "' (none, mild, strong)");
  if (const std::string why = a.o.validate(); !why.empty()) return usage(why);
  if (!a.target.empty()) {
    auto t = readTargetFile(a.target);
    if (!t) return input(t.error());
    a.o.target = t.value();
  }
  auto st = simulate(a.o, [&](int i, int n, const std::string& item) {
    console.progress(a.o.points_only ? "simulate: projecting" : "simulate: rendering", i, n, item);
  });
  if (!st) return input(st.error());
  std::printf("%s: %d calibration frames, %d test frames (%s placement)\n", a.o.out_dir.c_str(),
              a.o.calibration_frames, a.o.frames, a.o.placement.c_str());
  return std::nullopt;
}

void addSource(CLI::App* c, FrameSource* src, const char* images_help) {
  auto* i = c->add_option("--images", src->images, images_help);
  auto* p = c->add_option("--points", src->points, "points CSV (frame,u,v,id) instead of images");
  i->excludes(p);
}

}  // namespace

int runGonio(int argc, char** argv) {
  CLI::App app{"gonio " GONIO_VERSION
               ": single-axis rotation angle from a camera and a printed checkerboard "
               "(Dong et al. 2015).\nExit codes: 0 ok, 1 bad input or failed processing, 2 usage."};
  app.option_defaults()->always_capture_default();
  app.set_version_flag("--version", GONIO_VERSION);
  app.require_subcommand(1);
  bool quiet = false;
  auto addQuiet = [&](CLI::App* c) {
    c->add_flag("-q,--quiet", quiet, "no progress lines on stderr (warnings and errors stay)");
  };

  auto* cal = app.add_subcommand("calibrate", "calibrate the camera (intrinsics) or the axis");
  cal->require_subcommand(1);

  IntrinsicsArgs ia;
  auto* ci = cal->add_subcommand("intrinsics", "camera intrinsics from views of the board");
  ci->add_option("--target", ia.target, "target file (YAML: type, cols, rows, square_mm)")
      ->required();
  addSource(ci, &ia.src, "folder of PNG/JPEG images, each showing the whole board");
  ci->add_option("--out", ia.out, "output calibration file (OpenCV YAML)")->required();
  ci->add_option("--loss", ia.loss,
                 "robust loss of the bundle adjustment: none, huber, cauchy, welsch");
  ci->add_option("--loss-scale", ia.loss_scale, "robust loss scale c, pixels");
  ci->add_option("--image-size", ia.image_size, "WIDTHxHEIGHT; needed with --points");
  ci->add_option("--max-rms-px", ia.max_rms_px,
                 "refuse a calibration with a larger reprojection RMS, pixels");
  ci->add_flag("--strict", ia.strict, "a frame without the board is an error, not skipped");
  ci->add_flag("--fix-k3", ia.fix_k3, "keep k3 = 0");
  ci->add_flag("--fix-tangential", ia.fix_tangential, "keep p1 = p2 = 0");
  addQuiet(ci);

  AxisArgs aa;
  auto* ca = cal->add_subcommand(
      "axis",
      "single-axis calibration from a rotation sequence (first frame = reference, angle 0)");
  ca->add_option("--target", aa.target, "target file (YAML)")->required();
  ca->add_option("--intrinsics", aa.intrinsics,
                 "camera calibration to use (intrinsics or axis file); default: estimate the "
                 "intrinsics from the sequence itself");
  addSource(ca, &aa.src, "folder of PNG/JPEG images of the rotation sequence, in name order");
  ca->add_option("--out", aa.out, "output axis calibration file (OpenCV YAML)")->required();
  ca->add_option("--loss", aa.loss, "robust loss: none, huber, cauchy, welsch");
  ca->add_option("--loss-scale", aa.loss_scale, "robust loss scale c, pixels");
  ca->add_flag("--refine-intrinsics", aa.refine_intrinsics,
               "refine the given --intrinsics in the bundle adjustment");
  ca->add_option("--image-size", aa.image_size,
                 "WIDTHxHEIGHT; needed with --points without --intrinsics");
  ca->add_option("--max-rms-px", aa.max_rms_px,
                 "refuse a calibration with a larger reprojection RMS, pixels");
  ca->add_flag("--strict", aa.strict, "a frame without the board is an error, not skipped");
  ca->add_flag("--fix-tangential", aa.fix_tangential,
               "keep p1 = p2 = 0 (intrinsics from the sequence)");
  ca->add_flag("--estimate-k3", aa.estimate_k3, "also estimate k3 (intrinsics from the sequence)");
  ca->add_option("--direction", aa.direction,
                 "sign of the angle: auto (the rule in the README), reverse (every angle negated)")
      ->check(CLI::IsMember({"auto", "reverse"}));
  addQuiet(ca);

  MeasureArgs ma;
  auto* me =
      app.add_subcommand("measure", "rotation angle of every frame (Dong 2015, Algorithm 1)");
  me->add_option("--calibration", ma.calibration, "axis calibration file")->required();
  addSource(me, &ma.src, "folder of PNG/JPEG images");
  me->add_option("--out", ma.out, "output ANGLES.csv")->required();
  me->add_option("--eligibility-ratio", ma.est.eligibility_ratio,
                 "refuse frames with d_max > R * d_min (Dong sec. 5.B.1); <= 0 disables");
  me->add_option("--min-points", ma.est.min_points, "matched points needed for an angle");
  me->add_option("--max-rms-px", ma.est.max_rms_px, "residual RMS limit, pixels");
  me->add_option("--max-sigma-deg", ma.est.max_sigma_deg, "sigma limit, degrees");
  me->add_option("--tau-m", ma.est.tau_m_fraction,
                 "circle-score threshold as a fraction of the square");
  me->add_option("--tau-alpha-deg", ma.est.tau_alpha_deg, "histogram half-width, degrees");
  me->add_option(
      "--mismatch-floor-px", ma.est.mismatch_floor_px,
      "moved-camera test: corner noise floor, px RMS (the calibration's rms_px if larger)");
  me->add_option("--mismatch-p", ma.est.mismatch_p,
                 "moved-camera test: false-alarm probability per frame");
  me->add_option("--min-spacing-px", ma.det.min_spacing_px,
                 "corner detector: smallest corner spacing");
  me->add_option("--min-contrast", ma.det.min_contrast,
                 "corner detector: grey levels between squares");
  me->add_option("--smoothing-px", ma.det.smoothing_sigma_px,
                 "corner detector: Gaussian pre-smoothing sigma");
  addQuiet(me);

  std::string diff_a, diff_b;
  int grid = 20;
  auto* di =
      app.add_subcommand("diff", "distance D-bar between two calibrations (Li 2014), pixels");
  di->add_option("a", diff_a, "first calibration file")->required();
  di->add_option("b", diff_b, "second calibration file")->required();
  di->add_option("--grid", grid, "samples per image side");

  SimulateArgs sa;
  auto* si = app.add_subcommand("simulate", "render a rotating-target scene to a folder");
  si->add_option("--target", sa.target, "target file (default: 6x8 inner corners, 30 mm)");
  si->add_option("--out", sa.o.out_dir, "output folder")->required();
  si->add_option("--frames", sa.o.frames, "test frames");
  si->add_option("--calibration-frames", sa.o.calibration_frames,
                 "calibration frames (first = reference, 0 deg)");
  si->add_option("--placement", sa.o.placement,
                 "camera/axis geometry: dong, oblique, edge-on, in-plane");
  si->add_option("--range-deg", sa.range, "angle range A B for calibration and test frames")
      ->expected(2)
      ->default_str("the placement's");
  si->add_option("--blur", sa.o.blur_px, "optical blur sigma, pixels");
  si->add_option("--noise", sa.o.noise_grey, "image noise sigma, grey levels");
  si->add_option("--exposure-jitter", sa.o.exposure_jitter, "exposure = 1 +- uniform(F)");
  si->add_option("--occluded-fraction", sa.o.occluded_fraction,
                 "fraction of test frames partly occluded");
  si->add_option("--occluder-size", sa.o.occluder_size,
                 "occluder area as a fraction of the board's");
  si->add_option("--distortion", sa.o.distortion, "lens distortion: none, mild, strong");
  si->add_option("--size", sa.size, "image size WIDTHxHEIGHT");
  si->add_option("--seed", sa.o.seed, "random seed");
  si->add_option("--point-noise", sa.o.point_noise_px, "noise on the points CSVs, pixels");
  si->add_option("--spurious", sa.o.spurious_points,
                 "spurious points per frame in test_points.csv");
  si->add_flag("--points-only", sa.o.points_only,
               "write the CSVs, truth and target only (no images)");
  si->add_flag("--overwrite", sa.o.overwrite, "replace the frames of an earlier run in --out");
  addQuiet(si);

  std::string truth_path, angles_path;
  double wrong_deg = 0.5;
  auto* re = app.add_subcommand("report", "accuracy of ANGLES.csv against a truth CSV");
  re->add_option("--truth", truth_path, "truth CSV (frame,angle_deg[,occluded])")->required();
  re->add_option("angles", angles_path, "ANGLES.csv from gonio measure")->required();
  re->add_option("--wrong-deg", wrong_deg, "an ok angle farther than this from the truth is wrong");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string msg = e.what();
    for (char& c : msg)
      if (c == '\n') c = ' ';
    std::fprintf(stderr, "gonio: error: %s (see gonio --help)\n", msg.c_str());
    return kExitUsage;
  }

  Console console(quiet);
  std::optional<Failure> failure;
  try {
    if (ci->parsed())
      failure = cmdIntrinsics(ia, console);
    else if (ca->parsed())
      failure = cmdAxis(aa, console);
    else if (me->parsed())
      failure = cmdMeasure(ma, console);
    else if (di->parsed())
      failure = cmdDiff(diff_a, diff_b, grid);
    else if (si->parsed())
      failure = cmdSimulate(sa, console);
    else if (re->parsed())
      failure = cmdReport(truth_path, angles_path, wrong_deg);
  } catch (const std::exception& e) {
    failure = input(std::string("internal error: ") + e.what());
  }
  if (failure) {
    console.error(failure->message);
    return failure->code;
  }
  return kExitOk;
}

}  // namespace gonio::cli
