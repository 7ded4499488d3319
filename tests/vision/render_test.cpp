#include "gonio/vision/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

using namespace gonio::vision;

namespace {

CameraIntrinsics camera(bool distorted) {
  CameraIntrinsics c;
  c.width = 640;
  c.height = 480;
  c.fx = 800;
  c.fy = 800;
  c.cx = 319.5;
  c.cy = 239.5;
  if (distorted) c.dist = {-0.25, 0.08, 0.001, -0.0007, -0.01};
  return c;
}

Target board() { return Target{Target::Type::kCheckerboard, 9, 6, 20.0}; }

// Board centred in front of the camera, tilted by `tilt_deg` about the target's x axis.
Eigen::Isometry3d pose(double tilt_deg = 0, double distance_mm = 600, double yaw_deg = 0) {
  const Target t = board();
  const Eigen::Vector3d centre((t.cols - 1) * t.square_mm / 2, (t.rows - 1) * t.square_mm / 2, 0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(tilt_deg * M_PI / 180, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(0, 0, distance_mm) - T.linear() * centre;
  return T;
}

RenderOptions clean() {
  RenderOptions o;
  o.noise_sigma_grey = 0;
  o.blur_sigma_px = 0.8;
  return o;
}

double meanIn(const cv::Mat& img, cv::Rect r) { return cv::mean(img(r))[0]; }

// Pixel value at the projection of a target-frame point.
double greyAt(const RenderedFrame& f, const CameraIntrinsics& c, const Eigen::Isometry3d& T,
              double x_mm, double y_mm) {
  const Eigen::Vector2d uv = project(c, T * Eigen::Vector3d(x_mm, y_mm, 0));
  return f.image.at<uchar>(cvRound(uv.y()), cvRound(uv.x()));
}

}  // namespace

TEST(Render, ImageHasCameraSizeAndType) {
  const RenderedFrame f = renderTarget(camera(false), board(), pose());
  EXPECT_EQ(f.image.cols, 640);
  EXPECT_EQ(f.image.rows, 480);
  EXPECT_EQ(f.image.type(), CV_8UC1);
  EXPECT_EQ(f.truth_uv.size(), 54u);
  EXPECT_EQ(f.visible.size(), 54u);
}

TEST(Render, TopLeftSquareIsBlackAndColoursAlternate) {
  const CameraIntrinsics c = camera(false);
  const Eigen::Isometry3d T = pose();
  const RenderedFrame f = renderTarget(c, board(), T, clean());
  EXPECT_LT(greyAt(f, c, T, -10, -10), 50);  // square (-1,-1): black
  EXPECT_GT(greyAt(f, c, T, 10, -10), 200);  // its right neighbour: white
  EXPECT_GT(greyAt(f, c, T, -10, 10), 200);  // its lower neighbour: white
  EXPECT_LT(greyAt(f, c, T, 10, 10), 50);    // diagonal: black
  EXPECT_GT(greyAt(f, c, T, -30, 50), 200);  // paper margin: white
}

// The rendered saddle points sit where project() says: OpenCV's cornerSubPix, started
// 0.4 px away, converges to the truth within its own error (~0.035 px RMS on these
// images, see bench/README.md; a half-pixel or supersampling offset would show as a
// 0.1-0.5 px bias).
TEST(Render, TruthMatchesCornersInDistortedObliqueImage) {
  const CameraIntrinsics c = camera(true);
  const Eigen::Isometry3d T = pose(35, 450, 20);
  const RenderedFrame f = renderTarget(c, board(), T, clean());
  std::vector<cv::Point2f> pts;
  for (int id = 0; id < 54; ++id) {
    ASSERT_TRUE(f.visible[id]) << id;
    pts.emplace_back(f.truth_uv[id].x() + 0.3, f.truth_uv[id].y() - 0.25);
  }
  cv::cornerSubPix(f.image, pts, cv::Size(4, 4), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
  double ss = 0;
  for (int id = 0; id < 54; ++id) {
    const double e = std::hypot(pts[id].x - f.truth_uv[id].x(), pts[id].y - f.truth_uv[id].y());
    EXPECT_LT(e, 0.15) << id;
    ss += e * e;
  }
  EXPECT_LT(std::sqrt(ss / 54), 0.06);
}

TEST(Render, BlurSoftensEdges) {
  auto maxGradient = [](double sigma) {
    RenderOptions o = clean();
    o.blur_sigma_px = sigma;
    const RenderedFrame f = renderTarget(camera(false), board(), pose(), o);
    cv::Mat gx;
    cv::Sobel(f.image, gx, CV_32F, 1, 0, 3);
    double mx;
    cv::minMaxLoc(cv::abs(gx), nullptr, &mx);
    return mx;
  };
  EXPECT_LT(maxGradient(2.0), 0.6 * maxGradient(0.5));
}

TEST(Render, NoiseHasRequestedSigma) {
  RenderOptions o = clean();
  o.blur_sigma_px = 0;
  const RenderedFrame a = renderTarget(camera(false), board(), pose(), o);
  o.noise_sigma_grey = 3.0;
  const RenderedFrame b = renderTarget(camera(false), board(), pose(), o);
  cv::Mat d;
  cv::subtract(b.image, a.image, d, cv::noArray(), CV_32F);
  cv::Scalar mean, sd;
  cv::meanStdDev(d, mean, sd);
  EXPECT_NEAR(mean[0], 0.0, 0.1);
  EXPECT_NEAR(sd[0], 3.0, 0.15);  // + quantisation (~0.3 in quadrature)
}

TEST(Render, ExposureScalesRadiance) {
  const CameraIntrinsics c = camera(false);
  const Eigen::Isometry3d T = pose();
  RenderOptions o = clean();
  o.exposure = 0.5;
  const RenderedFrame dark = renderTarget(c, board(), T, o);
  EXPECT_NEAR(greyAt(dark, c, T, 10, -10), 0.5 * o.white_grey, 2);
  EXPECT_NEAR(greyAt(dark, c, T, -10, -10), 0.5 * o.black_grey, 2);
  o.exposure = 1.5;  // white saturates
  const RenderedFrame bright = renderTarget(c, board(), T, o);
  EXPECT_EQ(greyAt(bright, c, T, 10, -10), 255);
}

TEST(Render, OccluderIsOpaqueAndHidesPoints) {
  const CameraIntrinsics c = camera(false);
  const Eigen::Isometry3d T = pose();
  const RenderedFrame plain = renderTarget(c, board(), T, clean());
  RenderOptions o = clean();
  Occluder occ;
  const Eigen::Vector2d p = plain.truth_uv[20];
  occ.polygon_px = {p + Eigen::Vector2d(-45, -45), p + Eigen::Vector2d(45, -45),
                    p + Eigen::Vector2d(45, 45), p + Eigen::Vector2d(-45, 45)};
  occ.grey = 77;
  o.occluders = {occ};
  const RenderedFrame f = renderTarget(c, board(), T, o);
  EXPECT_NEAR(meanIn(f.image, cv::Rect(cvRound(p.x()) - 30, cvRound(p.y()) - 30, 60, 60)), 77, 0.5);
  EXPECT_FALSE(f.visible[20]);
  EXPECT_TRUE(f.visible[0]);
  int hidden = 0;
  for (int id = 0; id < 54; ++id) hidden += !f.visible[id];
  EXPECT_EQ(hidden, 9);  // the 3 x 3 block of corners (at ~27 px pitch) inside the square
}

TEST(Render, SameSeedGivesSameImage) {
  RenderOptions o;
  o.noise_sigma_grey = 2;
  o.seed = 42;
  const RenderedFrame a = renderTarget(camera(true), board(), pose(20), o);
  const RenderedFrame b = renderTarget(camera(true), board(), pose(20), o);
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0);
  o.seed = 43;
  const RenderedFrame d = renderTarget(camera(true), board(), pose(20), o);
  EXPECT_GT(cv::norm(a.image, d.image, cv::NORM_L1), 0);
}

TEST(Render, PointsOutsideTheImageAreNotVisible) {
  Eigen::Isometry3d T = pose();
  T.translation().x() += 200;  // shift the board right: its right part leaves the image
  const RenderedFrame f = renderTarget(camera(false), board(), T, clean());
  int vis = 0;
  for (int id = 0; id < 54; ++id) {
    const bool inside = f.truth_uv[id].x() >= 2 && f.truth_uv[id].x() <= 637;
    EXPECT_EQ(f.visible[id], inside) << id;
    vis += f.visible[id];
  }
  EXPECT_GT(vis, 0);
  EXPECT_LT(vis, 54);
}

TEST(Render, BackSideShowsNoPattern) {
  const Eigen::Isometry3d T = pose(0, 600, 180);  // turned around the vertical axis
  RenderOptions o = clean();
  const RenderedFrame f = renderTarget(camera(false), board(), T, o);
  for (int id = 0; id < 54; ++id) EXPECT_FALSE(f.visible[id]);
  // The centre of the board is plain back panel.
  EXPECT_NEAR(meanIn(f.image, cv::Rect(280, 200, 80, 80)), o.back_grey, 1.0);
}

TEST(Render, PlaneBehindTheCameraIsIgnored) {
  Eigen::Isometry3d T = pose();
  T.translation().z() = -600;  // the whole board behind the camera
  RenderOptions o = clean();
  o.background_texture_grey = 0;
  const RenderedFrame f = renderTarget(camera(false), board(), T, o);
  double mn, mx;
  cv::minMaxLoc(f.image, &mn, &mx);
  EXPECT_EQ(mn, o.background_grey);
  EXPECT_EQ(mx, o.background_grey);
}

TEST(Render, BackgroundIsMildlyTextured) {
  Eigen::Isometry3d T = pose(0, 2000);  // small board in the middle
  const RenderedFrame f = renderTarget(camera(false), board(), T, clean());
  cv::Scalar mean, sd;
  cv::meanStdDev(f.image(cv::Rect(0, 0, 150, 150)), mean, sd);
  EXPECT_GT(sd[0], 1.0);
  EXPECT_LT(sd[0], 15.0);
}

TEST(Render, RandomOccluderCoversRequestedFraction) {
  const RenderedFrame f = renderTarget(camera(false), board(), pose(), clean());
  std::vector<cv::Point2f> pts;
  for (const auto& p : f.truth_uv) pts.emplace_back(p.x(), p.y());
  std::vector<cv::Point2f> hull;
  cv::convexHull(pts, hull);
  const double board_area = cv::contourArea(hull);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Occluder occ = randomOccluder(f.truth_uv, 0.3, seed);
    ASSERT_GE(occ.polygon_px.size(), 3u);
    std::vector<cv::Point2f> poly;
    for (const auto& p : occ.polygon_px) poly.emplace_back(p.x(), p.y());
    EXPECT_NEAR(cv::contourArea(poly) / board_area, 0.3, 0.03) << seed;
  }
  // Deterministic for a seed.
  EXPECT_EQ(randomOccluder(f.truth_uv, 0.3, 7).polygon_px[0],
            randomOccluder(f.truth_uv, 0.3, 7).polygon_px[0]);
}
