// FolderCamera: order, loop / once, undecodable files, missing folders,
// pacing and as-fast-as-possible delivery.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <thread>

#include "camera_test_util.h"
#include "gonio/base/clock.h"
#include "gonio/camera/factory.h"

using namespace gonio::camera;
using gonio::test::secondsSince;
using gonio::test::TempDir;
using std::chrono::milliseconds;

namespace {

// Image i is uniformly grey (10 * i + 5) so a frame names its file; colour
// files check the conversion to grey.
void writeImages(const TempDir& dir, const std::vector<std::string>& names, int w = 64,
                 int h = 48) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    const int g = static_cast<int>(10 * i + 5);
    cv::Mat m;
    if (i % 2 == 0)
      m = cv::Mat(h, w, CV_8UC1, cv::Scalar(g));
    else
      m = cv::Mat(h, w, CV_8UC3, cv::Scalar(g, g, g));
    ASSERT_TRUE(cv::imwrite(dir.file(names[i]), m)) << names[i];
  }
}

CameraConfig folderConfig(const TempDir& dir) {
  CameraConfig c;
  c.id = "folder0";
  c.backend = "folder";
  c.path = dir.path();
  c.as_fast_as_possible = true;
  return c;
}

// Grey levels of the frames delivered until kEnd / kError (at most n).
std::vector<int> drain(Camera& cam, int n, FrameStatus* last = nullptr) {
  std::vector<int> greys;
  Frame f;
  for (int i = 0; i < n; ++i) {
    const FrameStatus s = cam.next(&f, milliseconds(1000));
    if (last) *last = s;
    if (s != FrameStatus::kOk) break;
    EXPECT_EQ(f.image.type(), CV_8UC1);
    EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(i));
    EXPECT_EQ(f.camera_id, "folder0");
    EXPECT_TRUE(std::isnan(f.truth_angle_deg));
    greys.push_back(f.image.at<unsigned char>(0, 0));
  }
  return greys;
}

}  // namespace

TEST(FolderCamera, PlaysImagesInNameOrderOnceThenEnds) {
  TempDir dir;
  // written in this order (grey 5, 15, 25, 35); name order is b, c, d, e
  writeImages(dir, {"c.png", "b.jpg", "e.JPEG", "d.png"});
  std::ofstream(dir.file("notes.txt")) << "not an image";
  CameraConfig c = folderConfig(dir);
  c.loop = false;
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start()) << cam->error();
  EXPECT_EQ(cam->width(), 64);
  EXPECT_EQ(cam->height(), 48);
  FrameStatus last;
  const std::vector<int> g = drain(*cam, 10, &last);
  ASSERT_EQ(g.size(), 4u);
  // b (15, a jpg: allow compression), c (5), d (35), e (25)
  EXPECT_NEAR(g[0], 15, 2);
  EXPECT_EQ(g[1], 5);
  EXPECT_EQ(g[2], 35);
  EXPECT_NEAR(g[3], 25, 2);
  EXPECT_EQ(last, FrameStatus::kEnd);
  Frame f;
  EXPECT_EQ(cam->next(&f, milliseconds(10)), FrameStatus::kEnd);  // stays ended
  EXPECT_EQ(cam->stats().frames_delivered, 4u);
}

TEST(FolderCamera, LoopsForever) {
  TempDir dir;
  writeImages(dir, {"0.png", "1.png", "2.png"});
  auto cam = makeCamera(folderConfig(dir));
  ASSERT_TRUE(cam->start()) << cam->error();
  const std::vector<int> g = drain(*cam, 8);
  EXPECT_EQ(g, (std::vector<int>{5, 15, 25, 5, 15, 25, 5, 15}));
}

TEST(FolderCamera, RestartPlaysFromTheFirstImage) {
  TempDir dir;
  writeImages(dir, {"0.png", "1.png", "2.png"});
  auto cam = makeCamera(folderConfig(dir));
  ASSERT_TRUE(cam->start());
  drain(*cam, 2);
  cam->stop();
  Frame f;
  EXPECT_EQ(cam->next(&f, milliseconds(10)), FrameStatus::kEnd);
  ASSERT_TRUE(cam->start());
  EXPECT_EQ(drain(*cam, 1), std::vector<int>{5});
}

TEST(FolderCamera, UndecodableFileIsAnErrorNamingIt) {
  TempDir dir;
  writeImages(dir, {"a.png", "c.png"});
  std::ofstream(dir.file("b.png")) << "garbage, not a PNG";
  CameraConfig c = folderConfig(dir);
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start()) << cam->error();
  FrameStatus last;
  EXPECT_EQ(drain(*cam, 10, &last).size(), 1u);
  EXPECT_EQ(last, FrameStatus::kError);
  EXPECT_NE(cam->error().find(dir.file("b.png")), std::string::npos) << cam->error();
}

