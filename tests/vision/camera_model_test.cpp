#include "gonio/vision/camera_model.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include "gonio/vision/axis_model.h"

using namespace gonio::vision;

namespace {
CameraIntrinsics distortedCamera() {
  CameraIntrinsics c;
  c.width = 640;
  c.height = 480;
  c.fx = 810;
  c.fy = 805;
  c.cx = 321.5;
  c.cy = 242.5;
  c.dist = {-0.28, 0.11, 0.0012, -0.0008, -0.02};
  return c;
}
}  // namespace

TEST(CameraModel, ProjectionMatchesOpenCV) {
  const CameraIntrinsics c = distortedCamera();
  std::vector<cv::Point3d> pts;
  for (double x = -200; x <= 200; x += 50)
    for (double y = -150; y <= 150; y += 50) pts.emplace_back(x, y, 600 + x * 0.3);
  cv::Mat K = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  cv::Mat D(1, 5, CV_64F, const_cast<double*>(c.dist.data()));
  std::vector<cv::Point2d> ref;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D, ref);
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector2d uv = project(c, {pts[i].x, pts[i].y, pts[i].z});
    EXPECT_NEAR(uv.x(), ref[i].x, 1e-9);
    EXPECT_NEAR(uv.y(), ref[i].y, 1e-9);
  }
}

TEST(CameraModel, AnalyticJacobiansMatchAutodiff) {
  using J = ceres::Jet<double, 12>;
  const CameraIntrinsics c = distortedCamera();
  const auto p = c.params();
  const Eigen::Vector3d X(120, -80, 700);
  Eigen::Matrix<double, 2, 3> Jp;
  Eigen::Matrix<double, 2, 9> Ji;
  project(c, X, &Jp, &Ji);
  J intr[9], Xj[3], uv[2];
  for (int i = 0; i < 9; ++i) intr[i] = J(p[i], i);
  for (int i = 0; i < 3; ++i) Xj[i] = J(X[i], 9 + i);
  projectCameraPoint(intr, Xj, uv);
  for (int r = 0; r < 2; ++r) {
    for (int i = 0; i < 9; ++i) EXPECT_NEAR(Ji(r, i), uv[r].v[i], 1e-9 * (1 + std::abs(Ji(r, i))));
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(Jp(r, i), uv[r].v[9 + i], 1e-9);
  }
}

TEST(CameraModel, UnprojectInvertsProjectUnderStrongDistortion) {
  const CameraIntrinsics c = distortedCamera();
  for (double u = 0; u <= 640; u += 80)
    for (double v = 0; v <= 480; v += 80) {
      const Eigen::Vector2d n = unprojectToNormalized(c, {u, v});
      const Eigen::Vector2d back = project(c, {n.x(), n.y(), 1.0});
      EXPECT_NEAR(back.x(), u, 1e-7);
      EXPECT_NEAR(back.y(), v, 1e-7);
    }
}

TEST(AxisModel, TemplatedProjectionMatchesPoseComposition) {
  AxisModel m;
  m.rvec_world_from_target = {-0.2917, 0.4050, -0.2588};
  m.rvec_cam_from_world = {-2.2163, 1.0434, -0.0574};
  m.t_mm = 200;
  m.T_cam_from_world = {30, 540, -440};
  const CameraIntrinsics c = distortedCamera();
  const auto ip = c.params();
  const auto pp = m.params();
  const double theta = 0.7;
  const Eigen::Isometry3d T = m.camFromTarget(theta);
  for (int i = 0; i < 5; ++i) {
    const double Xt[3] = {30.0 * i, 15.0 * i, 0};
    double uv[2];
    projectAxisPoint(ip.data(), pp.data(), theta, Xt, uv);
    const Eigen::Vector2d ref = project(c, T * Eigen::Vector3d(Xt[0], Xt[1], 0));
    EXPECT_NEAR(uv[0], ref.x(), 1e-9);
    EXPECT_NEAR(uv[1], ref.y(), 1e-9);
  }
}

TEST(AxisModel, CanonicalDirectionNegatesAnglesAndKeepsGeometry) {
  AxisModel m;
  m.rvec_world_from_target = {0.1, 0.2, 0.3};
  m.rvec_cam_from_world = {0.0, 0.0, 0.0};  // Z_w along +z_cam: away from the camera
  m.t_mm = 100;
  m.T_cam_from_world = {0, 0, 800};
  const AxisModel before = m;
  ASSERT_TRUE(canonicalizeAxisDirection(&m));
  EXPECT_LT(m.axisDirectionInCamera().z(), 0);
  for (double th : {0.0, 0.4, -1.2}) {
    const Eigen::Isometry3d a = before.camFromTarget(th), b = m.camFromTarget(-th);
    EXPECT_LT((a.matrix() - b.matrix()).norm(), 1e-9);
  }
  EXPECT_FALSE(canonicalizeAxisDirection(&m));
}
