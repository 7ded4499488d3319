// `gonio simulate`: renders a rotating-target scene to a folder.
//   DIR/calib/cNNN.png    unoccluded rotation sequence for `calibrate axis`
//                         (cNNN with NNN = 000 first: the reference, angle 0)
//   DIR/test/tNNN.png     test frames; a fraction of them partly occluded
//   DIR/truth.csv         frame,angle_deg,occluded   (test frames)
//   DIR/target.yaml       the board
//   DIR/truth_axis.yaml   the true calibration, in the axis file format
//   DIR/calib_points.csv  labeled truth projections + point noise (calibration)
//   DIR/test_points.csv   unlabeled truth projections of visible corners +
//                         point noise + spurious points, shuffled (measurement)
// Deterministic for a given seed.
#pragma once

#include <functional>
#include <optional>
#include <string>

#include "gonio/cli/scenes.h"
#include "gonio/io/result.h"

namespace gonio::cli {

struct SimulateOptions {
  std::string out_dir;
  std::string placement = "dong";
  std::optional<vision::Target> target;                // default: the nominal 6 x 8, 30 mm board
  int frames = 20;                                     // test frames
  int calibration_frames = 10;                         // including the reference
  std::optional<double> range_min_deg, range_max_deg;  // default: the preset's
  double blur_px = 0.7;                                // Gaussian sigma
  double noise_grey = 1.0;
  double exposure_jitter = 0.0;    // exposure = 1 +- uniform(jitter)
  double occluded_fraction = 0.0;  // of the test frames
  double occluder_size = 0.25;     // fraction of the board's image area
  std::string distortion = "none";
  int width = 640, height = 480;
  unsigned long long seed = 1;
  bool points_only = false;  // CSVs, truth and target only; no images
  // A folder that already holds frames (calib/*.png, test/*.png) is refused,
  // so a smaller run cannot leave stale frames behind; `overwrite` removes them.
  bool overwrite = false;
  double point_noise_px = 0.1;  // sigma of the noise on the CSV points
  int spurious_points = 3;      // per test frame in test_points.csv
  std::string validate() const;
};

// `progress(done, total, item)` is called once per frame written.
using ProgressFn = std::function<void(int done, int total, const std::string& item)>;

io::Status simulate(const SimulateOptions& options, const ProgressFn& progress = {});

}  // namespace gonio::cli
