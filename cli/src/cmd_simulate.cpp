// `gonio simulate` (a rendered rotating-target scene) and `gonio report`
// (measured angles against the scene's truth).
#include <cstdio>
#include <memory>
#include <set>

#include "command.h"
#include "gonio/cli/report.h"
#include "gonio/cli/simulate.h"
#include "gonio/io/csv_files.h"
#include "gonio/io/target_file.h"

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary

namespace {

// A frame given twice would be counted twice (truth) or hide one answer (angles).
template <typename Row>
std::optional<Failure> refuseRepeatedFrames(const std::vector<Row>& rows, const std::string& path) {
  std::set<std::string> seen;
  for (const Row& r : rows)
    if (!seen.insert(r.frame).second)
      return input(path + ": frame '" + r.frame + "' is given twice");
  return std::nullopt;
}

std::optional<Failure> cmdReport(const std::string& truth_path, const std::string& angles_path,
                                 double wrong_deg) {
  if (!(wrong_deg > 0)) return usage("--wrong-deg must be positive");
  auto truth = readTruthCsv(truth_path);
  if (!truth) return input(truth.error());
  auto angles = readAnglesCsv(angles_path);
  if (!angles) return input(angles.error());
  if (auto f = refuseRepeatedFrames(truth.value(), truth_path)) return f;
  if (auto f = refuseRepeatedFrames(angles.value(), angles_path)) return f;
  const auto rep = compareToTruth(truth.value(), angles.value(), wrong_deg);
  if (rep.unknown_frames.size() == angles->size())
    return input(angles_path + ": none of its " + std::to_string(angles->size()) +
                 " frames is in " + truth_path + " (a report of another run?)");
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

}  // namespace

Command addSimulateCommand(CLI::App& app, bool* quiet) {
  auto sa = std::make_shared<SimulateArgs>();
  auto* si = app.add_subcommand("simulate", "render a rotating-target scene to a folder");
  si->add_option("--target", sa->target, "target file (default: 6x8 inner corners, 30 mm)");
  si->add_option("--out", sa->o.out_dir, "output folder")->required();
  si->add_option("--frames", sa->o.frames, "test frames");
  si->add_option("--calibration-frames", sa->o.calibration_frames,
                 "calibration frames (first = reference, 0 deg)");
  si->add_option("--placement", sa->o.placement,
                 "camera/axis geometry: dong, oblique, edge-on, in-plane");
  si->add_option("--range-deg", sa->range, "angle range A B for calibration and test frames")
      ->expected(2)
      ->default_str("the placement's");
  si->add_option("--blur", sa->o.blur_px, "optical blur sigma, pixels");
  si->add_option("--noise", sa->o.noise_grey, "image noise sigma, grey levels");
  si->add_option("--exposure-jitter", sa->o.exposure_jitter, "exposure = 1 +- uniform(F)");
  si->add_option("--occluded-fraction", sa->o.occluded_fraction,
                 "fraction of test frames partly occluded");
  si->add_option("--occluder-size", sa->o.occluder_size,
                 "occluder area as a fraction of the board's");
  si->add_option("--distortion", sa->o.distortion, "lens distortion: none, mild, strong");
  si->add_option("--size", sa->size, "image size WIDTHxHEIGHT");
  si->add_option("--seed", sa->o.seed, "random seed");
  si->add_option("--point-noise", sa->o.point_noise_px, "noise on the points CSVs, pixels");
  si->add_option("--spurious", sa->o.spurious_points,
                 "spurious points per frame in test_points.csv");
  si->add_flag("--points-only", sa->o.points_only,
               "write the CSVs, truth and target only (no images)");
  si->add_flag("--overwrite", sa->o.overwrite, "replace the frames of an earlier run in --out");
  addQuiet(si, quiet);
  return {si, [sa](Console& console) { return cmdSimulate(*sa, console); }};
}

Command addReportCommand(CLI::App& app) {
  struct Args {
    std::string truth_path, angles_path;
    double wrong_deg = 0.5;
  };
  auto args = std::make_shared<Args>();
  auto* re = app.add_subcommand("report", "accuracy of ANGLES.csv against a truth CSV");
  re->add_option("--truth", args->truth_path, "truth CSV (frame,angle_deg[,occluded])")->required();
  re->add_option("angles", args->angles_path, "ANGLES.csv from gonio measure")->required();
  re->add_option("--wrong-deg", args->wrong_deg,
                 "an ok angle farther than this from the truth is wrong");
  return {re, [args](Console&) {
            return cmdReport(args->truth_path, args->angles_path, args->wrong_deg);
          }};
}

}  // namespace gonio::cli
