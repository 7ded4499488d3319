// V4l2Camera against v4l2loopback in the VM (tests/v4l2/run_in_vm.sh): known
// images written into a real V4L2 node come out of the capture side through
// the backend, byte for byte, and measure at the angles they were rendered at.
#include <gtest/gtest.h>

#include <cstdio>

#include "gonio/base/clock.h"
#include "gonio/base/units.h"
#include "gonio/vision/frame_measurer.h"
#include "loopback_writer.h"
#include "synthetic.h"
#include "v4l2/v4l2_camera.h"
#include "v4l2_vm_util.h"

using namespace gonio::camera;
using gonio::base::kDeg;
using gonio::test::LoopbackWriter;
using std::chrono::milliseconds;

namespace {

constexpr char kLoopback[] = "/dev/video10";  // video_nr=10 (run_in_vm.sh)

double secondsSince(std::int64_t t0_ns) { return (gonio::base::monotonicNs() - t0_ns) * 1e-9; }

CameraConfig loopbackConfig(const std::string& pixel_format = "") {
  CameraConfig c;
  c.id = "loop0";
  c.backend = "v4l2";
  c.v4l2.device = kLoopback;
  c.v4l2.pixel_format = pixel_format;
  c.v4l2.lost_after_ms = 600;
  c.v4l2.reopen_every_ms = 200;
  return c;
}

LoopbackWriter::Bytes bytesOf(const cv::Mat& grey) {
  return LoopbackWriter::Bytes(grey.data, grey.data + grey.total());
}

// Each frame `repeat` times, in order.
std::vector<LoopbackWriter::Bytes> schedule(const std::vector<LoopbackWriter::Bytes>& frames,
                                            int repeat) {
  std::vector<LoopbackWriter::Bytes> out;
  for (const auto& f : frames)
    for (int i = 0; i < repeat; ++i) out.push_back(f);
  return out;
}

// The index of the rendered image `image` is byte-identical to, -1 if none.
int matchOf(const cv::Mat& image, const std::vector<cv::Mat>& want) {
  for (std::size_t k = 0; k < want.size(); ++k)
    if (image.size() == want[k].size() && cv::norm(image, want[k], cv::NORM_INF) == 0)
      return static_cast<int>(k);
  return -1;
}

gonio::vision::FrameMeasurer truthMeasurer() {
  const gonio::test::Scene s = gonio::test::inPlaneScene();
  return gonio::vision::FrameMeasurer(s.truth);
}

class LoopbackTest : public ::testing::Test {
 protected:
  void SetUp() override {
    frames_ = gonio::test::loadRenderedFrames();
    ASSERT_EQ(frames_.problem, "");
  }
  // Reads frames until `want` each matched once (or `max` frames); every frame
  // must be one of `want` exactly: a torn or wrong frame fails the test.
  std::vector<Frame> captureEach(Camera* cam, const std::vector<cv::Mat>& want, int max) {
    std::vector<Frame> first(want.size());
    std::size_t seen = 0;
    std::uint64_t last_seq = 0;
    for (int i = 0; i < max && seen < want.size(); ++i) {
      Frame f;
      const FrameStatus s = cam->next(&f, milliseconds(3000));
      if (s != FrameStatus::kOk) {
        ADD_FAILURE() << "frame " << i << ": status " << static_cast<int>(s) << " " << cam->error();
        break;
      }
      // v4l2loopback stamps a buffer (CLOCK_MONOTONIC) when it is written but
      // does not flag the clock: the dequeue time stands in, the driver's
      // stamp is the device time, before it.
      const std::int64_t returned = gonio::base::monotonicNs();
      EXPECT_LE(returned - f.t_capture_mono_ns, 200000000) << "not the dequeue time";
      EXPECT_GT(f.t_device_ns, 0);
      EXPECT_LE(f.t_device_ns, f.t_capture_mono_ns);
      EXPECT_EQ(f.image.type(), CV_8UC1);
      EXPECT_GT(f.sequence, last_seq);
      last_seq = f.sequence;
      const int k = matchOf(f.image, want);
      EXPECT_GE(k, 0) << "frame " << f.sequence << " is none of the written images (torn?)";
      if (k >= 0 && first[k].image.empty()) {
        first[k] = f;
        ++seen;
      }
    }
    EXPECT_EQ(seen, want.size()) << "not every written image came through";
    return first;
  }
  gonio::test::RenderedFrames frames_;
  LoopbackWriter writer_;
  std::string why_;
};

}  // namespace

