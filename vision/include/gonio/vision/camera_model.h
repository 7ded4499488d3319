// Pinhole camera with OpenCV's five distortion coefficients (Dong 2015, eqs. 3-7).
//
// Parameter block layout used everywhere an optimiser sees the intrinsics
// (9 doubles): [fx, fy, cx, cy, k1, k2, p1, p2, k3], pixels for the first four.
// This is the paper's p_in with its k1, k2, k5 radial and k3, k4 tangential
// renamed to OpenCV's order.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>

namespace gonio::vision {

struct CameraIntrinsics {
  static constexpr int kNumParams = 9;

  int width = 0;   // pixels
  int height = 0;  // pixels
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::array<double, 5> dist{};  // k1, k2, p1, p2, k3

  std::array<double, kNumParams> params() const {
    return {fx, fy, cx, cy, dist[0], dist[1], dist[2], dist[3], dist[4]};
  }
  static CameraIntrinsics fromParams(const double* p, int width, int height) {
    CameraIntrinsics c;
    c.width = width;
    c.height = height;
    c.fx = p[0];
    c.fy = p[1];
    c.cx = p[2];
    c.cy = p[3];
    for (int i = 0; i < 5; ++i) c.dist[i] = p[4 + i];
    return c;
  }
  bool hasDistortion() const {
    for (double d : dist)
      if (d != 0.0) return true;
    return false;
  }
};

// Distorts a normalised image point (x, y) = (X/Z, Y/Z) and maps it to pixels.
// Templated for Ceres autodiff. `intr` has the 9-value layout above.
template <typename T>
inline void distortAndScale(const T* intr, const T& x, const T& y, T* uv) {
  const T& k1 = intr[4];
  const T& k2 = intr[5];
  const T& p1 = intr[6];
  const T& p2 = intr[7];
  const T& k3 = intr[8];
  const T r2 = x * x + y * y;
  const T radial = T(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
  const T xd = x * radial + T(2) * p1 * x * y + p2 * (r2 + T(2) * x * x);
  const T yd = y * radial + p1 * (r2 + T(2) * y * y) + T(2) * p2 * x * y;
  uv[0] = intr[0] * xd + intr[2];
  uv[1] = intr[1] * yd + intr[3];
}

// Projects a point given in the camera frame (mm) to pixels.
template <typename T>
inline void projectCameraPoint(const T* intr, const T* X_cam, T* uv) {
  const T x = X_cam[0] / X_cam[2];
  const T y = X_cam[1] / X_cam[2];
  distortAndScale(intr, x, y, uv);
}

// Double-precision projection with analytic Jacobians (either may be null):
//   J_point: d(u,v)/d(X_cam) 2x3,  J_intr: d(u,v)/d(intrinsics) 2x9.
Eigen::Vector2d project(const CameraIntrinsics& cam, const Eigen::Vector3d& X_cam,
                        Eigen::Matrix<double, 2, 3>* J_point = nullptr,
                        Eigen::Matrix<double, 2, 9>* J_intr = nullptr);

// Inverse of distortAndScale: pixel -> normalised undistorted point (x, y).
// Gauss-Newton on the distortion model (converges where OpenCV's fixed-point
// iteration stalls for strong barrel distortion); `max_iterations` bounds it.
Eigen::Vector2d unprojectToNormalized(const CameraIntrinsics& cam, const Eigen::Vector2d& uv,
                                      int max_iterations = 20);

}  // namespace gonio::vision
