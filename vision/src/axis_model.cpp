#include "gonio/vision/axis_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "gonio/base/units.h"

namespace gonio::vision {

Eigen::Matrix3d rotationFromRvec(const Eigen::Vector3d& rvec) {
  const double angle = rvec.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rvec / angle).toRotationMatrix();
}

Eigen::Vector3d rvecFromRotation(const Eigen::Matrix3d& R) {
  double rvec[3];
  const Eigen::Matrix<double, 3, 3, Eigen::ColMajor> Rc = R;
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(Rc.data()), rvec);
  return {rvec[0], rvec[1], rvec[2]};
}

std::array<double, AxisModel::kNumParams> AxisModel::params() const {
  return {rvec_world_from_target[0],
          rvec_world_from_target[1],
          rvec_world_from_target[2],
          rvec_cam_from_world[0],
          rvec_cam_from_world[1],
          rvec_cam_from_world[2],
          t_mm,
          T_cam_from_world[0],
          T_cam_from_world[1],
          T_cam_from_world[2]};
}

AxisModel AxisModel::fromParams(const double* p) {
  AxisModel m;
  m.rvec_world_from_target = {p[0], p[1], p[2]};
  m.rvec_cam_from_world = {p[3], p[4], p[5]};
  m.t_mm = p[6];
  m.T_cam_from_world = {p[7], p[8], p[9]};
  return m;
}

Eigen::Matrix3d AxisModel::R_world_from_target() const {
  return rotationFromRvec(rvec_world_from_target);
}
Eigen::Matrix3d AxisModel::R_cam_from_world() const {
  return rotationFromRvec(rvec_cam_from_world);
}

Eigen::Isometry3d AxisModel::camFromTarget(double theta) const {
  Eigen::Isometry3d cam_from_target = Eigen::Isometry3d::Identity();
  const Eigen::Matrix3d Rcw = R_cam_from_world();
  cam_from_target.linear() = Rcw * Rz(theta) * R_world_from_target();
  cam_from_target.translation() = Rcw * Rz(theta) * Eigen::Vector3d(t_mm, 0, 0) + T_cam_from_world;
  return cam_from_target;
}

AxisModel flippedAxisDirection(const AxisModel& m) {
  // Flip Z_w (and Y_w, to stay right-handed): X_w' = diag(1,-1,-1) X_w; the
  // target origin stays at (t, 0, 0) and every angle changes sign.
  const Eigen::Matrix3d F = Eigen::Vector3d(1, -1, -1).asDiagonal();
  AxisModel f = m;
  f.rvec_cam_from_world = rvecFromRotation(m.R_cam_from_world() * F);
  f.rvec_world_from_target = rvecFromRotation(F * m.R_world_from_target());
  return f;
}

namespace {

using gonio::base::kDeg;

// The in-image-plane decision value: a's component along the image's up-right
// diagonal (x right, y down); the tie (exactly on the diagonal) goes right.
bool inImagePositive(const Eigen::Vector3d& a) {
  const double d = a.x() - a.y();
  return d > 0 || (d == 0 && a.x() > 0);
}

const char* directionWords(AxisDirectionRule rule) {
  switch (rule) {
    case AxisDirectionRule::kTowardsCamera:
      return "towards the camera";
    case AxisDirectionRule::kUpInImage:
      return "up in the image";
    case AxisDirectionRule::kRightInImage:
      return "right in the image";
  }
  return "?";
}

// The words of a close call: `margin_deg` from `boundary`, decided by `rule`.
std::string closeCallText(double margin_deg, const char* boundary, AxisDirectionRule rule) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f", margin_deg);
  return std::string("the sign of the angle is a close call: the axis is ") + buf + " deg from " +
         boundary + ", where the sign rule changes its choice; it was oriented " +
         directionWords(rule) + " (rule " + axisDirectionRuleName(rule) +
         "), and another calibration of this rig may choose the other sign";
}

}  // namespace

const char* axisDirectionRuleName(AxisDirectionRule rule) {
  switch (rule) {
    case AxisDirectionRule::kTowardsCamera:
      return "towards_camera";
    case AxisDirectionRule::kUpInImage:
      return "up_in_image";
    case AxisDirectionRule::kRightInImage:
      return "right_in_image";
  }
  return "?";
}

std::optional<AxisDirectionRule> parseAxisDirectionRule(const std::string& name) {
  for (auto r : {AxisDirectionRule::kTowardsCamera, AxisDirectionRule::kUpInImage,
                 AxisDirectionRule::kRightInImage})
    if (name == axisDirectionRuleName(r)) return r;
  return std::nullopt;
}

bool followsAxisDirectionRule(const Eigen::Vector3d& a, AxisDirectionRule rule) {
  return rule == AxisDirectionRule::kTowardsCamera ? a.z() < 0 : inImagePositive(a);
}

AxisDirectionChoice chooseAxisDirection(const Eigen::Vector3d& direction) {
  const Eigen::Vector3d a = direction.normalized();
  // Angles of a out of the image plane and from the diagonal plane a.x = a.y.
  const double out_of_plane_deg = std::asin(std::min(1.0, std::abs(a.z()))) / kDeg;
  const double from_diagonal_deg =
      std::asin(std::min(1.0, std::abs(a.x() - a.y()) / M_SQRT2)) / kDeg;
  AxisDirectionChoice c;
  if (out_of_plane_deg >= kAxisOutOfImagePlaneDeg) {
    c.rule = AxisDirectionRule::kTowardsCamera;
  } else {
    c.rule = std::abs(a.y()) >= std::abs(a.x()) ? AxisDirectionRule::kUpInImage
                                                : AxisDirectionRule::kRightInImage;
  }
  c.flip = !followsAxisDirectionRule(a, c.rule);
  // Close calls: near the diagonal while in the image-plane branch, or near
  // the branch boundary where the two branches pick opposite signs.
  const bool branches_disagree = (a.z() < 0) != inImagePositive(a);
  if (c.rule != AxisDirectionRule::kTowardsCamera && from_diagonal_deg < kAxisDirectionCloseCallDeg)
    c.close_call =
        closeCallText(from_diagonal_deg, "the image's up-left/down-right diagonal", c.rule);
  else if (branches_disagree &&
           std::abs(out_of_plane_deg - kAxisOutOfImagePlaneDeg) < kAxisDirectionCloseCallDeg)
    c.close_call = closeCallText(
        std::abs(out_of_plane_deg - kAxisOutOfImagePlaneDeg),
        (std::to_string(static_cast<int>(kAxisOutOfImagePlaneDeg)) + " deg out of the image plane")
            .c_str(),
        c.rule);
  return c;
}

bool canonicalizeAxisDirection(AxisModel* m) {
  if (!chooseAxisDirection(m->axisDirectionInCamera()).flip) return false;
  *m = flippedAxisDirection(*m);
  return true;
}

double wrapAngle(double a) {
  a = std::fmod(a, 2 * M_PI);
  if (a <= -M_PI) a += 2 * M_PI;
  if (a > M_PI) a -= 2 * M_PI;
  return a;
}

}  // namespace gonio::vision
