// Calibration of single-axis motion (Dong 2015, sec. 4.B): per-view poses,
// relative transforms (eq. 16), the closed form of Theorem 3 (eqs. 9-13),
// eq. 17 for the target's pose on the axis, then a bundle adjustment over
// p_out (10 values), every theta_i and optionally p_in, with a robust loss.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "gonio/vision/axis_model.h"
#include "gonio/vision/intrinsic_calibration.h"

namespace gonio::vision {

struct AxisCalibrationOptions {
  RobustLossOptions loss;
  // Intrinsics: given and fixed, given and refined, or (no intrinsics given)
  // estimated from the rotation sequence alone, as Dong 2015 does.
  std::optional<CameraIntrinsics> intrinsics;
  bool refine_intrinsics = false;  // with given intrinsics: refine them in the BA
  // Distortion terms estimated when intrinsics come from the sequence itself.
  bool fix_k3 = true;
  bool fix_tangential = false;
  int max_iterations = 200;
  // Orient the axis against chooseAxisDirection()'s rule (every angle negated):
  // the way to flip the sign on purpose.
  bool reverse_direction = false;
  std::string validate() const;
};

struct AxisCalibrationResult {
  bool ok = false;
  std::string error;
  AxisCalibration calibration;    // camera, target, axis (canonical direction)
  std::vector<double> theta_rad;  // per input view; view 0 (reference) is 0
  std::vector<double> theta_stddev_rad;
  std::vector<double> view_rms_px;
  double rms_px = 0;
  std::vector<std::string> relabeled;  // views whose corner numbering was corrected, in words
  std::vector<DownweightedObservation> downweighted;
  std::vector<std::string> warnings;  // poorly constrained, close-call sign, in words
  AxisDirectionChoice direction;      // the sign rule that oriented the axis (flip: before
                                      // reverse_direction)
  std::array<double, CameraIntrinsics::kNumParams> intrinsics_stddev{};
  double angle_range_deg = 0;  // max - min of theta over the views
  int iterations = 0;
};

// `views[0]` is the reference (angle 0). The views' corner labels may come in
// any of the target's symmetric numberings; they are made consistent here.
AxisCalibrationResult calibrateAxis(const Target& target, const std::vector<LabeledView>& views,
                                    int image_width, int image_height,
                                    const AxisCalibrationOptions& options = {});

}  // namespace gonio::vision
