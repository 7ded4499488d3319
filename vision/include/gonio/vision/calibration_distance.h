// The distance D-bar between two calibrations (Li 2014, eqs. 4.38-4.41):
// the largest pixel distance, over a grid covering the image, between where
// the two camera models put the same line of sight. Pixels.
#pragma once

#include <string>

#include "gonio/vision/camera_model.h"

namespace gonio::vision {

struct CalibrationDistance {
  double max_px = 0;   // D-bar
  double mean_px = 0;  // mean over the grid, for context
  // False when the two models cannot be compared (different image sizes,
  // grid < 2, a model with non-positive or non-finite parameters); then
  // max_px = mean_px = +infinity and `error` says why, in words.
  bool ok = true;
  std::string error;
  int samples = 0;  // lines of sight compared
};

// Li 2014, eqs. 4.38-4.41, as implemented: the same simulated points (lines of
// sight in the camera frame, no pose fitted between the models: Li's "the only
// experimental information in pP_k is each estimated camera model") are
// projected through both models, d_k = |uv_a(k) - uv_b(k)| (eq. 4.38), and
// D-bar = max_k d_k (eq. 4.41). The lines of sight are those of a
// `grid` x `grid` pixel grid spanning the image corners to corners, taken
// through model a and through model b (2 grid^2 in all), so the result is
// symmetric in a and b and covers the whole image in both. The depth of the
// simulated points does not matter: a central camera only sees directions.
// Both models must have the same image size; `grid` samples per image side.
CalibrationDistance calibrationDistance(const CameraIntrinsics& a, const CameraIntrinsics& b,
                                        int grid = 20);

}  // namespace gonio::vision
