// V4l2Camera against the kernel's vivid driver in the VM: its own test
// patterns streamed in several formats and sizes, every buffer going back to
// the driver, its fault-injection controls (failed buffers, dropped buffers,
// a simulated unplug) counted and recovered from, and its gain control.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <set>
#include <tuple>
#include <vector>

#include "gonio/base/clock.h"
#include "v4l2/v4l2_camera.h"
#include "v4l2_vm_util.h"

using namespace gonio::camera;
using std::chrono::milliseconds;

namespace {

double secondsSince(std::int64_t t0_ns) { return (gonio::base::monotonicNs() - t0_ns) * 1e-9; }

CameraConfig vividConfig(const std::string& format, int w, int h, double fps = 0) {
  CameraConfig c;
  c.id = "vivid0";
  c.backend = "v4l2";
  c.v4l2.device = gonio::test::nodeNamed("vivid-000-vid-cap");
  c.v4l2.pixel_format = format;
  c.v4l2.width = w;
  c.v4l2.height = h;
  c.v4l2.frame_rate = fps;
  c.v4l2.lost_after_ms = 2000;
  c.v4l2.reopen_every_ms = 200;
  return c;
}

// vivid's default pattern is vertical colour bars (its text overlay is off):
// every row is the same, with several grey levels.
void expectColourBars(const cv::Mat& g, const std::string& what) {
  ASSERT_EQ(g.type(), CV_8UC1) << what;
  const cv::Mat a = g.row(g.rows / 4), b = g.row(g.rows - 2);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0) << what << ": the bars are not vertical";
  std::set<int> levels(a.begin<unsigned char>(), a.end<unsigned char>());
  EXPECT_GE(levels.size(), 4u) << what << ": not colour bars";
}

// Every dequeued buffer went back, and the driver holds the whole pool.
void expectNoLeak(const V4l2Camera& cam, const std::string& what) {
  const V4l2Camera::Buffers b = cam.buffers();
  EXPECT_EQ(b.requeued, b.dequeued) << what;
  EXPECT_EQ(b.in_driver, b.pool) << what << ": buffers missing from the driver";
}

class VividTest : public ::testing::Test {
 protected:
  void SetUp() override {
    node_ = gonio::test::nodeNamed("vivid-000-vid-cap");
    ASSERT_NE(node_, "") << "no vivid capture node";
    // no text overlay: the bars fill the image; stamps at the end of the frame
    ASSERT_TRUE(gonio::test::setControl(node_, "osd_text_mode", 2));
    ASSERT_TRUE(gonio::test::setControl(node_, "timestamp_source", 0));
  }
  // n frames; each checked; returns the last. *latency_ms (if given): for
  // each frame, from its capture time to next() returning it.
  Frame stream(V4l2Camera* cam, int n, const std::string& what,
               std::vector<double>* latency_ms = nullptr) {
    Frame f, last;
    for (int i = 0; i < n; ++i) {
      const FrameStatus s = cam->next(&f, milliseconds(3000));
      if (s != FrameStatus::kOk) {
        ADD_FAILURE() << what << " frame " << i << ": " << cam->error();
        break;
      }
      if (latency_ms)
        latency_ms->push_back((gonio::base::monotonicNs() - f.t_capture_mono_ns) * 1e-6);
      EXPECT_EQ(f.image.cols, cam->width());
      EXPECT_EQ(f.image.rows, cam->height());
      if (i > 0) {
        EXPECT_GT(f.sequence, last.sequence);
        EXPECT_GT(f.t_capture_mono_ns, last.t_capture_mono_ns);
      }
      expectNoLeak(*cam, what);
      last = f;
    }
    return last;
  }
  std::string node_;
};

}  // namespace

