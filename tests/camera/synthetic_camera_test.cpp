// SyntheticCamera: the trajectory angle at each frame's time, the rendered
// pose equals the truth, the grid and ring modes, and the ring's throughput.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "camera_test_util.h"
#include "gonio/base/units.h"
#include "gonio/camera/factory.h"
#include "gonio/vision/corner_detect.h"
#include "gonio/vision/render.h"

using namespace gonio::camera;
using gonio::test::secondsSince;
using std::chrono::milliseconds;

namespace {

using gonio::base::kDeg;

std::vector<Frame> grab(Camera& cam, int n) {
  std::vector<Frame> frames;
  for (int i = 0; i < n; ++i) {
    Frame f;
    const FrameStatus s = cam.next(&f, milliseconds(2000));
    EXPECT_EQ(s, FrameStatus::kOk) << cam.error();
    if (s != FrameStatus::kOk) break;
    frames.push_back(std::move(f));
  }
  return frames;
}

gonio::vision::RenderedFrame renderAt(const CameraConfig& c, double angle_deg, std::uint64_t seed) {
  gonio::vision::RenderOptions o = c.synthetic.render;
  o.seed = seed;
  return gonio::vision::renderTarget(c.synthetic.camera, c.synthetic.target,
                                     c.synthetic.axis.camFromTarget(angle_deg * kDeg), o);
}

}  // namespace

TEST(SyntheticCamera, ExactSineAngleIsTheFormulaAtTheFrameTime) {
  CameraConfig c = gonio::test::syntheticConfig();
  c.fps = 25;
  c.synthetic.trajectory.kind = "sine";
  c.synthetic.trajectory.amplitude_deg = 30;
  c.synthetic.trajectory.frequency_hz = 1.5;
  c.synthetic.trajectory.offset_deg = 5;
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start()) << cam->error();
  const std::vector<Frame> frames = grab(*cam, 10);
  ASSERT_EQ(frames.size(), 10u);
  // Frame 0 is due at start(): its time is the trajectory's origin.
  const std::int64_t t0 = frames[0].t_capture_mono_ns;
  for (const Frame& f : frames) {
    const double t_s = (f.t_capture_mono_ns - t0) * 1e-9;
    EXPECT_NEAR(f.truth_angle_deg, 5 + 30 * std::sin(2 * M_PI * 1.5 * t_s), 1e-9);
    // on the 40 ms grid, unless a frame time was missed
    const double k = t_s / 0.040;
    EXPECT_NEAR(k, std::round(k), 1e-6);
  }
  EXPECT_EQ(frames[0].image.cols, c.synthetic.camera.width);
  EXPECT_EQ(frames[0].image.type(), CV_8UC1);
}

TEST(SyntheticCamera, EpochOriginMakesTheAngleAFunctionOfWallTime) {
  CameraConfig c = gonio::test::syntheticConfig();
  c.fps = 50;
  c.synthetic.time_origin = "epoch";
  c.synthetic.trajectory.kind = "steps";
  c.synthetic.trajectory.step_angles_deg = {0, 7, -7, 3};
  c.synthetic.trajectory.hold_s = 0.05;
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start()) << cam->error();
  std::set<double> seen;
  for (const Frame& f : grab(*cam, 15)) {
    EXPECT_EQ(f.truth_angle_deg, c.synthetic.trajectory.angleDeg(f.t_capture_wall_ns * 1e-9));
    seen.insert(f.truth_angle_deg);
  }
  EXPECT_GE(seen.size(), 3u);  // 0.3 s over 0.05 s holds: the steps were seen
}

TEST(SyntheticCamera, GridModeRendersTheRoundedAngle) {
  CameraConfig c = gonio::test::syntheticConfig();
  c.fps = 50;
  c.synthetic.mode = "grid";
  c.synthetic.grid_step_deg = 0.5;
  c.synthetic.trajectory.kind = "ramp";
  c.synthetic.trajectory.from_deg = -10;
  c.synthetic.trajectory.to_deg = 10;
  c.synthetic.trajectory.rate_deg_s = 40;
  c.synthetic.trajectory.hold_s = 0.1;
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start()) << cam->error();
  const std::vector<Frame> frames = grab(*cam, 20);
  ASSERT_FALSE(frames.empty());
  const std::int64_t t0 = frames[0].t_capture_mono_ns;
  for (const Frame& f : frames) {
    const double exact = c.synthetic.trajectory.angleDeg((f.t_capture_mono_ns - t0) * 1e-9);
    EXPECT_NEAR(f.truth_angle_deg, exact, 0.25 + 1e-9);
    EXPECT_NEAR(f.truth_angle_deg / 0.5, std::round(f.truth_angle_deg / 0.5), 1e-9);
  }
  // The cached image is the render at the rounded angle (seeded by its grid index).
  const Frame& last = frames.back();
  const auto key = std::llround(last.truth_angle_deg / 0.5);
  const cv::Mat expect = renderAt(c, last.truth_angle_deg, c.synthetic.render.seed + key).image;
  EXPECT_EQ(cv::norm(last.image, expect, cv::NORM_INF), 0);
}

