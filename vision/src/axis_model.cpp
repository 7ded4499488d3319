#include "gonio/vision/axis_model.h"

#include <cmath>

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
  return {rvec_world_from_target[0], rvec_world_from_target[1], rvec_world_from_target[2],
          rvec_cam_from_world[0],    rvec_cam_from_world[1],    rvec_cam_from_world[2],
          t_mm,
          T_cam_from_world[0],       T_cam_from_world[1],       T_cam_from_world[2]};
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
Eigen::Matrix3d AxisModel::R_cam_from_world() const { return rotationFromRvec(rvec_cam_from_world); }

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

bool canonicalizeAxisDirection(AxisModel* m) {
  const Eigen::Vector3d a = m->axisDirectionInCamera();
  // The line of sight to the axis: if the axis is nearly perpendicular to it,
  // use "up in the image" instead.
  const Eigen::Vector3d sight = m->axisPointInCamera().normalized();
  double score = -a.dot(sight);  // > 0: a points back towards the camera
  if (std::abs(score) < 0.05) score = -a.y();
  if (score >= 0) return false;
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
