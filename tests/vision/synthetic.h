// Synthetic single-axis scenes for the vision tests: exact projections of a
// target through a known camera and axis, with Gaussian noise.
#pragma once

#include <random>
#include <vector>

#include "gonio/vision/axis_model.h"
#include "gonio/vision/intrinsic_calibration.h"

namespace gonio::test {

using namespace gonio::vision;

struct Scene {
  AxisCalibration truth;
};

// Dong 2015, sec. 5.A: 640x480, f = 800, (u0, v0) = (322, 243), board 8 x 6
// inner corners with d = 30 mm, t = 200 mm, calibration angles in (0, 90) deg.
// (The paper's printed rotation vectors put the board behind the camera, so
// the poses are rebuilt: the camera faces the board at 45 deg, board normal
// 40 deg off the horizontal plane, 950 mm away.)
inline Scene dongScene() {
  Scene s;
  auto& c = s.truth.camera;
  c.width = 640;
  c.height = 480;
  c.fx = 800;
  c.fy = 800;
  c.cx = 322;
  c.cy = 243;
  s.truth.target = {Target::Type::kCheckerboard, 8, 6, 30.0};
  auto& a = s.truth.axis;
  const double beta = 40 * M_PI / 180;
  Eigen::Matrix3d R_wt;
  R_wt.col(2) = Eigen::Vector3d(-std::cos(beta), 0, -std::sin(beta));
  R_wt.col(0) = Eigen::Vector3d(0, 1, 0);
  R_wt.col(1) = R_wt.col(2).cross(R_wt.col(0));
  a.rvec_world_from_target = rvecFromRotation(R_wt);
  a.t_mm = 200;
  const Eigen::Matrix3d R45 = Rz(45 * M_PI / 180);
  const Eigen::Vector3d centre =
      R45 * (Eigen::Vector3d(200, 0, 0) + R_wt * Eigen::Vector3d(105, 75, 0));
  const Eigen::Vector3d z = R45 * R_wt.col(2);
  const Eigen::Vector3d C_w = centre - 950 * z;
  Eigen::Vector3d y = -Eigen::Vector3d::UnitZ();
  y = (y - y.dot(z) * z).normalized();
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d R_cw;
  R_cw.row(0) = x.transpose();
  R_cw.row(1) = y.transpose();
  R_cw.row(2) = z.transpose();
  a.rvec_cam_from_world = rvecFromRotation(R_cw);
  a.T_cam_from_world = -R_cw * C_w;
  return s;
}

// Board in the plane of rotation, camera looking along the axis from 650 mm
// (Dong's installation 2): the whole turn is measurable. Mild barrel distortion.
inline Scene inPlaneScene() {
  Scene s;
  auto& c = s.truth.camera;
  c.width = 640;
  c.height = 480;
  c.fx = 820;
  c.fy = 818;
  c.cx = 318;
  c.cy = 244;
  c.dist = {-0.12, 0.05, 0.0004, -0.0003, 0};
  s.truth.target = {Target::Type::kCheckerboard, 9, 6, 20.0};
  auto& a = s.truth.axis;
  // target frame: origin 70 mm from the axis, board turned so the axis falls inside it
  // (target z points away from the camera: the printed face is seen)
  a.rvec_world_from_target =
      rvecFromRotation(Rz(2.6) * Eigen::Matrix3d(Eigen::Vector3d(1, -1, -1).asDiagonal()));
  a.t_mm = 70;
  // camera 600 mm above the plane looking down -Z_w, slightly tilted
  Eigen::Matrix3d R_cw = Eigen::Vector3d(1, -1, -1).asDiagonal();
  R_cw = Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitX()).toRotationMatrix() * R_cw;
  a.rvec_cam_from_world = rvecFromRotation(R_cw);
  a.T_cam_from_world = -R_cw * Eigen::Vector3d(10, -5, 650);
  return s;
}

// A rudder seen obliquely: axis vertical in the image, board on the surface,
// camera 700 mm away, 35 deg off the surface normal. Distortion on.
inline Scene obliqueScene() {
  Scene s;
  auto& c = s.truth.camera;
  c.width = 640;
  c.height = 480;
  c.fx = 760;
  c.fy = 760;
  c.cx = 325;
  c.cy = 236;
  c.dist = {-0.2, 0.08, 0.0, 0.0, 0};
  s.truth.target = {Target::Type::kCheckerboard, 9, 6, 25.0};
  auto& a = s.truth.axis;
  // Board plane contains the axis direction (a flat plate on the hinge line):
  // target x along the surface away from the hinge, target y along -Z_w.
  Eigen::Matrix3d R_wt;
  R_wt.col(0) = Eigen::Vector3d(1, 0, 0);
  R_wt.col(1) = Eigen::Vector3d(0, 0, -1);
  R_wt.col(2) = R_wt.col(0).cross(R_wt.col(1));
  a.rvec_world_from_target = rvecFromRotation(R_wt);
  a.t_mm = 40;
  // Camera looks along -Y_w rotated by 35 deg about Z_w, axis up in the image.
  Eigen::Matrix3d R_wc;  // columns: camera axes in world (x = X_w, y = -Z_w, z = Y_w)
  R_wc.col(0) = Eigen::Vector3d(1, 0, 0);
  R_wc.col(1) = Eigen::Vector3d(0, 0, -1);
  R_wc.col(2) = Eigen::Vector3d(0, 1, 0);
  R_wc = Eigen::AngleAxisd(-35 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R_wc;
  const Eigen::Vector3d board_centre(40 + 100, 0, -62.5);
  const Eigen::Vector3d C_w = board_centre - 700 * R_wc.col(2);
  const Eigen::Matrix3d R_cw = R_wc.transpose();
  a.rvec_cam_from_world = rvecFromRotation(R_cw);
  a.T_cam_from_world = -R_cw * C_w;
  return s;
}

// Exact projections of every target point at theta; false if any point is
// behind the camera or outside the image.
inline bool projectAll(const AxisCalibration& c, double theta, std::vector<Eigen::Vector2d>* uv) {
  const Eigen::Isometry3d T = c.axis.camFromTarget(theta);
  uv->clear();
  bool inside = true;
  for (int i = 0; i < c.target.numPoints(); ++i) {
    const Eigen::Vector3d Xc = T * c.target.point(i);
    if (Xc.z() <= 0) return false;
    const Eigen::Vector2d p = project(c.camera, Xc);
    if (p.x() < 0 || p.y() < 0 || p.x() > c.camera.width - 1 || p.y() > c.camera.height - 1)
      inside = false;
    uv->push_back(p);
  }
  return inside;
}

inline LabeledView noisyView(const AxisCalibration& c, double theta, double sigma,
                             std::mt19937_64& rng, const std::string& name) {
  std::normal_distribution<double> n(0, sigma);
  std::vector<Eigen::Vector2d> uv;
  projectAll(c, theta, &uv);
  LabeledView v;
  v.name = name;
  for (int i = 0; i < static_cast<int>(uv.size()); ++i) {
    v.ids.push_back(i);
    v.uv.push_back(uv[i] + Eigen::Vector2d(n(rng), n(rng)));
  }
  return v;
}

}  // namespace gonio::test
