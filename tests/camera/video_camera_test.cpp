// VideoCamera on an MJPG .avi written by cv::VideoWriter (Debian's OpenCV
// writes and reads it with its built-in codec, no FFmpeg needed).
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/videoio.hpp>

#include "camera_test_util.h"
#include "gonio/camera/factory.h"

using namespace gonio::camera;
using gonio::test::secondsSince;
using gonio::test::TempDir;
using std::chrono::milliseconds;

namespace {

constexpr int kFrames = 12;

// Frame i is uniformly grey 20 * i + 10 (colour, to check the grey conversion).
std::string writeVideo(const TempDir& dir) {
  const std::string path = dir.file("clip.avi");
  cv::VideoWriter w(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0, cv::Size(160, 120));
  if (!w.isOpened()) return "";
  for (int i = 0; i < kFrames; ++i) {
    const int g = 20 * i + 10;
    w.write(cv::Mat(120, 160, CV_8UC3, cv::Scalar(g, g, g)));
  }
  return path;
}

CameraConfig videoConfig(const std::string& path) {
  CameraConfig c;
  c.id = "video0";
  c.backend = "video";
  c.path = path;
  c.as_fast_as_possible = true;
  return c;
}

}  // namespace

TEST(VideoCamera, PlaysEveryFrameOnceThenEnds) {
  TempDir dir;
  const std::string path = writeVideo(dir);
  ASSERT_FALSE(path.empty()) << "cv::VideoWriter cannot write MJPG .avi here";
  CameraConfig c = videoConfig(path);
  c.loop = false;
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start()) << cam->error();
  EXPECT_EQ(cam->width(), 160);
  EXPECT_EQ(cam->height(), 120);
  Frame f;
  int n = 0;
  FrameStatus s;
  while ((s = cam->next(&f, milliseconds(1000))) == FrameStatus::kOk) {
    EXPECT_EQ(f.image.type(), CV_8UC1);
    EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(n));
    EXPECT_NEAR(f.image.at<unsigned char>(60, 80), 20 * n + 10, 4) << "frame " << n;
    ++n;
  }
  EXPECT_EQ(s, FrameStatus::kEnd);
  EXPECT_EQ(n, kFrames);
}

TEST(VideoCamera, LoopsByReopening) {
  TempDir dir;
  const std::string path = writeVideo(dir);
  ASSERT_FALSE(path.empty());
  auto cam = makeCamera(videoConfig(path));
  ASSERT_TRUE(cam->start()) << cam->error();
  Frame f;
  for (int n = 0; n < 2 * kFrames + 3; ++n) {
    ASSERT_EQ(cam->next(&f, milliseconds(1000)), FrameStatus::kOk) << cam->error();
    EXPECT_NEAR(f.image.at<unsigned char>(0, 0), 20 * (n % kFrames) + 10, 4) << "frame " << n;
  }
}

TEST(VideoCamera, PacedAtItsConfiguredFps) {
  TempDir dir;
  const std::string path = writeVideo(dir);
  ASSERT_FALSE(path.empty());
  CameraConfig c = videoConfig(path);
  c.as_fast_as_possible = false;
  c.fps = 40;
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start());
  Frame f;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::int64_t> stamps;
  for (int n = 0; n < 21; ++n) {
    ASSERT_EQ(cam->next(&f, milliseconds(500)), FrameStatus::kOk);
    stamps.push_back(f.t_capture_mono_ns);
  }
  // Frames 0..20 at 25 ms: never faster than the configured rate; a frame due
  // while the file is reopened for the loop may be missed (counted), so allow a few
  // periods more on a loaded machine (CI shares 2 cores: the bound says the
  // camera does not stall, not how fast it is).
  const double elapsed = secondsSince(t0);
  EXPECT_GE(elapsed, 0.47);
  EXPECT_LE(elapsed, 1.5);
  for (size_t k = 1; k < stamps.size(); ++k)
    EXPECT_GE(stamps[k] - stamps[k - 1], 20'000'000) << "frame " << k << " came early";
}

TEST(VideoCamera, MissingFileNamesThePath) {
  auto cam = makeCamera(videoConfig("/nonexistent/clip.avi"));
  EXPECT_FALSE(cam->start());
  EXPECT_EQ(cam->error(), "video file /nonexistent/clip.avi does not exist");
}

TEST(VideoCamera, UnreadableFileNamesThePath) {
  TempDir dir;
  std::ofstream(dir.file("junk.avi")) << "this is not a video";
  auto cam = makeCamera(videoConfig(dir.file("junk.avi")));
  EXPECT_FALSE(cam->start());
  EXPECT_NE(cam->error().find(dir.file("junk.avi")), std::string::npos) << cam->error();
}
