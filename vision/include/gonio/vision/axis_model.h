// Single-axis motion model (Dong 2015, sec. 4.A, eqs. 14-15).
//
// World frame: rotation axis = Z_w, origin on the axis, chosen so that the
// reference target's origin is at T_world_from_target = (t, 0, 0).
//   X_w(theta) = Rz(theta) (R_world_from_target X_t + (t, 0, 0))
//   X_cam      = R_cam_from_world X_w(theta) + T_cam_from_world
// p_out layout (10 doubles): [rvec_world_from_target (3), rvec_cam_from_world (3),
//                             t_mm, T_cam_from_world (3, mm)]
// Z_w's sign follows chooseAxisDirection(): towards the camera (positive theta
// counter-clockwise as seen from it) unless the axis is nearly in the image
// plane, then up (or right) in the image.
#pragma once

#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "gonio/vision/camera_model.h"
#include "gonio/vision/target.h"

namespace gonio::vision {

struct AxisModel {
  static constexpr int kNumParams = 10;

  Eigen::Vector3d rvec_world_from_target = Eigen::Vector3d::Zero();
  Eigen::Vector3d rvec_cam_from_world = Eigen::Vector3d::Zero();
  double t_mm = 0.0;
  Eigen::Vector3d T_cam_from_world = Eigen::Vector3d::Zero();

  std::array<double, kNumParams> params() const;
  static AxisModel fromParams(const double* p);

  Eigen::Matrix3d R_world_from_target() const;
  Eigen::Matrix3d R_cam_from_world() const;
  // The axis in the camera frame: unit direction (Z_w) and the world origin.
  Eigen::Vector3d axisDirectionInCamera() const { return R_cam_from_world().col(2); }
  Eigen::Vector3d axisPointInCamera() const { return T_cam_from_world; }
  // Target point in the world frame at theta = 0.
  Eigen::Vector3d targetPointInWorld(const Eigen::Vector3d& X_target) const {
    return R_world_from_target() * X_target + Eigen::Vector3d(t_mm, 0, 0);
  }
  // Camera-from-target pose of the target turned by theta (radians).
  Eigen::Isometry3d camFromTarget(double theta_rad) const;
};

// Everything needed to turn image points into an angle. Self-contained.
struct AxisCalibration {
  static constexpr int kNumParams = CameraIntrinsics::kNumParams + AxisModel::kNumParams;  // 19

  CameraIntrinsics camera;
  Target target;
  AxisModel axis;
  // Covariance of [intrinsics (9), p_out (10)] from the calibration's bundle
  // adjustment (zero rows/columns for parameters it kept fixed; all zero if
  // unknown). Units: pixels, mm and radians as in the parameter layouts. The
  // angle estimator propagates it into every angle's sigma.
  Eigen::Matrix<double, kNumParams, kNumParams> covariance =
      Eigen::Matrix<double, kNumParams, kNumParams>::Zero();
  // Reprojection RMS of the calibration's own fit, per point (2-D), pixels:
  // the corner noise the calibration saw. A frame whose residuals are far
  // above it no longer fits the calibration (camera moved). 0 = unknown.
  double rms_px = 0;
};

// Projection of a target point X_t (3 values, z = 0) at angle theta (radians);
// templated for Ceres autodiff. `intr` has the CameraIntrinsics layout,
// `pout` the AxisModel layout.
template <typename T>
inline void projectAxisPoint(const T* intr, const T* pout, const T& theta, const T* X_t, T* uv) {
  T X_w0[3];
  ceres::AngleAxisRotatePoint(pout, X_t, X_w0);
  X_w0[0] += pout[6];
  const T c = cos(theta), s = sin(theta);
  const T X_w[3] = {c * X_w0[0] - s * X_w0[1], s * X_w0[0] + c * X_w0[1], X_w0[2]};
  T X_c[3];
  ceres::AngleAxisRotatePoint(pout + 3, X_w, X_c);
  X_c[0] += pout[7];
  X_c[1] += pout[8];
  X_c[2] += pout[9];
  projectCameraPoint(intr, X_c, uv);
}

Eigen::Matrix3d rotationFromRvec(const Eigen::Vector3d& rvec);
Eigen::Vector3d rvecFromRotation(const Eigen::Matrix3d& R);
inline Eigen::Matrix3d Rz(double theta) {
  return Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// The sign convention: which of the two directions of the axis line is +Z_w
// (positive angles turn counter-clockwise looking against it, right-hand
// rule). It depends only on the axis direction a in camera coordinates, so it
// is the same for every labeling of a symmetric board and every reference
// view, i.e. one sign per rig (README, "The sign of the angle"):
//   |a.z| >= sin 20 deg (the axis at least 20 deg out of the image plane):
//       towards the camera, a.z < 0 (counter-clockwise as seen from the camera);
//   otherwise (nearly in the image plane): a.x - a.y > 0, i.e. up in the image
//       (a.y < 0) or, within 45 deg of horizontal, right (a.x > 0); the
//       boundary is the up-left / down-right diagonal.
enum class AxisDirectionRule { kTowardsCamera, kUpInImage, kRightInImage };

inline constexpr double kAxisOutOfImagePlaneDeg = 20;    // the branch boundary
inline constexpr double kAxisDirectionCloseCallDeg = 3;  // margin for a warning

struct AxisDirectionChoice {
  AxisDirectionRule rule = AxisDirectionRule::kTowardsCamera;  // the rule that decided
  bool flip = false;  // a must be reversed to follow the rule
  // Non-empty when a differs by less than kAxisDirectionCloseCallDeg from a
  // direction where the rule would pick the other sign: says which way it
  // went and how to force it.
  std::string close_call;
};

// The choice for axis direction `a` (camera coordinates, any length > 0).
AxisDirectionChoice chooseAxisDirection(const Eigen::Vector3d& a);
// "towards_camera", "up_in_image", "right_in_image" (the calibration file's words).
const char* axisDirectionRuleName(AxisDirectionRule rule);
std::optional<AxisDirectionRule> parseAxisDirectionRule(const std::string& name);
// Whether direction `a` satisfies `rule`'s inequality (a.z < 0, a.y < 0 or
// a.x > 0 with a.x - a.y > 0).
bool followsAxisDirectionRule(const Eigen::Vector3d& a, AxisDirectionRule rule);

// Re-expresses the model so that Z_w follows chooseAxisDirection() (flipping
// Z_w negates every angle); returns true if it flipped.
bool canonicalizeAxisDirection(AxisModel* axis);
// The same geometry with Z_w reversed (every angle negated).
AxisModel flippedAxisDirection(const AxisModel& axis);

// Wraps an angle in radians to (-pi, pi].
double wrapAngle(double a);

}  // namespace gonio::vision
