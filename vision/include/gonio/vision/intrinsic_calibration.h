// Intrinsic calibration from labeled views of a planar target: Zhang's closed
// form (via OpenCV) as the start, then a Ceres bundle adjustment over the 9
// intrinsics and every view's pose with a selectable robust loss (Li 2014).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "gonio/vision/camera_model.h"
#include "gonio/vision/robust_loss.h"
#include "gonio/vision/target.h"

namespace gonio::vision {

// Labeled points of one image: ids[k] is the target point id of uv[k].
struct LabeledView {
  std::string name;  // frame name, for messages
  std::vector<int> ids;
  std::vector<Eigen::Vector2d> uv;  // pixels
};

struct IntrinsicCalibrationOptions {
  RobustLossOptions loss;
  bool fix_k3 = false;          // keep k3 at 0 (weakly observed by narrow lenses)
  bool fix_tangential = false;  // keep p1 = p2 = 0
  bool fix_distortion = false;  // keep every distortion coefficient at 0
  int max_iterations = 200;     // per solver stage (least squares, then each robust scale)
  // Empty when valid, otherwise what is wrong, in words.
  std::string validate() const;
};

struct DownweightedObservation {
  int view = 0;  // index into the input views
  int id = 0;    // target point id
  double residual_px = 0;
  double weight = 1;  // robust weight in [0, 1)
};

struct IntrinsicCalibrationResult {
  bool ok = false;
  std::string error;  // why, when !ok
  CameraIntrinsics camera;
  std::vector<Eigen::Isometry3d> cam_from_target;             // one per input view
  double rms_px = 0;                                          // over all observations
  std::vector<double> view_rms_px;                            // per input view
  std::array<double, CameraIntrinsics::kNumParams> stddev{};  // 1-sigma, 0 for fixed ones
  std::vector<DownweightedObservation> downweighted;          // weight < 0.5
  std::vector<std::string> warnings;                          // poorly constrained, in words
  int iterations = 0;  // Ceres iterations summed over the solver stages
};

// Notes on the result:
// - rms_px and view_rms_px are sqrt(sum |r|^2 / number of points), as
//   cv::calibrateCamera reports them, over every observation (outliers too).
// - stddev is sqrt(diag) of the M-estimator covariance at the solution (for
//   least squares sigma^2 (J^T J)^-1 with sigma^2 = sum |r|^2 / (2 points -
//   parameters)); +infinity for an intrinsic the views do not determine (in
//   the null space of a rank-deficient Jacobian). cv::calibrateCamera divides
//   by (points - parameters) instead, so its stddevs are ~1.4x larger.
// - The start is Zhang's closed form (cv::initCameraMatrix2D) and planar PnP;
//   then least squares and, for a robust loss, a graduated scale from ~2x the
//   least-squares RMS down to options.loss.scale_px.

IntrinsicCalibrationResult calibrateIntrinsics(const Target& target,
                                               const std::vector<LabeledView>& views,
                                               int image_width, int image_height,
                                               const IntrinsicCalibrationOptions& options = {});

}  // namespace gonio::vision
