// The stages of calibrateAxis() (Dong 2015, sec. 4.B), each with its input and
// output, in the order calibrateAxis() runs them. Internal to gonio::vision;
// declared here so that the stages carrying logic can be tested on their own.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "gonio/vision/axis_calibration.h"
#include "gonio/vision/covariance.h"

namespace gonio::vision::axis_stages {

// Camera-from-target pose of one view.
struct Pose {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

// --- 0. Input: empty when the input is usable, otherwise what is wrong.
std::string checkAxisInput(const Target& target, const std::vector<LabeledView>& views, int width,
                           int height, const AxisCalibrationOptions& options);

// --- 1. Intrinsics (given, or estimated from the sequence) and per-view poses.
struct CameraAndPoses {
  std::string error;  // empty on success
  CameraIntrinsics camera;
  bool estimated = false;             // the intrinsics come from the sequence itself
  std::vector<std::string> warnings;  // of the intrinsic calibration, in words
  std::vector<Pose> poses;            // one per view (planar PnP, refined)
};
CameraAndPoses intrinsicsAndPoses(const Target& target, const std::vector<LabeledView>& views,
                                  int width, int height, const AxisCalibrationOptions& options);

// --- 2. Consistent corner numbering.
// Planar isometry of the target frame that a relabeling applies: X' = A X + b
// with A extended to a proper 3-D rotation (a mirrored numbering is the board
// turned over).
Eigen::Isometry3d relabelingTransform(const Target& target, const std::vector<int>& map);

struct Renumbering {
  std::string error;          // empty on success
  std::vector<int> symmetry;  // per view: index into target.symmetries(); 0 = as labeled
  std::vector<Pose> poses;    // the poses of the renumbered views
  double max_turn_rad = 0;    // largest turn of a view from the reference
};
// For each view the numbering whose motion from the reference (poses[0]) is a
// rotation about one common axis. An error when every view has a numbering
// (the board seen from the same face) turning it by less than 3 deg.
Renumbering consistentNumbering(const Target& target, const std::vector<Pose>& poses);
// Applies `r` to the views' ids; returns, in words, the views it renumbered.
std::vector<std::string> renumberViews(const Target& target, const Renumbering& r,
                                       std::vector<LabeledView>* views);

// --- 3. Closed form.
// Theorem 3 (Dong 2015, eqs. 8-13) for one relative transform [R_ba, T_ba]
// (target i <- reference target): R_ac (world -> reference target frame,
// columns r1 r2 r3), t > 0 and theta; false when degenerate.
bool theorem3(const Eigen::Matrix3d& R_ba, const Eigen::Vector3d& T_ba, Eigen::Matrix3d* R_ac,
              double* t, double* theta);

struct ClosedForm {
  bool ok = false;            // false: degenerate for these views
  AxisModel axis;             // p_out, in the raw (not yet canonical) form
  std::vector<double> theta;  // per view; theta[0] = 0
};
// Theorem 3 on the best-conditioned relative transform, eq. 17 for the world
// frame, then every theta_i from its relative rotation about the common axis.
ClosedForm closedFormAxis(const std::vector<Pose>& poses);

// --- 4. Bundle adjustment over p_out, theta_1..m and (optionally) p_in.
// The parameter blocks; the problem refers to them, so they must not move.
struct AxisParameters {
  std::array<double, CameraIntrinsics::kNumParams> intr{};
  std::array<double, AxisModel::kNumParams> pout{};
  std::vector<double> theta;
};

// Which intrinsics the adjustment moves.
struct IntrinsicsFreedom {
  bool free = false;       // false: all 9 held at their given values
  std::vector<int> fixed;  // with free: the indices held (k3 = 8, p1 p2 = 6 7)
  bool isFree(int c) const;
};
IntrinsicsFreedom intrinsicsFreedom(bool estimated, const AxisCalibrationOptions& options);

struct BundleAdjustment {
  ceres::Problem problem;
  std::vector<std::pair<size_t, size_t>> observations;  // (view, k) of each residual block
  IntrinsicsFreedom freedom;
  std::string error;  // empty when the solution is usable
  int iterations = 0;
};
// Builds the problem over `params` and solves it into `params`; `ba` must
// outlive every later use of `params` by the covariance stage.
void adjustBundle(const Target& target, const std::vector<LabeledView>& views,
                  const AxisCalibrationOptions& options, const IntrinsicsFreedom& freedom,
                  AxisParameters* params, BundleAdjustment* ba);

// --- 5. Residuals and robust weights at the solution.
struct AxisResiduals {
  std::vector<double> view_rms_px;
  double rms_px = 0;
  size_t observations = 0;
  std::vector<DownweightedObservation> downweighted;
};
AxisResiduals axisResiduals(const Target& target, const std::vector<LabeledView>& views,
                            const RobustLossOptions& loss, const AxisParameters& params);

// --- 6. Covariance of [intrinsics, p_out, theta_1..m-1] (Li 2014, ch. 3).
struct AxisCovariance {
  Eigen::Matrix<double, AxisCalibration::kNumParams, AxisCalibration::kNumParams> covariance =
      Eigen::Matrix<double, AxisCalibration::kNumParams, AxisCalibration::kNumParams>::Zero();
  std::vector<double> theta_stddev_rad;  // per view; 0 for the reference
  std::array<double, CameraIntrinsics::kNumParams> intrinsics_stddev{};
  std::string warning;  // poorly constrained, in words; empty when well determined
};
AxisCovariance axisCovariance(size_t observations, AxisParameters* params, BundleAdjustment* ba);
// In words: the views leave a direction of the parameters undetermined; names
// the weakest direction's largest components. `cols`: the normal matrix's
// columns in the 19 + theta layout.
std::string poorlyConstrainedWarning(const CovarianceEstimate& ce, const std::vector<int>& cols);

// --- 7. Canonical form of the solved p_out.
struct CanonicalForm {
  AxisModel axis;
  std::vector<double> theta;  // negated if the axis was flipped, wrapped to (-pi, pi]
  Eigen::Matrix<double, AxisCalibration::kNumParams, AxisCalibration::kNumParams> covariance;
  AxisDirectionChoice direction;  // before reverse_direction
  std::string warning;            // close-call sign, in words; empty otherwise
};
// t > 0 (else the world turned by pi about Z_w, which keeps every angle) and
// Z_w as chooseAxisDirection() says, or against it with reverse_direction
// (else flipped, negating the angles); the covariance goes along.
CanonicalForm canonicalForm(const std::array<double, AxisModel::kNumParams>& pout,
                            bool reverse_direction, std::vector<double> theta,
                            const Eigen::Matrix<double, AxisCalibration::kNumParams,
                                                AxisCalibration::kNumParams>& covariance);

}  // namespace gonio::vision::axis_stages
