// AravisCamera against Aravis' own fake GigE Vision camera, run in this process
// on 127.0.0.1 (aravis_test_util.h: in a private network namespace where
// permitted): the driver talks real GVCP/GVSP over loopback, opening the
// camera by address.
#include <thread>

#include "aravis_test_util.h"
#include "gonio/base/clock.h"
#include "gonio/vision/frame_measurer.h"

using namespace gonio::camera;
using gonio::test::aravisConfig;
using gonio::test::FakeGigECamera;
using gonio::test::renderAt;
using gonio::test::startOrSkip;
using std::chrono::milliseconds;

namespace {

using gonio::base::kDeg;

class AravisCameraTest : public ::testing::Test {
 protected:
  void SetUp() override { startWith(renderAt(0)); }
  void startWith(const cv::Mat& image) {
    image_ = image;
    fake_.show(image_);
    startOrSkip(&fake_);
    if (HasFatalFailure()) return;
    cam_ = makeCamera(aravisConfig(image_.cols, image_.rows), &why_);
    ASSERT_TRUE(cam_) << why_;
    ASSERT_TRUE(cam_->start()) << cam_->error();
  }
  // The next frame within 2 s (failing the test otherwise).
  Frame grab() {
    Frame f;
    const FrameStatus s = cam_->next(&f, milliseconds(2000));
    EXPECT_EQ(s, FrameStatus::kOk) << cam_->error();
    return f;
  }
  FakeGigECamera fake_;
  cv::Mat image_;
  std::unique_ptr<Camera> cam_;
  std::string why_;
};

}  // namespace

TEST_F(AravisCameraTest, FramesAreTheRenderedImagesAtTheirAngles) {
  EXPECT_EQ(cam_->width(), image_.cols);
  EXPECT_EQ(cam_->height(), image_.rows);
  for (double angle : {-25.0, 3.5, 40.0}) {
    const cv::Mat want = renderAt(angle);
    fake_.show(want);
    // Frames already in flight carry the previous image; the new one follows.
    bool seen = false;
    for (int i = 0; i < 20 && !seen; ++i) {
      const Frame f = grab();
      if (f.image.empty()) break;
      ASSERT_EQ(f.image.type(), CV_8UC1);
      seen = f.image.size() == want.size() && cv::norm(f.image, want, cv::NORM_INF) == 0;
    }
    EXPECT_TRUE(seen) << "no frame equal to the image rendered at " << angle << " deg";
  }
}

// The full-quality 640x480 scene through GVSP, measured with its own truth as
// the calibration: the angle out is the angle the image was rendered at.
TEST(AravisCameraAngles, MeasuredAngleIsTheRenderedAngle) {
  FakeGigECamera fake;
  fake.show(renderAt(0, true));
  startOrSkip(&fake);
  if (::testing::Test::HasFatalFailure()) return;
  auto cam = makeCamera(aravisConfig(640, 480));
  ASSERT_TRUE(cam && cam->start()) << (cam ? cam->error() : "no camera");
  const CameraConfig scene = gonio::test::syntheticConfig(false);
  gonio::vision::AxisCalibration truth;
  truth.camera = scene.synthetic.camera;
  truth.target = scene.synthetic.target;
  truth.axis = scene.synthetic.axis;
  gonio::vision::FrameMeasurer measurer(truth);
  for (double angle : {-31.0, 7.25, 52.5}) {
    const cv::Mat want = renderAt(angle, true);
    fake.show(want);
    Frame f;
    for (int i = 0; i < 20; ++i) {  // skip frames in flight with the previous image
      ASSERT_EQ(cam->next(&f, milliseconds(2000)), FrameStatus::kOk) << cam->error();
      if (cv::norm(f.image, want, cv::NORM_INF) == 0) break;
    }
    const auto out = measurer.measure(f.image);
    ASSERT_TRUE(out.result.ok()) << "at " << angle << " deg";
    EXPECT_NEAR(out.result.theta_rad / kDeg, angle, 0.01);
    std::printf("rendered %+.4f deg, measured through Aravis %+.4f deg\n", angle,
                out.result.theta_rad / kDeg);
  }
}

TEST_F(AravisCameraTest, SequenceCountsFrameIdsAndTimesAreNow) {
  std::uint64_t last = 0;
  std::int64_t last_t = 0;
  for (int i = 0; i < 20; ++i) {
    const Frame f = grab();
    if (f.image.empty()) break;
    if (i > 0) {
      EXPECT_GT(f.sequence, last);
      EXPECT_GT(f.t_capture_mono_ns, last_t);
    }
    const std::int64_t age = gonio::base::monotonicNs() - f.t_capture_mono_ns;
    EXPECT_GE(age, 0);
    EXPECT_LT(age, 500000000);  // received within the last 0.5 s
    EXPECT_EQ(f.camera_id, "gige0");
    last = f.sequence;
    last_t = f.t_capture_mono_ns;
  }
  const CameraStats s = cam_->stats();
  EXPECT_EQ(s.frames_delivered, 20u);
  // Every frame id the camera sent is either delivered or counted as dropped.
  EXPECT_EQ(last, s.frames_delivered + s.frames_dropped);
}

