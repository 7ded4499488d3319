// The V4L2 backend on the host: its options are checked in words, and a node
// that is missing or is not a V4L2 device is a clear start() error.
#include "gonio/daemon/config.h"

#include <gtest/gtest.h>

#include "gonio/camera/factory.h"
#include "temp_dir.h"
#include "v4l2/v4l2_camera.h"

using namespace gonio::camera;

namespace {

CameraConfig v4l2Config() {
  CameraConfig c;
  c.backend = "v4l2";
  c.v4l2.device = "/dev/video0";
  return c;
}

}  // namespace

TEST(V4l2Config, DefaultsAreValidAndTheBackendIsBuilt) {
  EXPECT_EQ(v4l2Config().validate(), "");
  EXPECT_TRUE(backendBuilt("v4l2"));
}

TEST(V4l2Config, BadOptionsAreNamed) {
  CameraConfig c = v4l2Config();
  c.v4l2.pixel_format = "RGB3";
  c.v4l2.width = 640;  // no height
  c.v4l2.buffers = 1;
  c.v4l2.frame_rate = -5;
  c.v4l2.lost_after_ms = 0;
  const std::string w = c.validate();
  EXPECT_NE(w.find("v4l2: pixel_format 'RGB3' is not one of GREY, Y10, Y12, Y16, YUYV, MJPG"),
            std::string::npos)
      << w;
  EXPECT_NE(w.find("width and height must both be above 0, or both 0 (got 640x0)"),
            std::string::npos)
      << w;
  EXPECT_NE(w.find("buffers must be 2 to 64 (got 1)"), std::string::npos) << w;
  EXPECT_NE(w.find("exposure_us and frame_rate must be finite numbers, 0 or more"),
            std::string::npos)
      << w;
  EXPECT_NE(w.find("lost_after_ms and reopen_every_ms must be 1 ms or more"), std::string::npos)
      << w;
  std::string why;
  EXPECT_EQ(makeCamera(c, &why), nullptr);
  EXPECT_NE(why.find("pixel_format 'RGB3'"), std::string::npos) << why;
}

TEST(V4l2Camera, AMissingNodeIsAClearStartError) {
  CameraConfig c = v4l2Config();
  c.v4l2.device = "/dev/gonio-no-such-video";
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam);
  EXPECT_FALSE(cam->start());
  EXPECT_EQ(cam->error(),
            "v4l2 camera /dev/gonio-no-such-video: cannot open: No such file or directory");
  gonio::camera::Frame f;
  EXPECT_EQ(cam->next(&f, std::chrono::milliseconds(10)), FrameStatus::kError);
  EXPECT_NE(cam->error().find("not started"), std::string::npos) << cam->error();
}

TEST(V4l2Camera, ANodeThatIsNotV4l2IsAClearStartError) {
  CameraConfig c = v4l2Config();
  c.v4l2.device = "/dev/null";
  V4l2Camera cam(c);
  EXPECT_FALSE(cam.start());
  EXPECT_NE(cam.error().find("v4l2 camera /dev/null: not a V4L2 device (VIDIOC_QUERYCAP)"),
            std::string::npos)
      << cam.error();
  EXPECT_EQ(cam.buffers().in_driver, -1);
}

TEST(V4l2Discovery, ListingNeverFailsAndListsOnlyCaptureNodes) {
  std::vector<CameraInfo> cams;
  std::string why;
  ASSERT_TRUE(listCameras("v4l2", &cams, &why)) << why;
  for (const CameraInfo& c : cams) {
    EXPECT_EQ(c.backend, "v4l2");
    EXPECT_EQ(c.device.rfind("/dev/video", 0), 0u) << c.device;
  }
}

// goniod.yaml's camera.v4l2 block reaches V4l2Config key by key.
TEST(V4l2Config, GoniodReadsEveryKeyOfTheV4l2Block) {
  gonio::test::TempDir dir;
  const std::string path = dir / "goniod.yaml";
  gonio::test::writeText(path, R"(axes:
  - name: rudder
    calibration: cal.yaml
    camera:
      backend: v4l2
      v4l2: {device: /dev/video10, pixel_format: YUYV, width: 640, height: 480, frame_rate: 25,
             exposure_us: 2500, gain: 7, buffers: 6, lost_after_ms: 900, reopen_every_ms: 300}
)");
  auto c = gonio::daemon::loadConfig(path);
  ASSERT_TRUE(c.ok()) << c.error();
  const V4l2Config& v = c->axes.at(0).camera.v4l2;
  EXPECT_EQ(c->axes[0].camera.backend, "v4l2");
  EXPECT_EQ(v.device, "/dev/video10");
  EXPECT_EQ(v.pixel_format, "YUYV");
  EXPECT_EQ(v.width, 640);
  EXPECT_EQ(v.height, 480);
  EXPECT_EQ(v.frame_rate, 25);
  EXPECT_EQ(v.exposure_us, 2500);
  EXPECT_EQ(v.gain, 7);
  EXPECT_EQ(v.buffers, 6);
  EXPECT_EQ(v.lost_after_ms, 900);
  EXPECT_EQ(v.reopen_every_ms, 300);
}
