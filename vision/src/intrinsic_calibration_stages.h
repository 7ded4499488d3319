// The stages of calibrateIntrinsics() (Zhang's closed form, then a bundle
// adjustment with a robust loss, Li 2014), each with its input and output, in
// the order calibrateIntrinsics() runs them. Internal to gonio::vision;
// declared here so that the stages carrying logic can be tested on their own.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "gonio/vision/covariance.h"
#include "gonio/vision/intrinsic_calibration.h"

namespace gonio::vision::intrinsic_stages {

// A view's pose cam_from_target as [angle-axis (3), translation (3, mm)].
using PoseParams = std::array<double, 6>;

// --- 0. Input: empty when the input is usable, otherwise what is wrong.
std::string checkInput(const Target& target, const std::vector<LabeledView>& views, int width,
                       int height);
// Indices of the intrinsics the options keep constant (at 0), ascending.
std::vector<int> fixedIntrinsics(const IntrinsicCalibrationOptions& o);

// --- 1. Start: Zhang's closed form and planar PnP.
struct Start {
  bool ok = false;
  CameraIntrinsics camera;
  std::vector<PoseParams> poses;  // one per view
  bool generic = false;           // the closed form failed: a generic pinhole instead
  size_t failed_view = 0;         // with !ok: the view without a pose
};
Start closedFormStart(const Target& target, const std::vector<LabeledView>& views, int w, int h);

// --- 2. Bundle adjustment, least squares then graduated robust scales.
// The robust scales that follow the least-squares stage: halved from twice
// its RMS down to, and ending at, `scale_px`.
std::vector<double> graduatedScales(double least_squares_rms_px, double scale_px);

struct Adjustment {
  std::unique_ptr<ceres::Problem> problem;  // the last stage's, over `intr` and `poses`
  std::string error;                        // empty when the solution is usable
  int iterations = 0;                       // summed over the stages
  bool converged = true;                    // false: the last stage hit max_iterations
};
// Refines `intr` and `poses` in place; they must outlive the returned problem.
Adjustment adjustBundle(const Target& target, const std::vector<LabeledView>& views,
                        const IntrinsicCalibrationOptions& options, const std::vector<int>& fixed,
                        std::array<double, CameraIntrinsics::kNumParams>* intr,
                        std::vector<PoseParams>* poses);

std::vector<Eigen::Isometry3d> camFromTarget(const std::vector<PoseParams>& poses);

// --- 3. Residuals, RMS as cv::calibrateCamera reports it, robust weights.
struct Residuals {
  double rms_px = 0;
  std::vector<double> view_rms_px;
  std::vector<DownweightedObservation> downweighted;  // weight < 0.5
  size_t points = 0;
};
Residuals reprojectionResiduals(const Target& target, const std::vector<LabeledView>& views,
                                const RobustLossOptions& loss, const double* intr,
                                const std::vector<PoseParams>& poses);

// --- 4. M-estimator covariance (Huber 1981, sec. 7.6; Li 2014 eq. 4.16).
struct MEstimatorNormal {
  Eigen::MatrixXd H;  // sum_i a_i J_i^T J_i over the tangent columns of J
  double sigma2 = 0;  // kappa: 0 when there are no degrees of freedom left
};
// `residuals` and `J` from ceres::Problem::Evaluate without the loss, two rows
// per observation in the order they were added; `loss` may be null (least
// squares); `n_free` = J's columns.
MEstimatorNormal mEstimatorNormal(const std::vector<double>& residuals, const ceres::CRSMatrix& J,
                                  const ceres::LossFunction* loss, size_t n_points, int n_free);

// --- 5. Warnings in words.
// Largest angle between two views' target normals, degrees.
double maxNormalAngleDeg(const std::vector<Eigen::Isometry3d>& cam_from_target);
struct WarningInput {
  const CovarianceEstimate* ce = nullptr;  // over [free intrinsics, poses]
  std::vector<int> free_index;             // tangent column -> intrinsic index
  double max_normal_angle_deg = 0;
  size_t views = 0;
  size_t points = 0;
};
// Appends, in this order: rank / conditioning, parallel planes, few views,
// poorly determined focal lengths, many outliers.
void appendWarnings(const WarningInput& in, IntrinsicCalibrationResult* result);

}  // namespace gonio::vision::intrinsic_stages