TEST(SyntheticCamera, DetectedCornersSitOnTheTruthAnglesProjection) {
  CameraConfig c = gonio::test::syntheticConfig(false);  // 640x480, full quality
  c.fps = 10;
  c.synthetic.trajectory.kind = "steps";
  c.synthetic.trajectory.step_angles_deg = {37.5};
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start()) << cam->error();
  const std::vector<Frame> frames = grab(*cam, 1);
  ASSERT_EQ(frames.size(), 1u);
  const Frame& f = frames[0];
  ASSERT_EQ(f.truth_angle_deg, 37.5);
  // Exact mode seeds frame 0 with the configured seed: the very same image.
  const auto truth = renderAt(c, 37.5, c.synthetic.render.seed);
  EXPECT_EQ(cv::norm(f.image, truth.image, cv::NORM_INF), 0);
  // And independently of the renderer's bookkeeping: the corners found in the
  // frame lie on the board's projection at 37.5 deg, not at 38.5 deg.
  const auto off = renderAt(c, 38.5, c.synthetic.render.seed);
  const auto corners = gonio::vision::detectCorners(f.image);
  auto nearest = [&](const Eigen::Vector2d& p, const gonio::vision::RenderedFrame& r) {
    double best = 1e9;
    for (std::size_t i = 0; i < r.truth_uv.size(); ++i)
      if (r.visible[i]) best = std::min(best, (r.truth_uv[i] - p).norm());
    return best;
  };
  int on_truth = 0, on_off = 0;
  for (const auto& k : corners) {
    on_truth += nearest(k.uv, truth) < 0.3;
    on_off += nearest(k.uv, off) < 0.3;
  }
  const int visible =
      static_cast<int>(std::count(truth.visible.begin(), truth.visible.end(), true));
  EXPECT_GE(on_truth, visible * 9 / 10) << corners.size() << " corners, " << visible << " visible";
  EXPECT_LT(on_off, visible / 4);
}

TEST(SyntheticCamera, RingServesPrerenderedAnglesInOrderAsFastAsPossible) {
  CameraConfig c = gonio::test::syntheticConfig(false);  // 640x480, full quality
  c.as_fast_as_possible = true;
  c.synthetic.mode = "ring";
  c.synthetic.ring_frames = 8;
  c.synthetic.trajectory.kind = "sine";
  c.synthetic.trajectory.amplitude_deg = 20;
  c.synthetic.trajectory.frequency_hz = 0.5;
  auto cam = makeCamera(c);
  auto t_render = std::chrono::steady_clock::now();
  ASSERT_TRUE(cam->start()) << cam->error();
  const double render_ms = 1000 * secondsSince(t_render) / 8;
  Frame f;
  const int n = 4000;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) {
    ASSERT_EQ(cam->next(&f, milliseconds(1000)), FrameStatus::kOk);
    EXPECT_EQ(f.truth_angle_deg, c.synthetic.trajectory.angleDeg(2.0 * (i % 8) / 8));
  }
  const double fps = n / secondsSince(t0);
  std::printf("ring of 8 at 640x480: render %.1f ms/frame in start(), then %.0f frames/s\n",
              render_ms, fps);
  EXPECT_GT(fps, 500);
  EXPECT_EQ(cam->stats().frames_dropped, 0u);
  // the ring's frame 3 is the render at its angle (seeded by its index)
  const double a3 = c.synthetic.trajectory.angleDeg(2.0 * 3 / 8);
  cam->stop();
  ASSERT_TRUE(cam->start());
  std::vector<Frame> first = grab(*cam, 4);
  ASSERT_EQ(first.size(), 4u);
  EXPECT_EQ(
      cv::norm(first[3].image, renderAt(c, a3, c.synthetic.render.seed + 3).image, cv::NORM_INF),
      0);
}

TEST(SyntheticCamera, FrameTimesItCannotRenderInTimeAreMissedNotMislabelled) {
  CameraConfig c = gonio::test::syntheticConfig(false);  // ~25-35 ms per render
  c.fps = 500;
  c.synthetic.time_origin = "epoch";
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start()) << cam->error();
  for (const Frame& f : grab(*cam, 4))
    EXPECT_EQ(f.truth_angle_deg, c.synthetic.trajectory.angleDeg(f.t_capture_wall_ns * 1e-9));
  EXPECT_GT(cam->stats().frames_missed, 10u);
}

TEST(SyntheticCamera, GridCacheStaysWithinItsBound) {
  CameraConfig c = gonio::test::syntheticConfig();
  c.fps = 100;
  c.synthetic.mode = "grid";
  c.synthetic.grid_step_deg = 1;
  c.synthetic.cache_frames = 2;
  c.synthetic.trajectory.kind = "steps";
  c.synthetic.trajectory.step_angles_deg = {0, 5, 10};
  c.synthetic.trajectory.hold_s = 0.02;
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start()) << cam->error();
  // cycling through 3 angles with room for 2: every image is still its angle's
  for (const Frame& f : grab(*cam, 12)) {
    const auto key = std::llround(f.truth_angle_deg);
    EXPECT_EQ(cv::norm(f.image, renderAt(c, f.truth_angle_deg, c.synthetic.render.seed + key).image,
                       cv::NORM_INF),
              0)
        << f.truth_angle_deg;
  }
}

TEST(SyntheticCamera, InvalidSceneIsRefusedWithReason) {
  CameraConfig c = gonio::test::syntheticConfig();
  c.synthetic.target.cols = 0;
  std::string why;
  EXPECT_EQ(makeCamera(c, &why), nullptr);
  EXPECT_NE(why.find("synthetic: target:"), std::string::npos) << why;
}