TEST_F(AravisCameraTest, LostPacketsCostFramesThatAreCountedNeverWrongImages) {
  fake_.losePackets(0.01);  // ~55 packets a frame: about 4 frames in 10 incomplete
  std::uint64_t last = 0;
  for (int i = 0; i < 40; ++i) {
    const Frame f = grab();
    if (f.image.empty()) break;
    EXPECT_EQ(cv::norm(f.image, image_, cv::NORM_INF), 0) << "frame " << f.sequence;
    EXPECT_GT(f.sequence, last);
    last = f.sequence;
  }
  const CameraStats s = cam_->stats();
  EXPECT_EQ(s.frames_delivered, 40u);
  EXPECT_GT(s.frames_dropped, 0u);
  EXPECT_EQ(last, s.frames_delivered + s.frames_dropped);
  // no more drops than frames the camera sent
  EXPECT_LE(s.frames_delivered + s.frames_dropped, static_cast<std::uint64_t>(fake_.filled()));
  std::printf("40 frames delivered, %llu dropped at 1 %% packet loss\n",
              static_cast<unsigned long long>(s.frames_dropped));
}

TEST_F(AravisCameraTest, LostCameraIsAnErrorAndComesBackWithoutANewObject) {
  grab();
  fake_.stop();
  FrameStatus s = FrameStatus::kOk;
  const auto t0 = std::chrono::steady_clock::now();
  double longest_s = 0;
  while (s != FrameStatus::kError && gonio::test::secondsSince(t0) < 10) {
    Frame f;
    const auto t = std::chrono::steady_clock::now();
    s = cam_->next(&f, milliseconds(100));
    longest_s = std::max(longest_s, gonio::test::secondsSince(t));
  }
  ASSERT_EQ(s, FrameStatus::kError);
  std::printf("camera fault after %.2f s; longest next(100 ms) %.2f s\n",
              gonio::test::secondsSince(t0), longest_s);
  EXPECT_LT(longest_s, 0.5);
  EXPECT_NE(cam_->error().find("aravis camera 127.0.0.1"), std::string::npos) << cam_->error();
  EXPECT_NE(cam_->error().find("no frame for 600 ms"), std::string::npos) << cam_->error();

  // While it is away: camera fault on every call, each within its timeout.
  const auto t_away = std::chrono::steady_clock::now();
  longest_s = 0;
  while (gonio::test::secondsSince(t_away) < 1.5) {
    Frame f;
    const auto t = std::chrono::steady_clock::now();
    EXPECT_EQ(cam_->next(&f, milliseconds(100)), FrameStatus::kError);
    longest_s = std::max(longest_s, gonio::test::secondsSince(t));
  }
  EXPECT_LT(longest_s, 0.5);
  EXPECT_NE(cam_->error().find("aravis camera 127.0.0.1"), std::string::npos) << cam_->error();

  const cv::Mat want = renderAt(12.25);
  fake_.show(want);
  ASSERT_TRUE(fake_.start());
  bool back = false;
  longest_s = 0;
  const auto t1 = std::chrono::steady_clock::now();
  while (!back && gonio::test::secondsSince(t1) < 20) {
    Frame f;
    const auto t = std::chrono::steady_clock::now();
    if (cam_->next(&f, milliseconds(100)) == FrameStatus::kOk)
      back = cv::norm(f.image, want, cv::NORM_INF) == 0;
    longest_s = std::max(longest_s, gonio::test::secondsSince(t));
  }
  EXPECT_TRUE(back) << "no frame after the camera came back: " << cam_->error();
  std::printf("back after %.2f s; longest next(100 ms) meanwhile %.2f s\n",
              gonio::test::secondsSince(t1), longest_s);
  EXPECT_LT(longest_s, 0.5);
  EXPECT_EQ(cam_->error(), "");
}

TEST(AravisCameraConfig, BadOptionsAreNamed) {
  CameraConfig c = aravisConfig(320, 240);
  c.aravis.pixel_format = "RGB8";
  c.aravis.buffers = 0;
  c.aravis.trigger = "Line 1";
  c.aravis.packet_size = 100;
  c.aravis.socket_buffer_bytes = 10;
  c.aravis.stream_priority = "max";
  const std::string w = c.validate();
  EXPECT_NE(w.find("pixel_format 'RGB8'"), std::string::npos) << w;
  EXPECT_NE(w.find("buffers must be 1 to 64 (got 0)"), std::string::npos) << w;
  EXPECT_NE(w.find("trigger 'Line 1' is not free, software or an input line"), std::string::npos)
      << w;
  EXPECT_NE(w.find("packet_size must be 0 (negotiate) or 220 to 65500 bytes (got 100)"),
            std::string::npos)
      << w;
  EXPECT_NE(w.find("socket_buffer_bytes must be 0 (four frames) or 4096"), std::string::npos) << w;
  EXPECT_NE(w.find("stream_priority 'max'"), std::string::npos) << w;
}

TEST(AravisCameraConfig, NoCameraAtTheAddressIsAClearStartError) {
  CameraConfig c = aravisConfig(320, 240);
  c.aravis.device = "127.0.0.2";  // loopback, but nothing answers
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam);
  EXPECT_FALSE(cam->start());
  EXPECT_NE(cam->error().find("aravis camera 127.0.0.2: cannot open"), std::string::npos)
      << cam->error();
}
