// The distance D-bar between two calibrations (Li 2014, eqs. 4.38-4.41):
// the largest pixel distance, over a grid covering the image, between where
// the two camera models put the same line of sight. Pixels.
#pragma once

#include "gonio/vision/camera_model.h"

namespace gonio::vision {

struct CalibrationDistance {
  double max_px = 0;   // D-bar
  double mean_px = 0;  // mean over the grid, for context
};

// Both models must have the same image size; `grid` samples per image side.
CalibrationDistance calibrationDistance(const CameraIntrinsics& a, const CameraIntrinsics& b,
                                        int grid = 20);

}  // namespace gonio::vision
