#include <gtest/gtest.h>

#include <random>

#include "gonio/base/units.h"
#include "gonio/vision/frame_measurer.h"
#include "gonio/vision/rate_filter.h"
#include "gonio/vision/render.h"
#include "synthetic.h"

using namespace gonio::vision;

namespace {
using gonio::base::kDeg;
}

TEST(RateFilter, RateErrorFarBelowFrameDifferencingOnASine) {
  // 10 deg amplitude, 0.2 Hz sine at 500 fps (the tracking rate), 0.002 deg
  // measurement noise (what the image bench measures). Both rates are judged
  // against the true rate (noise and lag together, issue 12).
  RateFilter f;
  std::mt19937_64 rng(1);
  const double sigma = 0.002 * kDeg, fps = 500, A = 10 * kDeg, w = 2 * M_PI * 0.2;
  std::normal_distribution<double> n(0, sigma);
  double prev = 0, s2_fd = 0, s2_kf = 0;
  int count = 0;
  for (int k = 0; k < 500 * 20; ++k) {
    const double t = k / fps;
    const double z = A * std::sin(w * t) + n(rng), truth = A * w * std::cos(w * t);
    f.update(t, z, sigma);
    if (k > 1000) {
      s2_fd += std::pow((z - prev) * fps - truth, 2);
      s2_kf += std::pow(f.rate() - truth, 2);
      ++count;
    }
    prev = z;
  }
  const double rms_fd = std::sqrt(s2_fd / count), rms_kf = std::sqrt(s2_kf / count);
  EXPECT_NEAR(rms_fd / kDeg, std::sqrt(2.0) * 0.002 * fps, 0.05);  // its lag is 0.04 deg/s
  EXPECT_LT(rms_kf, rms_fd / 10) << "filter " << rms_kf / kDeg << " deg/s, differencing "
                                 << rms_fd / kDeg;
}

TEST(RateFilter, FollowsAcrossTheSeamAndRestartsOnJumps) {
  RateFilter f;
  for (int k = 0; k <= 100; ++k) {
    const double t = k * 0.01;
    f.update(t, wrapAngle((170 + 20.0 * t) * kDeg), 1e-5);  // 20 deg/s through +-180
  }
  EXPECT_NEAR(f.rate() / kDeg, 20, 0.01);
  EXPECT_NEAR(wrapAngle(f.angle(1.0) - wrapAngle(190 * kDeg)) / kDeg, 0, 1e-3);
  f.update(1.01, 0.0, 1e-5);  // a jump of ~170 deg: not motion
  EXPECT_FALSE(f.initialised());
  f.update(1.02, 0.0, 1e-5);
  EXPECT_TRUE(f.initialised());
  EXPECT_LT(std::abs(f.rate()), 1e-3);
}

TEST(FrameMeasurerTracking, TracksASequenceAndRelocksAfterAJump) {
  const auto s = gonio::test::obliqueScene();
  FrameMeasurer tr(s.truth);
  int tracked = 0, ok = 0, frames = 0;
  double worst = 0;
  auto frame = [&](double deg, int seed, bool occlude) {
    RenderOptions ro;
    ro.blur_sigma_px = 0.9;
    ro.noise_sigma_grey = 2;
    ro.seed = seed;
    const auto T = s.truth.axis.camFromTarget(deg * kDeg);
    if (occlude) {
      std::vector<Eigen::Vector2d> board;
      for (const auto& X : s.truth.target.points()) board.push_back(project(s.truth.camera, T * X));
      ro.occluders.push_back(randomOccluder(board, 0.3, seed));
    }
    return renderTarget(s.truth.camera, s.truth.target, T, ro).image;
  };
  for (int k = 0; k < 40; ++k) {
    const double deg = 20 * std::sin(k * 0.08);
    const auto out = tr.measure(frame(deg, k + 1, k >= 20 && k < 25));
    ++frames;
    if (out.result.ok()) {
      ++ok;
      worst = std::max(worst, std::abs(wrapAngle(out.result.theta_rad - deg * kDeg)) / kDeg);
    }
    tracked += out.tracked;
  }
  EXPECT_EQ(ok, frames);
  EXPECT_GE(tracked, frames - 3);  // only the first frame (and maybe an occluded one) detects
  EXPECT_LT(worst, 0.02);
  // A jump far beyond the search radius: tracking fails, full detection relocks.
  const auto out = tr.measure(frame(-30, 99, false));
  ASSERT_TRUE(out.result.ok());
  EXPECT_FALSE(out.tracked);
  EXPECT_NEAR(out.result.theta_rad / kDeg, -30, 0.02);
}

TEST(FrameMeasurerTracking, NoBoardGivesNoAngleAndDropsTheLock) {
  const auto s = gonio::test::inPlaneScene();
  FrameMeasurer tr(s.truth);
  RenderOptions ro;
  const auto img =
      renderTarget(s.truth.camera, s.truth.target, s.truth.axis.camFromTarget(0.3), ro).image;
  ASSERT_TRUE(tr.measure(img).result.ok());
  ASSERT_TRUE(tr.locked());
  cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(110));
  const auto out = tr.measure(blank);
  EXPECT_FALSE(out.result.ok());
  EXPECT_FALSE(tr.locked());
}