TEST_F(VividTest, ThreeHundredFramesInTwoFormatsAndSizesWithNoLeakedBuffers) {
  struct Case {
    const char* format;
    int w, h;
  };
  for (const Case& c : {Case{"GREY", 640, 360}, Case{"YUYV", 320, 180}}) {
    const std::string what =
        std::string(c.format) + " " + std::to_string(c.w) + "x" + std::to_string(c.h);
    // stamps at the start of the frame, before vivid hands it out
    ASSERT_TRUE(gonio::test::setControl(node_, "timestamp_source", 1));
    V4l2Camera cam(vividConfig(c.format, c.w, c.h, 30));
    ASSERT_TRUE(cam.start()) << cam.error();
    EXPECT_EQ(cam.pixelFormat(), c.format);
    const std::int64_t t0 = gonio::base::monotonicNs();
    std::vector<double> latency;
    const Frame last = stream(&cam, 300, what, &latency);
    const double s = secondsSince(t0);
    expectColourBars(last.image, what);
    // vivid flags its stamps CLOCK_MONOTONIC: they are the capture times.
    EXPECT_EQ(last.t_capture_mono_ns, last.t_device_ns) << what;
    const std::int64_t age = gonio::base::monotonicNs() - last.t_capture_mono_ns;
    EXPECT_GE(age, 0);
    EXPECT_LT(age, 2000000000) << what;
    CameraStats st = cam.stats();
    EXPECT_EQ(st.frames_delivered, 300u);
    EXPECT_EQ(last.sequence, st.frames_delivered + st.frames_dropped) << what;
    ASSERT_EQ(latency.size(), 300u) << what;
    std::sort(latency.begin(), latency.end());
    std::printf(
        "%s: 300 frames in %.2f s (%.1f fps; vivid set to %.1f fps), %llu dropped, "
        "pool %d; start of frame to next() p50 %.1f ms, p99 %.1f ms\n",
        what.c_str(), s, 300 / s, cam.frameRate(),
        static_cast<unsigned long long>(st.frames_dropped), cam.buffers().pool,
        latency[latency.size() / 2], latency[latency.size() * 99 / 100]);
    // Stop and start again: the same object streams, its pool whole again.
    cam.stop();
    EXPECT_EQ(cam.buffers().in_driver, -1);
    // End-of-frame stamps: vivid hands the frame out before the time it
    // stamps; the capture time is then the dequeue, never in the future.
    ASSERT_TRUE(gonio::test::setControl(node_, "timestamp_source", 0));
    ASSERT_TRUE(cam.start()) << cam.error();
    const Frame again = stream(&cam, 30, what + " after a restart");
    EXPECT_EQ(cam.stats().frames_delivered, 30u);
    EXPECT_LE(again.t_capture_mono_ns, again.t_device_ns) << what;
    EXPECT_LE(again.t_capture_mono_ns, gonio::base::monotonicNs()) << what;
  }
}

// Y10, Y12 and Y16 are reduced to 8 bit: the same bars as GREY (vivid puts
// its 8-bit value in the top bits), at most one level apart from rounding.
TEST_F(VividTest, DeepGreyIsReducedToTheLevelsOfGrey) {
  cv::Mat grey;
  for (const char* fmt : {"GREY", "Y10", "Y12", "Y16"}) {
    V4l2Camera cam(vividConfig(fmt, 320, 180));
    ASSERT_TRUE(cam.start()) << cam.error();
    EXPECT_EQ(cam.pixelFormat(), fmt);
    Frame f;
    ASSERT_EQ(cam.next(&f, milliseconds(3000)), FrameStatus::kOk) << cam.error();
    expectColourBars(f.image, fmt);
    if (grey.empty()) grey = f.image.clone();
    EXPECT_LE(cv::norm(grey, f.image, cv::NORM_INF), 1) << fmt << " against GREY";
  }
}

TEST_F(VividTest, FailedBuffersAndSequenceGapsAreCountedAsDrops) {
  V4l2Camera cam(vividConfig("GREY", 320, 180));
  ASSERT_TRUE(cam.start()) << cam.error();
  stream(&cam, 5, "before");
  ASSERT_TRUE(gonio::test::setControl(node_, "inject_v4l2_buf_flag_error", 1));
  ASSERT_TRUE(gonio::test::setControl(node_, "percentage_of_dropped_buffers", 50));
  const Frame last = stream(&cam, 40, "with faults");
  ASSERT_TRUE(gonio::test::setControl(node_, "percentage_of_dropped_buffers", 0));
  const V4l2Camera::Buffers b = cam.buffers();
  const CameraStats s = cam.stats();
  EXPECT_EQ(b.failed, 1u) << "the buffer vivid marked V4L2_BUF_FLAG_ERROR";
  EXPECT_GT(s.frames_dropped, b.failed) << "no sequence gap from vivid's dropped buffers";
  EXPECT_EQ(last.sequence, s.frames_delivered + s.frames_dropped);
  std::printf("45 frames delivered, %llu dropped (%llu failed buffers)\n",
              static_cast<unsigned long long>(s.frames_dropped),
              static_cast<unsigned long long>(b.failed));
}

