// `gonio measure`: the angle of every frame of a folder of images (decoded
// and measured on a pool of threads, rows in frame order) or of a points CSV.
#include <malloc.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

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

constexpr int kMaxJobs = 1024;

// The default of --jobs: every core (at most kMaxJobs, so the default is
// always a value --jobs accepts).
int allCores() {
  return static_cast<int>(
      std::clamp(std::thread::hardware_concurrency(), 1u, static_cast<unsigned>(kMaxJobs)));
}

struct MeasureArgs {
  std::string calibration, out;
  FrameSource src;
  vision::AngleEstimatorOptions est;
  vision::CornerDetectorOptions det;
  int jobs = allCores();
};

// One image frame decoded and measured: its row, or the failure that stops
// the run (as if the frames were measured one after the other, the first
// failure in frame order is the one reported).
struct FrameOutcome {
  std::optional<AngleRow> row;
  std::optional<Failure> failure;
};

FrameOutcome measureFrame(const MeasureArgs& a, const CalibrationFile& cal,
                          vision::FrameMeasurer& fm, const ImageFile& f) {
  // A wrong size is refused from the header, before decoding.
  auto img = loadGreyImage(f.path, a.src.limits(cal.camera.width, cal.camera.height,
                                                "the calibration " + a.calibration));
  if (!img) return {std::nullopt, input(img.error())};
  return {angleRowFromResult(f.frame, fm.measure(img.value()).result), std::nullopt};
}

// The frames of a folder, decoded and measured on `jobs` threads, each with
// its own FrameMeasurer. measure runs it with tracking off, so every frame is
// detected on its own and its answer does not depend on which thread took
// it or on the frames before: the rows are those of one thread. The caller
// takes the outcomes in frame order (take() waits for the next one); threads
// take no frame past the first that failed.
class FramePool {
 public:
  FramePool(const MeasureArgs& a, const CalibrationFile& cal,
            const vision::FrameMeasurerOptions& fo, const std::vector<ImageFile>& files, int jobs)
      : outcomes_(files.size()), done_(files.size(), false), stop_at_(files.size()) {
    for (int k = 0; k < jobs; ++k)
      threads_.emplace_back([this, &a, &cal, &fo, &files] { work(a, cal, fo, files); });
  }

  FrameOutcome take(size_t i) {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_.wait(lock, [&] { return done_[i]; });
    return std::move(outcomes_[i]);
  }

 private:
  void work(const MeasureArgs& a, const CalibrationFile& cal,
            const vision::FrameMeasurerOptions& fo, const std::vector<ImageFile>& files) {
    vision::FrameMeasurer fm(cal.axisCalibration(), fo);
    for (size_t i = next_++; i < stop_at_.load(); i = next_++) {
      FrameOutcome o;
      try {
        o = measureFrame(a, cal, fm, files[i]);
      } catch (const std::exception& e) {  // what runGonio says of an exception
        o.failure = input(std::string("internal error: ") + e.what());
      }
      if (o.failure) {
        size_t at = stop_at_.load();
        while (i < at && !stop_at_.compare_exchange_weak(at, i)) {
        }
      }
      {
        std::lock_guard<std::mutex> lock(mutex_);
        outcomes_[i] = std::move(o);
        done_[i] = true;
      }
      ready_.notify_all();
    }
  }

  std::vector<FrameOutcome> outcomes_;
  std::vector<bool> done_;  // guarded by mutex_
  std::mutex mutex_;
  std::condition_variable ready_;
  std::atomic<size_t> next_{0};
  std::atomic<size_t> stop_at_;        // the first failed frame (files.size(): none yet)
  std::vector<std::jthread> threads_;  // last: joined before the rest goes
};

// Every frame allocates and frees the same large buffers (the decoded image
// and the detector's float images, ~5 MB each at 1280x960). By default glibc
// maps each such block afresh and unmaps it on free, so every frame paid for
// zeroed pages faulted in: a quarter of its time at 1280x960. Keep them.
void keepLargeBuffers() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest on 64-bit
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
}

// Every image of the folder through a FrameMeasurer (full detection: the
// frames are independent), one row each, in frame order; progress as the
// rows come in order.
std::optional<Failure> measureImages(const MeasureArgs& a, const CalibrationFile& cal,
                                     const vision::FrameMeasurerOptions& fo, Console& console,
                                     std::vector<AngleRow>* rows) {
  auto files = listImages(a.src.images);
  if (!files) return input(files.error());
  const int n = static_cast<int>(files->size());
  keepLargeBuffers();
  FramePool pool(a, cal, fo, files.value(), std::min(a.jobs, n));
  for (int i = 0; i < n; ++i) {
    const ImageFile& f = files->at(i);
    console.progress("measure:", i + 1, n, fs::path(f.path).filename().string());
    FrameOutcome o = pool.take(i);
    if (o.failure) return o.failure;
    rows->push_back(std::move(*o.row));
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
  if (a.jobs < 1 || a.jobs > kMaxJobs)
    return usage("--jobs: must be in 1.." + std::to_string(kMaxJobs) +
                 " (threads that decode and measure the images), got " + std::to_string(a.jobs));
  vision::FrameMeasurerOptions fo;
  fo.estimator = a.est;
  fo.tracker.detector = a.det;
  fo.tracking = false;
  if (const std::string why = fo.validate(); !why.empty()) return usage(why);
  if (auto f = checkOutput(a.out, {a.calibration, a.src.images, a.src.points})) return f;
  auto cal = readAxisCalibrationFile(a.calibration);
  if (!cal) return input(cal.error());
  std::vector<AngleRow> rows;
  const auto failed =
      a.src.images.empty()
          ? measurePointsFile(a, vision::FrameMeasurer(cal->axisCalibration(), fo), console, &rows)
          : measureImages(a, cal.value(), fo, console, &rows);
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
  me->add_option("--jobs", ma->jobs,
                 "threads that decode and measure the images (default: every core); the rows "
                 "are the same for any number");
  addQuiet(me, quiet);
  return {me, [ma](Console& console) { return cmdMeasure(*ma, console); }};
}

}  // namespace gonio::cli
