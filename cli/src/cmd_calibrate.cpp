// `gonio calibrate intrinsics` and `gonio calibrate axis`: the labeled views
// from a folder of images or a points CSV, the calibration, and the file.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "command.h"
#include "gonio/base/units.h"
#include "gonio/io/calibration_file.h"
#include "gonio/io/csv_files.h"
#include "gonio/io/image_folder.h"
#include "gonio/io/target_file.h"
#include "gonio/vision/axis_calibration.h"
#include "gonio/vision/corner_detect.h"
#include "gonio/vision/intrinsic_calibration.h"

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary

namespace {

namespace fs = std::filesystem;
using gonio::base::kRadToDeg;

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
      // The first image sets the size the others must have (checked from their headers).
      auto img = loadGreyImage(f.path, src.limits(in.width, in.height, "the images before it"));
      if (!img) return Error{img.error()};
      if (in.width == 0) {
        in.width = img->cols;
        in.height = img->rows;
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
  if (auto f = checkOutput(a.out, {a.target, a.src.images, a.src.points})) return f;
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

// The options from the arguments, and the image size --image-size gives (0 x 0
// without it).
std::optional<Failure> axisOptions(const AxisArgs& a, vision::AxisCalibrationOptions* opts, int* w,
                                   int* h) {
  if (auto f = checkSource(a.src)) return f;
  if (auto f = parseLoss(a.loss, a.loss_scale, &opts->loss)) return f;
  if (a.refine_intrinsics && a.intrinsics.empty())
    return usage(
        "--refine-intrinsics needs --intrinsics INTR.yaml (without it the intrinsics are "
        "estimated from the sequence anyway)");
  opts->refine_intrinsics = a.refine_intrinsics;
  opts->fix_tangential = a.fix_tangential;
  opts->fix_k3 = !a.estimate_k3;
  opts->reverse_direction = a.direction == "reverse";
  if (!a.image_size.empty())
    if (auto f = parseSize(a.image_size, w, h)) return f;
  if (!a.src.points.empty() && a.intrinsics.empty() && a.image_size.empty())
    return usage("--image-size WxH (or --intrinsics) is needed with --points");
  return std::nullopt;
}

// --intrinsics: its camera, whose size must agree with --image-size.
std::optional<Failure> loadGivenIntrinsics(const AxisArgs& a, vision::AxisCalibrationOptions* opts,
                                           int* w, int* h) {
  if (a.intrinsics.empty()) return std::nullopt;
  auto intr = readCalibrationFile(a.intrinsics);
  if (!intr) return input(intr.error());
  if (*w > 0 && (*w != intr->camera.width || *h != intr->camera.height))
    return input(a.intrinsics + ": calibration is for " + std::to_string(intr->camera.width) + "x" +
                 std::to_string(intr->camera.height) + ", --image-size says " + a.image_size);
  opts->intrinsics = intr->camera;
  *w = intr->camera.width;
  *h = intr->camera.height;
  return std::nullopt;
}

// The images' size must be the one --image-size or --intrinsics gives.
std::optional<Failure> checkImageSize(const AxisArgs& a, const LabeledInput& in, int* w, int* h) {
  if (in.width == 0) return std::nullopt;
  if (*w > 0 && (*w != in.width || *h != in.height))
    return input(a.src.images + ": images are " + std::to_string(in.width) + "x" +
                 std::to_string(in.height) + " but " +
                 (a.intrinsics.empty()
                      ? "--image-size says " + a.image_size
                      : a.intrinsics + " is for " + std::to_string(*w) + "x" + std::to_string(*h)));
  *w = in.width;
  *h = in.height;
  return std::nullopt;
}

// The axis calibration file of a successful calibration.
Result<CalibrationFile> axisFile(const AxisArgs& a, const vision::Target& target,
                                 const LabeledInput& in, const vision::AxisCalibrationOptions& opts,
                                 const vision::AxisCalibrationResult& res) {
  CalibrationFile file;
  file.camera = res.calibration.camera;
  file.target = target;
  file.has_target = true;
  file.axis = res.calibration.axis;
  file.covariance = res.calibration.covariance;
  file.direction_rule = res.direction.rule;
  file.direction_reversed = opts.reverse_direction;
  file.has_axis = true;
  file.provenance = provenanceFor(a.src.name(), in.views, res.rms_px, res.view_rms_px, opts.loss);
  file.provenance.intrinsics_stddev = res.intrinsics_stddev;
  file.provenance.intrinsics_source =
      a.intrinsics.empty() ? "sequence" : (a.refine_intrinsics ? "given, refined" : "given");
  file.provenance.warnings = res.warnings;
  for (double t : res.theta_rad) file.frame_angles_deg.push_back(t * kRadToDeg);
  for (double t : res.theta_stddev_rad) file.frame_angle_stddev_deg.push_back(t * kRadToDeg);
  if (file.frame_angles_deg.size() != in.views.size())
    return Error{a.src.name() + ": axis calibration returned " +
                 std::to_string(file.frame_angles_deg.size()) + " angles for " +
                 std::to_string(in.views.size()) + " views"};
  if (file.frame_angle_stddev_deg.size() != in.views.size()) file.frame_angle_stddev_deg.clear();
  return file;
}

std::optional<Failure> cmdAxis(const AxisArgs& a, Console& console) {
  vision::AxisCalibrationOptions opts;
  int w = 0, h = 0;
  if (auto f = axisOptions(a, &opts, &w, &h)) return f;
  if (auto f = checkOutput(a.out, {a.target, a.intrinsics, a.src.images, a.src.points})) return f;
  auto target = readTargetFile(a.target);
  if (!target) return input(target.error());
  if (auto f = loadGivenIntrinsics(a, &opts, &w, &h)) return f;
  auto in = loadLabeledViews(target.value(), a.src, a.strict, true, console);
  if (!in) return input(in.error());
  if (auto f = checkImageSize(a, in.value(), &w, &h)) return f;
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
  const auto file = axisFile(a, target.value(), in.value(), opts, res);
  if (!file) return input(file.error());
  if (auto st = writeCalibrationFile(a.out, file.value()); !st) return input(st.error());
  std::printf(
      "%s: %zu frames, rms %.4f px, angle range %.2f deg, fx %.3f fy %.3f cx %.3f cy %.3f\n",
      a.out.c_str(), in->views.size(), res.rms_px, res.angle_range_deg, res.calibration.camera.fx,
      res.calibration.camera.fy, res.calibration.camera.cx, res.calibration.camera.cy);
  return std::nullopt;
}

}  // namespace

std::vector<Command> addCalibrateCommands(CLI::App& app, bool* quiet) {
  auto* cal = app.add_subcommand("calibrate", "calibrate the camera (intrinsics) or the axis");
  cal->require_subcommand(1);

  auto ia = std::make_shared<IntrinsicsArgs>();
  auto* ci = cal->add_subcommand("intrinsics", "camera intrinsics from views of the board");
  ci->add_option("--target", ia->target, "target file (YAML: type, cols, rows, square_mm)")
      ->required();
  addSource(ci, &ia->src, "folder of PNG/JPEG images, each showing the whole board");
  ci->add_option("--out", ia->out, "output calibration file (OpenCV YAML)")->required();
  ci->add_option("--loss", ia->loss,
                 "robust loss of the bundle adjustment: none, huber, cauchy, welsch");
  ci->add_option("--loss-scale", ia->loss_scale, "robust loss scale c, pixels");
  ci->add_option("--image-size", ia->image_size, "WIDTHxHEIGHT; needed with --points");
  ci->add_option("--max-rms-px", ia->max_rms_px,
                 "refuse a calibration with a larger reprojection RMS, pixels");
  ci->add_flag("--strict", ia->strict, "a frame without the board is an error, not skipped");
  ci->add_flag("--fix-k3", ia->fix_k3, "keep k3 = 0");
  ci->add_flag("--fix-tangential", ia->fix_tangential, "keep p1 = p2 = 0");
  addQuiet(ci, quiet);

  auto aa = std::make_shared<AxisArgs>();
  auto* ca = cal->add_subcommand(
      "axis",
      "single-axis calibration from a rotation sequence (first frame = reference, angle 0)");
  ca->add_option("--target", aa->target, "target file (YAML)")->required();
  ca->add_option("--intrinsics", aa->intrinsics,
                 "camera calibration to use (intrinsics or axis file); default: estimate the "
                 "intrinsics from the sequence itself");
  addSource(ca, &aa->src, "folder of PNG/JPEG images of the rotation sequence, in name order");
  ca->add_option("--out", aa->out, "output axis calibration file (OpenCV YAML)")->required();
  ca->add_option("--loss", aa->loss, "robust loss: none, huber, cauchy, welsch");
  ca->add_option("--loss-scale", aa->loss_scale, "robust loss scale c, pixels");
  ca->add_flag("--refine-intrinsics", aa->refine_intrinsics,
               "refine the given --intrinsics in the bundle adjustment");
  ca->add_option("--image-size", aa->image_size,
                 "WIDTHxHEIGHT; needed with --points without --intrinsics");
  ca->add_option("--max-rms-px", aa->max_rms_px,
                 "refuse a calibration with a larger reprojection RMS, pixels");
  ca->add_flag("--strict", aa->strict, "a frame without the board is an error, not skipped");
  ca->add_flag("--fix-tangential", aa->fix_tangential,
               "keep p1 = p2 = 0 (intrinsics from the sequence)");
  ca->add_flag("--estimate-k3", aa->estimate_k3, "also estimate k3 (intrinsics from the sequence)");
  ca->add_option("--direction", aa->direction,
                 "sign of the angle: auto (the rule in the README), reverse (every angle negated)")
      ->check(CLI::IsMember({"auto", "reverse"}));
  addQuiet(ca, quiet);

  return {{ci, [ia](Console& console) { return cmdIntrinsics(*ia, console); }},
          {ca, [aa](Console& console) { return cmdAxis(*aa, console); }}};
}

}  // namespace gonio::cli