TEST(FolderCamera, UndecodableFilesCanBeSkippedAndCounted) {
  TempDir dir;
  writeImages(dir, {"a.png", "c.png"});
  std::ofstream(dir.file("b.png")) << "garbage";
  std::ofstream(dir.file("0.png")) << "garbage too, and first in order";
  CameraConfig c = folderConfig(dir);
  c.skip_unreadable_files = true;
  c.loop = false;
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start()) << cam->error();
  FrameStatus last;
  EXPECT_EQ(drain(*cam, 10, &last), (std::vector<int>{5, 15}));
  EXPECT_EQ(last, FrameStatus::kEnd);
  EXPECT_EQ(cam->stats().files_skipped, 2u);
}

TEST(FolderCamera, ImageOfAnotherSizeIsAnError) {
  TempDir dir;
  writeImages(dir, {"a.png"});
  cv::imwrite(dir.file("b.png"), cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)));
  auto cam = makeCamera(folderConfig(dir));
  ASSERT_TRUE(cam->start());
  FrameStatus last;
  drain(*cam, 10, &last);
  EXPECT_EQ(last, FrameStatus::kError);
  EXPECT_NE(cam->error().find("is 10x10, the folder's first image is 64x48"), std::string::npos)
      << cam->error();
}

TEST(FolderCamera, MissingFolderNamesThePath) {
  CameraConfig c;
  c.backend = "folder";
  c.path = "/nonexistent/gonio/frames";
  auto cam = makeCamera(c);
  ASSERT_NE(cam, nullptr);
  EXPECT_FALSE(cam->start());
  EXPECT_EQ(cam->error(), "image folder /nonexistent/gonio/frames does not exist");
  Frame f;
  EXPECT_EQ(cam->next(&f, milliseconds(1)), FrameStatus::kError);
}

TEST(FolderCamera, FailedRestartIsAnErrorNotTheOldEnd) {
  TempDir dir;
  writeImages(dir, {"0.png"});
  CameraConfig c = folderConfig(dir);
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start());
  cam->stop();
  std::filesystem::remove(dir.file("0.png"));
  EXPECT_FALSE(cam->start());
  Frame f;
  EXPECT_EQ(cam->next(&f, milliseconds(1)), FrameStatus::kError);
  EXPECT_NE(cam->error().find("holds no PNG or JPEG images"), std::string::npos) << cam->error();
}

TEST(FolderCamera, FolderWithoutImagesIsRefused) {
  TempDir dir;
  std::ofstream(dir.file("readme.txt")) << "x";
  auto cam = makeCamera(folderConfig(dir));
  EXPECT_FALSE(cam->start());
  EXPECT_NE(cam->error().find("holds no PNG or JPEG images"), std::string::npos) << cam->error();
}

// One second at 50 fps; empty if the pacing was right, otherwise what was wrong.
std::string pacedRun(const TempDir& dir) {
  CameraConfig c = folderConfig(dir);
  c.as_fast_as_possible = false;
  c.fps = 50;
  auto cam = makeCamera(c);
  if (!cam->start()) return cam->error();
  Frame f;
  std::vector<std::int64_t> t_ns;
  const auto t0 = std::chrono::steady_clock::now();
  while (secondsSince(t0) < 1.0) {
    if (cam->next(&f, milliseconds(200)) != FrameStatus::kOk) return "no frame within 200 ms";
    t_ns.push_back(f.t_capture_mono_ns);
  }
  std::ostringstream why;
  // Frame k is stamped on the 20 ms grid t_first + k / 50 s. A starved run may
  // miss frame times, but the frames it delivers stay on the grid: no drift.
  // Residuals from the grid around their median (frame 0 may be late: the
  // thread has just started).
  std::vector<double> slot, residual_ms;
  for (std::size_t k = 0; k < t_ns.size(); ++k) {
    const double ms = (t_ns[k] - t_ns[0]) * 1e-6;
    slot.push_back(std::round(ms / 20.0));
    residual_ms.push_back(ms - 20.0 * slot.back());
  }
  std::vector<double> sorted = residual_ms;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  std::vector<double> dev_ms;
  for (double r : residual_ms) dev_ms.push_back(std::abs(r - median));
  std::sort(dev_ms.begin(), dev_ms.end());
  const double median_dev = dev_ms[dev_ms.size() / 2], p90_dev = dev_ms[dev_ms.size() * 9 / 10];
  if (median_dev > 1.0) why << "median deviation " << median_dev << " ms; ";
  if (p90_dev > 5.0) why << "90th percentile " << p90_dev << " ms; ";
  // 1 s at 50 fps spans 50 frame times, and delivers 51 frames within a few %
  // (minus those a starved thread missed, which are counted).
  if (std::abs(slot.back() - 50) > 1) why << "the frames span " << slot.back() << " frame times; ";
  const double missed = static_cast<double>(cam->stats().frames_missed);
  if (std::abs(static_cast<double>(t_ns.size()) + missed - 51) > 2)
    why << t_ns.size() << " frames + " << missed << " missed in 1 s; ";
  if (missed > 2) why << missed << " frame times missed; ";
  // The wall stamp is CLOCK_REALTIME read with the monotonic one (within 5 ms).
  const std::int64_t mono_ns = gonio::base::monotonicNs(), wall_ns = gonio::base::realtimeNs();
  const double offset_now_ns = static_cast<double>(wall_ns - mono_ns);
  const double offset_frame_ns = static_cast<double>(f.t_capture_wall_ns - f.t_capture_mono_ns);
  if (std::abs(offset_frame_ns - offset_now_ns) > 5e6) why << "wall stamp is not CLOCK_REALTIME; ";
  return why.str();
}