TEST_F(LoopbackTest, KnownAngleFramesArriveByteExactAndMeasureAtTheirAngles) {
  std::vector<LoopbackWriter::Bytes> raw;
  for (const cv::Mat& g : frames_.grey) raw.push_back(bytesOf(g));
  const int w = frames_.grey[0].cols, h = frames_.grey[0].rows;
  ASSERT_TRUE(writer_.start(kLoopback, V4L2_PIX_FMT_GREY, w, h, schedule(raw, 8), 10, false, &why_))
      << why_;
  V4l2Camera cam(loopbackConfig());
  ASSERT_TRUE(cam.start()) << cam.error();
  EXPECT_EQ(cam.pixelFormat(), "GREY");
  EXPECT_EQ(cam.width(), w);
  EXPECT_EQ(cam.height(), h);
  const std::vector<Frame> got = captureEach(&cam, frames_.grey, 40);
  gonio::vision::FrameMeasurer measurer = truthMeasurer();
  for (std::size_t k = 0; k < got.size(); ++k) {
    if (got[k].image.empty()) continue;
    measurer.reset();
    const auto out = measurer.measure(got[k].image);
    ASSERT_TRUE(out.result.ok()) << "at " << frames_.angles_deg[k] << " deg";
    EXPECT_NEAR(out.result.theta_rad / kDeg, frames_.angles_deg[k], 0.01);
    std::printf("rendered %+.4f deg, measured through v4l2loopback (GREY) %+.4f deg\n",
                frames_.angles_deg[k], out.result.theta_rad / kDeg);
  }
  const V4l2Camera::Buffers b = cam.buffers();
  EXPECT_EQ(b.requeued, b.dequeued);
  EXPECT_EQ(b.failed, 0u);
}

// The same images as JPEG (MJPG): decoded to grey by the backend exactly as
// OpenCV decodes the file, and still measured at their angles.
TEST_F(LoopbackTest, MjpegFramesAreDecodedToGreyAndMeasureAtTheirAngles) {
  std::vector<cv::Mat> decoded;
  for (const auto& j : frames_.jpeg)
    decoded.push_back(cv::imdecode(
        cv::Mat(1, static_cast<int>(j.size()), CV_8UC1, const_cast<unsigned char*>(j.data())),
        cv::IMREAD_GRAYSCALE));
  const int w = decoded[0].cols, h = decoded[0].rows;
  ASSERT_TRUE(writer_.start(kLoopback, V4L2_PIX_FMT_MJPEG, w, h, schedule(frames_.jpeg, 8), 10,
                            false, &why_))
      << why_;
  V4l2Camera cam(loopbackConfig("MJPG"));
  ASSERT_TRUE(cam.start()) << cam.error();
  EXPECT_EQ(cam.pixelFormat(), "MJPG");
  const std::vector<Frame> got = captureEach(&cam, decoded, 40);
  gonio::vision::FrameMeasurer measurer = truthMeasurer();
  for (std::size_t k = 0; k < got.size(); ++k) {
    if (got[k].image.empty()) continue;
    measurer.reset();
    const auto out = measurer.measure(got[k].image);
    ASSERT_TRUE(out.result.ok()) << "at " << frames_.angles_deg[k] << " deg";
    EXPECT_NEAR(out.result.theta_rad / kDeg, frames_.angles_deg[k], 0.01);
    std::printf("rendered %+.4f deg, measured through v4l2loopback (MJPG) %+.4f deg\n",
                frames_.angles_deg[k], out.result.theta_rad / kDeg);
  }
}

// The writer goes away (the device no longer delivers, and with
// exclusive_caps=1 the node stops being a capture device): camera fault on
// every call, each within its timeout; when a writer is back, frames again
// from the same object.
TEST_F(LoopbackTest, WriterGoneIsACameraFaultThenFramesAgain) {
  const cv::Mat& a = frames_.grey[0];
  const cv::Mat& b = frames_.grey[1];
  ASSERT_TRUE(
      writer_.start(kLoopback, V4L2_PIX_FMT_GREY, a.cols, a.rows, {bytesOf(a)}, 10, true, &why_))
      << why_;
  V4l2Camera cam(loopbackConfig());
  ASSERT_TRUE(cam.start()) << cam.error();
  Frame f;
  ASSERT_EQ(cam.next(&f, milliseconds(3000)), FrameStatus::kOk) << cam.error();
  writer_.stop();
  const std::int64_t t0 = gonio::base::monotonicNs();
  FrameStatus s = FrameStatus::kOk;
  double longest_s = 0;
  while (s != FrameStatus::kError && secondsSince(t0) < 10) {
    const std::int64_t t = gonio::base::monotonicNs();
    s = cam.next(&f, milliseconds(100));
    longest_s = std::max(longest_s, secondsSince(t));
  }
  ASSERT_EQ(s, FrameStatus::kError);
  std::printf("camera fault %.2f s after the writer left; longest next(100 ms) %.2f s\n",
              secondsSince(t0), longest_s);
  EXPECT_NE(cam.error().find("v4l2 camera /dev/video10: no frame for 600 ms"), std::string::npos)
      << cam.error();
  const std::int64_t t_away = gonio::base::monotonicNs();
  while (secondsSince(t_away) < 1.5) {
    const std::int64_t t = gonio::base::monotonicNs();
    EXPECT_EQ(cam.next(&f, milliseconds(100)), FrameStatus::kError);
    longest_s = std::max(longest_s, secondsSince(t));
  }
  EXPECT_LT(longest_s, 1.0);  // 100 ms asked; the VM is slow
  EXPECT_NE(cam.error().find("is not a streaming video capture device now"), std::string::npos)
      << cam.error();
  ASSERT_TRUE(
      writer_.start(kLoopback, V4L2_PIX_FMT_GREY, b.cols, b.rows, {bytesOf(b)}, 10, true, &why_))
      << why_;
  bool back = false;
  const std::int64_t t1 = gonio::base::monotonicNs();
  while (!back && secondsSince(t1) < 20)
    back = cam.next(&f, milliseconds(200)) == FrameStatus::kOk && matchOf(f.image, {b}) == 0;
  EXPECT_TRUE(back) << "no frame after the writer came back: " << cam.error();
  std::printf("frames again %.2f s after the writer came back\n", secondsSince(t1));
  EXPECT_EQ(cam.error(), "");
  EXPECT_EQ(cam.buffers().reopened, 1u);
}

