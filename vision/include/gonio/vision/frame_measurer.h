// One frame to one answer (docs/ARCHITECTURE.md, "One frame"): find the target's
// corners (track them from the expected angle after a lock, or detect them),
// turn them into an angle (labeled refinement, or Algorithm 1), then the one
// gate of AngleEstimator::gate with every check. goniod (both `tracking`
// settings), `gonio measure` and the benches all measure through this class,
// so no path skips a check. Pure: no clocks, no I/O.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "gonio/vision/angle_estimator.h"
#include "gonio/vision/tracker.h"

namespace gonio::vision {

struct FrameMeasurerOptions {
  AngleEstimatorOptions estimator;
  TrackerOptions tracker;  // its `detector` also serves full detection
  bool tracking = true;    // false: full detection on every frame
  std::string validate() const;
};

class FrameMeasurer {
 public:
  explicit FrameMeasurer(const AxisCalibration& calibration,
                         const FrameMeasurerOptions& options = {});

  struct Output {
    AngleResult result;
    bool tracked = false;  // answered by tracking (false: full detection, or no answer)
  };
  // `expected_theta_rad`: where the caller expects the board (e.g. the rate
  // filter's prediction); without it the last answer is used. A frame
  // without any corner is kNoTarget.
  Output measure(const cv::Mat& gray, std::optional<double> expected_theta_rad = std::nullopt);
  // Image points given instead of an image (a points file): Algorithm 1 and
  // the gate.
  AngleResult measurePoints(const std::vector<Eigen::Vector2d>& uv) const;

  void reset() { locked_ = false; }
  bool locked() const { return locked_; }
  const AngleEstimator& estimator() const { return est_; }

 private:
  std::optional<AngleResult> track(const cv::Mat& gray, double theta0) const;
  AngleResult detect(const cv::Mat& gray) const;

  AngleEstimator est_;
  FrameMeasurerOptions options_;
  bool locked_ = false;
  double last_theta_ = 0;
};

// The moved-camera alarm over a sequence: raised after `frames` consecutive
// frames the calibration does not fit (kCalibrationMismatch or kResidual),
// cleared after as many consecutive ok frames (or reset(), e.g. on a new
// calibration). Frames without an answer either way (no target, too few
// points, ...) leave both counts as they are.
class MismatchAlarm {
 public:
  explicit MismatchAlarm(int frames = 5) : frames_(frames) {}
  // Returns raised() after counting this frame's status.
  bool update(AngleStatus s);
  bool raised() const { return raised_; }
  void reset() { raised_ = false, misfits_ = 0, fits_ = 0; }

 private:
  int frames_;
  bool raised_ = false;
  int misfits_ = 0, fits_ = 0;  // consecutive
};

}  // namespace gonio::vision