TEST(FolderCamera, PacedAt50FpsWithoutDrift) {
  TempDir dir;
  writeImages(dir, {"0.png", "1.png", "2.png"});
  // A loaded machine (other builds, a VM) can starve one run of its wake-ups;
  // a wrong schedule fails every run.
  std::string why;
  for (int attempt = 0; attempt < 3; ++attempt) {
    why = pacedRun(dir);
    if (why.empty()) break;
    std::printf("pacing run %d: %s\n", attempt, why.c_str());
  }
  EXPECT_EQ(why, "");
}

TEST(FolderCamera, NextNeverWaitsLongerThanItsTimeout) {
  TempDir dir;
  writeImages(dir, {"0.png"});
  CameraConfig c = folderConfig(dir);
  c.as_fast_as_possible = false;
  c.fps = 2;  // a frame every 500 ms
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start());
  Frame f;
  ASSERT_EQ(cam->next(&f, milliseconds(200)), FrameStatus::kOk);  // the one at t = 0
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(cam->next(&f, milliseconds(30)), FrameStatus::kTimeout);
  const double waited = secondsSince(t0);
  EXPECT_GE(waited, 0.029);
  EXPECT_LT(waited, 0.130);  // loose: wake-up latency on a loaded machine
  EXPECT_EQ(cam->next(&f, milliseconds(0)), FrameStatus::kTimeout);
}

TEST(FolderCamera, StopWakesAWaitingNext) {
  TempDir dir;
  writeImages(dir, {"0.png"});
  CameraConfig c = folderConfig(dir);
  c.as_fast_as_possible = false;
  c.fps = 0.5;
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start());
  Frame f;
  ASSERT_EQ(cam->next(&f, milliseconds(200)), FrameStatus::kOk);
  std::thread stopper([&] {
    std::this_thread::sleep_for(milliseconds(50));
    cam->stop();
  });
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(cam->next(&f, milliseconds(3000)), FrameStatus::kEnd);
  EXPECT_LT(secondsSince(t0), 1.0);
  stopper.join();
}

TEST(FolderCamera, SlowConsumerLosesOldestFramesCounted) {
  TempDir dir;
  writeImages(dir, {"0.png", "1.png", "2.png", "3.png", "4.png", "5.png", "6.png", "7.png"});
  CameraConfig c = folderConfig(dir);
  c.as_fast_as_possible = false;
  c.fps = 100;
  c.buffer_frames = 2;
  c.loop = false;
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start());
  std::this_thread::sleep_for(milliseconds(150));  // the test plays a consumer that stalls
  // all 8 files were captured by now; the 2 newest are kept
  FrameStatus last;
  EXPECT_EQ(drain(*cam, 10, &last), (std::vector<int>{65, 75}));
  EXPECT_EQ(last, FrameStatus::kEnd);
  EXPECT_EQ(cam->stats().frames_dropped, 6u);
}

// Functional only: the frame rate is measured in bench/camera/folder_camera_bench.cpp.
TEST(FolderCamera, AsFastAsPossibleDeliversEveryFrameInOrder) {
  TempDir dir;
  writeImages(dir, {"0.png", "1.png", "2.png", "3.png"}, 640, 480);
  CameraConfig c = folderConfig(dir);
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start());
  const std::vector<int> greys = drain(*cam, 200);
  ASSERT_EQ(greys.size(), 200u);
  for (std::size_t k = 0; k < greys.size(); ++k)
    ASSERT_EQ(greys[k], static_cast<int>(10 * (k % 4) + 5)) << "frame " << k;
  EXPECT_EQ(cam->stats().frames_dropped, 0u);
  EXPECT_EQ(cam->stats().frames_missed, 0u);
}