TEST_F(LoopbackTest, DiscoveryListsVividAndTheLoopbackNodeWithFormatsSizesAndRates) {
  const cv::Mat& a = frames_.grey[0];
  ASSERT_TRUE(
      writer_.start(kLoopback, V4L2_PIX_FMT_GREY, a.cols, a.rows, {bytesOf(a)}, 10, true, &why_))
      << why_;
  std::vector<CameraInfo> cams;
  std::string why;
  ASSERT_TRUE(listCameras("v4l2", &cams, &why)) << why;
  const CameraInfo* vivid = nullptr;
  const CameraInfo* loop = nullptr;
  for (const CameraInfo& c : cams) {
    std::printf("%s '%s' at %s: %zu modes\n", c.device.c_str(), c.model.c_str(), c.address.c_str(),
                c.modes.size());
    EXPECT_EQ(c.backend, "v4l2");
    if (c.device == gonio::test::nodeNamed("vivid-000-vid-cap")) vivid = &c;
    if (c.device == kLoopback) loop = &c;
    EXPECT_NE(c.device, gonio::test::nodeNamed("vivid-000-vid-out")) << "an output node is listed";
  }
  ASSERT_TRUE(vivid != nullptr) << "vivid's capture node is not listed";
  ASSERT_TRUE(loop != nullptr) << "the v4l2loopback node (with a writer) is not listed";
  auto has = [](const CameraInfo& c, const std::string& fmt, int w, int h) {
    for (const CameraMode& m : c.modes)
      if (m.pixel_format == fmt && m.width == w && m.height == h) return &m;
    return static_cast<const CameraMode*>(nullptr);
  };
  const CameraMode* vga = has(*vivid, "GREY", 640, 480);
  ASSERT_TRUE(vga != nullptr) << "vivid: no GREY 640x480 mode";
  EXPECT_GT(vga->max_fps, 0);
  EXPECT_GE(vga->max_fps, vga->min_fps);
  EXPECT_TRUE(has(*vivid, "YUYV", 320, 180)) << "vivid: no YUYV 320x180 mode";
  std::printf("vivid GREY 640x480: %.1f to %.1f fps\n", vga->min_fps, vga->max_fps);
  EXPECT_TRUE(has(*loop, "GREY", a.cols, a.rows)) << "v4l2loopback: not the writer's format";
}

// bench/README.md "Issue 8: V4L2" (not run by ctest; run with
// --gtest_also_run_disabled_tests --gtest_filter='*Throughput*'): frames
// through v4l2loopback at several writer rates, each frame checked against
// the written images (torn = none of them), and vivid at its fastest rate.
TEST_F(LoopbackTest, DISABLED_ThroughputAtWriterRates) {
  std::vector<LoopbackWriter::Bytes> raw;
  for (const cv::Mat& g : frames_.grey) raw.push_back(bytesOf(g));
  const int w = frames_.grey[0].cols, h = frames_.grey[0].rows;
  for (double fps : {10.0, 30.0, 60.0, 120.0}) {
    ASSERT_TRUE(writer_.start(kLoopback, V4L2_PIX_FMT_GREY, w, h, raw, fps, true, &why_)) << why_;
    V4l2Camera cam(loopbackConfig());
    ASSERT_TRUE(cam.start()) << cam.error();
    int torn = 0, frames = 0;
    const std::int64_t t0 = gonio::base::monotonicNs();
    Frame f;
    while (secondsSince(t0) < 5 && cam.next(&f, milliseconds(1000)) == FrameStatus::kOk) {
      ++frames;
      torn += matchOf(f.image, frames_.grey) < 0;
    }
    const double s = secondsSince(t0);
    std::printf(
        "v4l2loopback GREY %dx%d, writer at %.0f fps: %d frames in %.1f s (%.1f fps), "
        "%d torn, %llu dropped (sequence gaps)\n",
        w, h, fps, frames, s, frames / s, torn,
        static_cast<unsigned long long>(cam.stats().frames_dropped));
    cam.stop();
    writer_.stop();
  }
}
