// Frame-to-frame tracking of the target (ARCHITECTURE.md, "Measurement"):
// after a lock, predict every corner from the expected angle, refine it
// locally (refineCorners), refine theta from these labeled points and gate the
// answer like Algorithm 1 does; when the gates fail, fall back to full
// detection (detectCorners + Algorithm 1). Pure: no clocks, no I/O.
#pragma once

#include <opencv2/core.hpp>
#include <optional>

#include "gonio/vision/angle_estimator.h"
#include "gonio/vision/corner_detect.h"

namespace gonio::vision {

struct TrackerOptions {
  double search_fraction = 0.3;   // search radius as a fraction of the smallest predicted spacing
  double min_tracked_fraction = 0.5;  // of the predicted in-image corners that must refine
  double image_margin_px = 4;     // predicted corners closer to the border are not tracked
  CornerDetectorOptions detector;
  std::string validate() const;
};

class AngleTracker {
 public:
  AngleTracker(const AxisCalibration& calibration, const AngleEstimatorOptions& estimator = {},
               const TrackerOptions& options = {});

  struct Output {
    AngleResult result;
    bool tracked = false;  // answered by tracking (false: full detection, or no answer)
  };
  // `expected_theta_rad`: where the caller expects the board (e.g. the rate
  // filter's prediction); without it the last answer is used.
  Output process(const cv::Mat& gray, std::optional<double> expected_theta_rad = std::nullopt);
  void reset() { locked_ = false; }
  bool locked() const { return locked_; }
  const AngleEstimator& estimator() const { return est_; }

 private:
  AngleEstimator est_;
  TrackerOptions options_;
  bool locked_ = false;
  double last_theta_ = 0;
};

}  // namespace gonio::vision
