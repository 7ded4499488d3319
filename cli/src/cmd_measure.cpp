// `gonio measure`: the angle of every frame of a folder of images or of a
// points CSV.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "command.h"
#include "gonio/io/calibration_file.h"
#include "gonio/io/csv_files.h"
#include "gonio/io/image_folder.h"
#include "gonio/vision/angle_estimator.h"
#include "gonio/vision/corner_detect.h"
#include "gonio/vision/frame_measurer.h"

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary

namespace {

namespace fs = std::filesystem;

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

}  // namespace

Command addMeasureCommand(CLI::App& app, bool* quiet) {
  auto ma = std::make_shared<MeasureArgs>();
  auto* me =
      app.add_subcommand("measure", "rotation angle of every frame (Dong 2015, Algorithm 1)");
  me->add_option("--calibration", ma->calibration, "axis calibration file")->required();
  addSource(me, &ma->src, "folder of PNG/JPEG images");
  me->add_option("--out", ma->out, "output ANGLES.csv")->required();
  me->add_option("--eligibility-ratio", ma->est.eligibility_ratio,
                 "refuse frames with d_max > R * d_min (Dong sec. 5.B.1); <= 0 disables");
  me->add_option("--min-points", ma->est.min_points, "matched points needed for an angle");
  me->add_option("--max-rms-px", ma->est.max_rms_px, "residual RMS limit, pixels");
  me->add_option("--max-sigma-deg", ma->est.max_sigma_deg, "sigma limit, degrees");
  me->add_option("--tau-m", ma->est.tau_m_fraction,
                 "circle-score threshold as a fraction of the square");
  me->add_option("--tau-alpha-deg", ma->est.tau_alpha_deg, "histogram half-width, degrees");
  me->add_option(
      "--mismatch-floor-px", ma->est.mismatch_floor_px,
      "moved-camera test: corner noise floor, px RMS (the calibration's rms_px if larger)");
  me->add_option("--mismatch-p", ma->est.mismatch_p,
                 "moved-camera test: false-alarm probability per frame");
  me->add_option("--min-spacing-px", ma->det.min_spacing_px,
                 "corner detector: smallest corner spacing");
  me->add_option("--min-contrast", ma->det.min_contrast,
                 "corner detector: grey levels between squares");
  me->add_option("--smoothing-px", ma->det.smoothing_sigma_px,
                 "corner detector: Gaussian pre-smoothing sigma");
  addQuiet(me, quiet);
  return {me, [ma](Console& console) { return cmdMeasure(*ma, console); }};
}

}  // namespace gonio::cli
