#include "gonio/vision/camera_model.h"

#include <Eigen/Dense>

namespace gonio::vision {
namespace {

// Distortion of a normalised point and its 2x2 Jacobian d(xd,yd)/d(x,y).
Eigen::Vector2d distort(const CameraIntrinsics& c, double x, double y, Eigen::Matrix2d* J) {
  const double k1 = c.dist[0], k2 = c.dist[1], p1 = c.dist[2], p2 = c.dist[3], k3 = c.dist[4];
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double dradial_dr2 = k1 + r2 * (2 * k2 + 3 * r2 * k3);
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  if (J) {
    // d r2/dx = 2x, d r2/dy = 2y
    (*J)(0, 0) = radial + x * dradial_dr2 * 2 * x + 2 * p1 * y + p2 * 6 * x;
    (*J)(0, 1) = x * dradial_dr2 * 2 * y + 2 * p1 * x + p2 * 2 * y;
    (*J)(1, 0) = y * dradial_dr2 * 2 * x + p1 * 2 * x + 2 * p2 * y;
    (*J)(1, 1) = radial + y * dradial_dr2 * 2 * y + p1 * 6 * y + 2 * p2 * x;
  }
  return {xd, yd};
}

}  // namespace

Eigen::Vector2d project(const CameraIntrinsics& c, const Eigen::Vector3d& X,
                        Eigen::Matrix<double, 2, 3>* J_point, Eigen::Matrix<double, 2, 9>* J_intr) {
  const double iz = 1.0 / X.z();
  const double x = X.x() * iz, y = X.y() * iz;
  Eigen::Matrix2d Jd;
  const Eigen::Vector2d d = distort(c, x, y, (J_point || J_intr) ? &Jd : nullptr);
  if (J_point) {
    Eigen::Matrix<double, 2, 3> Jn;  // d(x,y)/dX
    Jn << iz, 0, -x * iz, 0, iz, -y * iz;
    Eigen::Matrix2d F = Eigen::Vector2d(c.fx, c.fy).asDiagonal();
    *J_point = F * Jd * Jn;
  }
  if (J_intr) {
    const double r2 = x * x + y * y;
    J_intr->setZero();
    (*J_intr)(0, 0) = d.x();
    (*J_intr)(1, 1) = d.y();
    (*J_intr)(0, 2) = 1;
    (*J_intr)(1, 3) = 1;
    const double r4 = r2 * r2, r6 = r4 * r2;
    (*J_intr)(0, 4) = c.fx * x * r2;
    (*J_intr)(1, 4) = c.fy * y * r2;
    (*J_intr)(0, 5) = c.fx * x * r4;
    (*J_intr)(1, 5) = c.fy * y * r4;
    (*J_intr)(0, 6) = c.fx * 2 * x * y;
    (*J_intr)(1, 6) = c.fy * (r2 + 2 * y * y);
    (*J_intr)(0, 7) = c.fx * (r2 + 2 * x * x);
    (*J_intr)(1, 7) = c.fy * 2 * x * y;
    (*J_intr)(0, 8) = c.fx * x * r6;
    (*J_intr)(1, 8) = c.fy * y * r6;
  }
  return {c.fx * d.x() + c.cx, c.fy * d.y() + c.cy};
}

Eigen::Vector2d unprojectToNormalized(const CameraIntrinsics& c, const Eigen::Vector2d& uv,
                                      int max_iterations) {
  const Eigen::Vector2d target((uv.x() - c.cx) / c.fx, (uv.y() - c.cy) / c.fy);
  if (!c.hasDistortion()) return target;
  Eigen::Vector2d p = target;
  for (int i = 0; i < max_iterations; ++i) {
    Eigen::Matrix2d J;
    const Eigen::Vector2d r = distort(c, p.x(), p.y(), &J) - target;
    if (r.squaredNorm() < 1e-26) break;
    p -= J.partialPivLu().solve(r);
  }
  return p;
}

}  // namespace gonio::vision
