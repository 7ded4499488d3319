// Frame-to-frame tracking of the target (docs/ARCHITECTURE.md, "One frame"):
// after a lock, predict every corner from the expected angle and refine it
// locally (refineCorners). The labeled corners then go through the same gate
// as Algorithm 1's (FrameMeasurer). Pure: no clocks, no I/O.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "gonio/vision/angle_estimator.h"
#include "gonio/vision/corner_detect.h"

namespace gonio::vision {

struct TrackerOptions {
  double search_fraction = 0.3;  // search radius as a fraction of the smallest predicted spacing
  double min_tracked_fraction = 0.5;  // of the predicted in-image corners that must refine
  double image_margin_px = 4;         // predicted corners closer to the border are not tracked
  CornerDetectorOptions detector;
  std::string validate() const;
};

// Corners found near their prediction, with the target id each was predicted as.
struct TrackedCorners {
  std::vector<Eigen::Vector2d> uv;
  std::vector<int> ids;
  int predicted = 0;  // predicted corners inside the image (tracking candidates)
  // Enough of the predicted corners were found to try an answer.
  bool usable(const TrackerOptions& o) const {
    return predicted > 0 && uv.size() >= o.min_tracked_fraction * predicted;
  }
};

// Predicts every corner at theta0 and refines each within the search radius.
TrackedCorners trackCorners(const AngleEstimator& estimator, const cv::Mat& gray, double theta0_rad,
                            const TrackerOptions& options);

}  // namespace gonio::vision