// vivid's "disconnect" control simulates an unplug: the node answers ENODEV
// until its last user closes it. Camera fault, then frames again.
TEST_F(VividTest, DisconnectIsACameraFaultThenReopens) {
  V4l2Camera cam(vividConfig("GREY", 320, 180));
  ASSERT_TRUE(cam.start()) << cam.error();
  stream(&cam, 3, "before");
  ASSERT_TRUE(gonio::test::setControl(node_, "disconnect", 1));
  const std::int64_t t0 = gonio::base::monotonicNs();
  Frame f;
  FrameStatus s = FrameStatus::kOk;
  while (s == FrameStatus::kOk && secondsSince(t0) < 10) s = cam.next(&f, milliseconds(500));
  ASSERT_EQ(s, FrameStatus::kError);
  std::printf("camera fault %.2f s after the disconnect: %s\n", secondsSince(t0),
              cam.error().c_str());
  EXPECT_NE(cam.error().find("v4l2 camera " + node_ + ": "), std::string::npos) << cam.error();
  const std::int64_t t1 = gonio::base::monotonicNs();
  while (s != FrameStatus::kOk && secondsSince(t1) < 20) s = cam.next(&f, milliseconds(500));
  ASSERT_EQ(s, FrameStatus::kOk) << cam.error();
  std::printf("frames again %.2f s later\n", secondsSince(t1));
  EXPECT_EQ(cam.buffers().reopened, 1u);
  EXPECT_EQ(cam.error(), "");
  stream(&cam, 10, "after the reopen");
}

TEST_F(VividTest, GainIsSetWithAutoGainOffAndAMissingExposureControlIsNamed) {
  CameraConfig c = vividConfig("GREY", 320, 180);
  c.v4l2.gain = 42;
  V4l2Camera cam(c);
  ASSERT_TRUE(cam.start()) << cam.error();
  int gain = -1, autogain = -1;
  ASSERT_TRUE(gonio::test::getControl(node_, "gain", &gain));
  ASSERT_TRUE(gonio::test::getControl(node_, "gain__automatic", &autogain) ||
              gonio::test::getControl(node_, "gain_automatic", &autogain));
  EXPECT_EQ(gain, 42);
  EXPECT_EQ(autogain, 0);
  cam.stop();
  c.v4l2.gain = 1000;
  V4l2Camera too_much(c);
  EXPECT_FALSE(too_much.start());
  EXPECT_NE(too_much.error().find("gain 1000 is outside the device's range 0 to 255"),
            std::string::npos)
      << too_much.error();
  c.v4l2.gain = -1;
  c.v4l2.exposure_us = 5000;
  V4l2Camera no_exposure(c);
  EXPECT_FALSE(no_exposure.start());
  EXPECT_NE(no_exposure.error().find("has no exposure"), std::string::npos) << no_exposure.error();
}

TEST_F(VividTest, AFormatOrSizeTheDeviceCannotGiveIsNamed) {
  V4l2Camera mjpg(vividConfig("MJPG", 320, 180));
  EXPECT_FALSE(mjpg.start());
  EXPECT_NE(mjpg.error().find("offers no MJPG (it offers YUYV"), std::string::npos) << mjpg.error();
  V4l2Camera odd(vividConfig("GREY", 333, 111));
  EXPECT_FALSE(odd.start());
  EXPECT_NE(odd.error().find("asked GREY 333x111, the device gives GREY"), std::string::npos)
      << odd.error();
}

// bench/README.md "Issue 8: V4L2" (not run by ctest): vivid at the fastest
// rate it offers at each size, 300 frames.
TEST_F(VividTest, DISABLED_ThroughputAtTheFastestRate) {
  ASSERT_TRUE(gonio::test::setControl(node_, "timestamp_source", 1));
  for (const auto& [fmt, w, h] :
       {std::tuple{"GREY", 320, 180}, std::tuple{"GREY", 640, 480}, std::tuple{"YUYV", 640, 480}}) {
    std::vector<CameraInfo> cams;
    std::string why;
    ASSERT_TRUE(listCameras("v4l2", &cams, &why)) << why;
    double fastest = 0;
    for (const CameraInfo& c : cams)
      for (const CameraMode& m : c.modes)
        if (c.device == node_ && m.pixel_format == fmt && m.width == w && m.height == h)
          fastest = m.max_fps;
    V4l2Camera cam(vividConfig(fmt, w, h, fastest));
    ASSERT_TRUE(cam.start()) << cam.error();
    std::vector<double> latency;
    const std::int64_t t0 = gonio::base::monotonicNs();
    stream(&cam, 300, fmt, &latency);
    const double s = secondsSince(t0);
    ASSERT_EQ(latency.size(), 300u);
    std::sort(latency.begin(), latency.end());
    std::printf(
        "vivid %s %dx%d at %.0f fps: 300 frames in %.2f s (%.1f fps), %llu dropped; "
        "start of frame to next() p50 %.1f ms, p99 %.1f ms\n",
        fmt, w, h, fastest, s, 300 / s, static_cast<unsigned long long>(cam.stats().frames_dropped),
        latency[latency.size() / 2], latency[latency.size() * 99 / 100]);
  }
}
