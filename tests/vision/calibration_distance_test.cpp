#include "gonio/vision/calibration_distance.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace gonio::vision;

namespace {

CameraIntrinsics pinhole(double fx, double fy, double cx = 319.5, double cy = 239.5) {
  CameraIntrinsics c;
  c.width = 640;
  c.height = 480;
  c.fx = fx;
  c.fy = fy;
  c.cx = cx;
  c.cy = cy;
  return c;
}

CameraIntrinsics distorted() {
  CameraIntrinsics c = pinhole(810, 805, 321.5, 242.5);
  c.dist = {-0.28, 0.11, 0.0012, -0.0008, -0.02};
  return c;
}

}  // namespace

TEST(CalibrationDistance, ZeroForIdenticalModels) {
  for (const auto& c : {pinhole(800, 800), distorted()}) {
    const auto d = calibrationDistance(c, c);
    ASSERT_TRUE(d.ok) << d.error;
    EXPECT_EQ(d.max_px, 0.0);
    EXPECT_EQ(d.mean_px, 0.0);
    EXPECT_EQ(d.samples, 2 * 20 * 20);
  }
}

TEST(CalibrationDistance, PrincipalPointShiftIsThatShiftEverywhere) {
  // u = fx xd + cx: moving cx by 2 px moves every line of sight by 2 px.
  CameraIntrinsics a = distorted(), b = a;
  b.cx += 2.0;
  const auto d = calibrationDistance(a, b);
  ASSERT_TRUE(d.ok) << d.error;
  EXPECT_NEAR(d.max_px, 2.0, 1e-9);
  EXPECT_NEAR(d.mean_px, 2.0, 1e-9);
}

TEST(CalibrationDistance, FocalChangeMatchesHandComputation) {
  // Pinholes with the same principal point: a line of sight x = X/Z lands at
  // fx x + cx. Through a's grid the image corner (0, 0) is x = -319.5 / 800,
  // y = -239.5 / 800, and b moves it by (10 x, 8 y); b's own grid reaches only
  // x = 319.5 / 810, a smaller distance. So D-bar = |(10 * 319.5, 8 * 239.5)| / 800.
  const auto d = calibrationDistance(pinhole(800, 800), pinhole(810, 808));
  ASSERT_TRUE(d.ok) << d.error;
  EXPECT_NEAR(d.max_px, std::hypot(10 * 319.5, 8 * 239.5) / 800, 1e-9);
  EXPECT_GT(d.mean_px, 0);
  EXPECT_LT(d.mean_px, d.max_px);
}

TEST(CalibrationDistance, IsSymmetric) {
  CameraIntrinsics a = distorted(), b = distorted();
  b.fx += 3;
  b.cy -= 1.5;
  b.dist[0] += 0.01;
  b.dist[3] += 0.0004;
  const auto ab = calibrationDistance(a, b), ba = calibrationDistance(b, a);
  ASSERT_TRUE(ab.ok && ba.ok);
  EXPECT_GT(ab.max_px, 0.5);
  EXPECT_NEAR(ab.max_px, ba.max_px, 1e-12);
  EXPECT_NEAR(ab.mean_px, ba.mean_px, 1e-12);
}

TEST(CalibrationDistance, GrowsWithFocalChange) {
  const CameraIntrinsics a = distorted();
  double previous = 0;
  for (double df : {0.1, 0.5, 1.0, 2.0, 5.0, 10.0}) {
    CameraIntrinsics b = a;
    b.fx += df;
    b.fy += df;
    const auto d = calibrationDistance(a, b);
    ASSERT_TRUE(d.ok);
    EXPECT_GT(d.max_px, previous) << "df = " << df;
    // Bounded by df times the largest |x|, |y| of a line of sight in the image
    // (< 0.6 for this lens), so well below df.
    EXPECT_LT(d.max_px, df);
    previous = d.max_px;
  }
}

TEST(CalibrationDistance, DistortionChangeIsSeenAtTheEdges) {
  // Only k1 differs: the centre does not move, so the mean is far below the max.
  CameraIntrinsics a = distorted(), b = a;
  b.dist[0] += 0.01;
  const auto d = calibrationDistance(a, b);
  ASSERT_TRUE(d.ok);
  EXPECT_GT(d.max_px, 0.5);
  EXPECT_LT(d.mean_px, 0.5 * d.max_px);
}

TEST(CalibrationDistance, DifferentImageSizesAreAnError) {
  CameraIntrinsics a = distorted(), b = a;
  b.width = 1280;
  b.height = 960;
  const auto d = calibrationDistance(a, b);
  EXPECT_FALSE(d.ok);
  EXPECT_NE(d.error.find("different image sizes"), std::string::npos) << d.error;
  EXPECT_TRUE(std::isinf(d.max_px));
}

TEST(CalibrationDistance, BadInputIsAnError) {
  const CameraIntrinsics a = distorted();
  EXPECT_FALSE(calibrationDistance(a, a, 1).ok);
  CameraIntrinsics b = a;
  b.fx = 0;
  EXPECT_FALSE(calibrationDistance(a, b).ok);
  b = a;
  b.dist[1] = std::nan("");
  const auto d = calibrationDistance(b, a);
  EXPECT_FALSE(d.ok);
  EXPECT_NE(d.error.find("camera a"), std::string::npos) << d.error;
  EXPECT_FALSE(calibrationDistance(CameraIntrinsics{}, CameraIntrinsics{}).ok);
}
