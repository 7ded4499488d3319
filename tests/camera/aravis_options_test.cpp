// AravisCamera's options against Aravis' fake GigE Vision camera (in this
// process, aravis_test_util.h): triggers, timestamps, Mono16, GigE transport,
// and, in a private network namespace only, discovery (open by serial or id,
// listAravisCameras with modes). The fake camera's registers say what the
// driver set (arvfakecamera.h).
#include <cstdio>
#include <thread>

#include "aravis_test_util.h"
#include "gonio/base/clock.h"

using namespace gonio::camera;
using gonio::test::aravisConfig;
using gonio::test::FakeGigECamera;
using gonio::test::renderAt;
using gonio::test::startOrSkip;
using std::chrono::milliseconds;

namespace {

constexpr std::uint32_t kTriggerMode = ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE;
constexpr std::uint32_t kTriggerSource =
    ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOURCE;  // 0 Line0, 1 Software
constexpr std::uint32_t kPacketSize = 0xd04;  // GigE Vision bootstrap: SCPS0, size in bits 0-15

// A fake camera showing `image` and a started driver with `c`, or a failure.
struct Rig {
  FakeGigECamera fake;
  cv::Mat image;
  std::unique_ptr<Camera> cam;
};

void startRig(Rig* r, const CameraConfig& c, const cv::Mat& image) {
  r->image = image;
  r->fake.show(image);
  startOrSkip(&r->fake);
  if (::testing::Test::HasFatalFailure()) return;
  r->cam = makeCamera(c);
  ASSERT_TRUE(r->cam && r->cam->start()) << (r->cam ? r->cam->error() : "invalid config");
}

bool sameImage(const Frame& f, const cv::Mat& want) {
  return f.image.size() == want.size() && cv::norm(f.image, want, cv::NORM_INF) == 0;
}

void skipWithoutPrivateNetwork() {
  if (!gonio::test::kPrivateNetwork)
    GTEST_SKIP() << "discovery broadcasts on every interface; it runs only in a private network "
                    "namespace, which is not permitted here ("
                 << gonio::test::private_network_why << ")";
}

}  // namespace

TEST(AravisTrigger, SoftwareTriggerGivesOneFramePerFrameAskedFor) {
  Rig r;
  CameraConfig c = aravisConfig(320, 240);
  c.aravis.trigger = "software";
  ASSERT_NO_FATAL_FAILURE(startRig(&r, c, renderAt(5)));
  EXPECT_EQ(r.fake.reg(kTriggerMode), 1u);
  EXPECT_EQ(r.fake.reg(kTriggerSource), 1u);
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_EQ(r.fake.filled(), 0) << "frames sent without a trigger";
  for (int i = 0; i < 5; ++i) {
    Frame f;
    ASSERT_EQ(r.cam->next(&f, milliseconds(2000)), FrameStatus::kOk) << r.cam->error();
    EXPECT_TRUE(sameImage(f, r.image));
  }
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_EQ(r.fake.filled(), 5) << "one frame per next(), none after";
}

TEST(AravisTrigger, HardwareTriggerWaitsForItsLine) {
  Rig r;
  CameraConfig c = aravisConfig(320, 240);
  c.aravis.trigger = "Line0";
  ASSERT_NO_FATAL_FAILURE(startRig(&r, c, renderAt(5)));
  EXPECT_EQ(r.fake.reg(kTriggerMode), 1u);
  EXPECT_EQ(r.fake.reg(kTriggerSource), 0u);
  Frame f;
  EXPECT_EQ(r.cam->next(&f, milliseconds(300)), FrameStatus::kTimeout) << r.cam->error();
  EXPECT_EQ(r.fake.filled(), 0) << "the fake camera's Line0 never fires";
}

TEST(AravisTrigger, AnUnknownLineIsAClearStartError) {
  FakeGigECamera fake;
  startOrSkip(&fake);
  if (::testing::Test::HasFatalFailure()) return;
  CameraConfig c = aravisConfig(320, 240);
  c.aravis.trigger = "Line7";  // the fake camera has Line0 and Software
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam);
  EXPECT_FALSE(cam->start());
  EXPECT_NE(cam->error().find("cannot set trigger Line7"), std::string::npos) << cam->error();
}

// The fake camera stamps a frame with the host's CLOCK_REALTIME when it fills
// it (its GevTimestampTickFrequency is 1 GHz), then sends it: its own stamp
// is a little before the driver's arrival stamp.
TEST(AravisTimestamps, DeviceTimeIsTheCamerasOwnAndCaptureTimeTheArrival) {
  Rig r;
  ASSERT_NO_FATAL_FAILURE(startRig(&r, aravisConfig(320, 240), renderAt(0)));
  std::int64_t last_device = 0;
  for (int i = 0; i < 10; ++i) {
    Frame f;
    ASSERT_EQ(r.cam->next(&f, milliseconds(2000)), FrameStatus::kOk) << r.cam->error();
    const std::int64_t wall = gonio::base::realtimeNs(), mono = gonio::base::monotonicNs();
    ASSERT_NE(f.t_device_ns, 0);
    EXPECT_LE(f.t_device_ns, f.t_capture_wall_ns);
    EXPECT_LT(f.t_capture_wall_ns - f.t_device_ns, 50'000'000) << "sent and received on loopback";
    // the same instant on both host clocks (to 1 ms: the two clock reads above)
    EXPECT_NEAR(static_cast<double>(mono - f.t_capture_mono_ns),
                static_cast<double>(wall - f.t_capture_wall_ns), 1e6);
    if (last_device) {
      EXPECT_GT(f.t_device_ns, last_device);
    }
    last_device = f.t_device_ns;
  }
}

// Mono16 (the fake camera's only format deeper than 8 bit) is scaled to 8 bit:
// the high byte, rounded by the low one (0x7f rounds down).
TEST(AravisPixelFormats, Mono16IsScaledTo8Bit) {
  Rig r;
  CameraConfig c = aravisConfig(320, 240);
  c.aravis.pixel_format = "Mono16";
  ASSERT_NO_FATAL_FAILURE(startRig(&r, c, renderAt(-12)));
  EXPECT_EQ(r.fake.reg(ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT),
            static_cast<std::uint32_t>(ARV_PIXEL_FORMAT_MONO_16));
  Frame f;
  ASSERT_EQ(r.cam->next(&f, milliseconds(2000)), FrameStatus::kOk) << r.cam->error();
  ASSERT_EQ(f.image.type(), CV_8UC1);
  EXPECT_TRUE(sameImage(f, r.image));
}

// Mono10 and Mono12 (added to the fake camera's GenICam description: it has
// Mono8 and Mono16 only), scaled to 8 bit the same way.
TEST(AravisPixelFormats, Mono10And12AreScaledTo8Bit) {
  gonio::test::TempDir dir;
  const std::string genicam = dir.file("fake-camera-mono10-12.xml");
  ASSERT_TRUE(gonio::test::deepMonoGenicam(genicam));
  for (const char* format : {"Mono10", "Mono12"}) {
    FakeGigECamera fake;
    const cv::Mat want = renderAt(format[5] == '0' ? 17 : -23);
    fake.show(want);
    startOrSkip(&fake, genicam);
    if (::testing::Test::HasFatalFailure()) return;
    CameraConfig c = aravisConfig(320, 240);
    c.aravis.pixel_format = format;
    auto cam = makeCamera(c);
    ASSERT_TRUE(cam && cam->start()) << format << ": " << (cam ? cam->error() : "");
    EXPECT_EQ(fake.reg(ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT),
              static_cast<std::uint32_t>(format[5] == '0' ? ARV_PIXEL_FORMAT_MONO_10
                                                          : ARV_PIXEL_FORMAT_MONO_12));
    Frame f;
    ASSERT_EQ(cam->next(&f, milliseconds(2000)), FrameStatus::kOk)
        << format << ": " << cam->error();
    EXPECT_TRUE(sameImage(f, want)) << format;
  }
}

// The receive buffer of the driver's stream socket, as `ss` reads it from
// the kernel (which doubles what setsockopt asked for); 0 if not found.
long streamSocketBuffer(long asked) {
  std::FILE* p = ::popen("ss -uamn 2>/dev/null", "r");
  if (p == nullptr) return 0;
  char line[512];
  long found = 0;
  const std::string want = "rb" + std::to_string(2 * asked) + ",";
  while (std::fgets(line, sizeof line, p))
    if (std::string(line).find(want) != std::string::npos) found = 2 * asked;
  ::pclose(p);
  return found;
}

TEST(AravisTransport, PacketSizeAndSocketBufferAreApplied) {
  Rig r;
  CameraConfig c = aravisConfig(320, 240);
  c.aravis.packet_size = 8000;
  c.aravis.socket_buffer_bytes = 1 << 20;
  c.aravis.packet_resend = false;
  ASSERT_NO_FATAL_FAILURE(startRig(&r, c, renderAt(20)));
  EXPECT_EQ(r.fake.reg(kPacketSize) & 0xffff, 8000u);
  for (int i = 0; i < 5; ++i) {
    Frame f;
    ASSERT_EQ(r.cam->next(&f, milliseconds(2000)), FrameStatus::kOk) << r.cam->error();
    EXPECT_TRUE(sameImage(f, r.image)) << "10 packets a frame instead of 56";
  }
  EXPECT_EQ(streamSocketBuffer(1 << 20), 2l << 20) << "no UDP socket with a 1 MiB receive buffer";
}

TEST(AravisTransport, TheSocketBufferHoldsFourFramesByDefault) {
  Rig r;
  ASSERT_NO_FATAL_FAILURE(startRig(&r, aravisConfig(320, 240), renderAt(20)));
  Frame f;
  ASSERT_EQ(r.cam->next(&f, milliseconds(2000)), FrameStatus::kOk) << r.cam->error();
  std::FILE* max = std::fopen("/proc/sys/net/core/rmem_max", "r");
  long rmem_max = 0;
  ASSERT_TRUE(max && std::fscanf(max, "%ld", &rmem_max) == 1);
  std::fclose(max);
  const long four = 4l * 320 * 240;
  EXPECT_EQ(streamSocketBuffer(std::min(four, rmem_max)), 2 * std::min(four, rmem_max));
}

TEST(AravisDiscovery, OpensBySerialAndByIdAndSaysWhenNoneMatches) {
  skipWithoutPrivateNetwork();
  FakeGigECamera fake;
  const cv::Mat want = renderAt(33);
  fake.show(want);
  startOrSkip(&fake);
  if (::testing::Test::HasFatalFailure()) return;
  for (const char* device : {"GONIO01", "Aravis-Fake-GONIO01"}) {
    CameraConfig c = aravisConfig(320, 240);
    c.aravis.device = device;
    auto cam = makeCamera(c);
    ASSERT_TRUE(cam && cam->start()) << device << ": " << (cam ? cam->error() : "");
    Frame f;
    ASSERT_EQ(cam->next(&f, milliseconds(2000)), FrameStatus::kOk)
        << device << ": " << cam->error();
    EXPECT_TRUE(sameImage(f, want)) << device;
  }
  CameraConfig c = aravisConfig(320, 240);
  c.aravis.device = "NOSUCH42";
  auto cam = makeCamera(c);
  EXPECT_FALSE(cam->start());
  EXPECT_NE(cam->error().find("aravis camera NOSUCH42: cannot open"), std::string::npos)
      << cam->error();
}

TEST(AravisDiscovery, ListsTheFakeCameraWithItsModes) {
  skipWithoutPrivateNetwork();
  FakeGigECamera fake;
  startOrSkip(&fake);
  if (::testing::Test::HasFatalFailure()) return;
  std::vector<CameraInfo> cams;
  std::string why;
  ASSERT_TRUE(listCameras("aravis", &cams, &why)) << why;
  ASSERT_EQ(cams.size(), 1u) << "only our fake camera is in this network namespace";
  const CameraInfo& i = cams[0];
  EXPECT_EQ(i.backend, "aravis");
  EXPECT_EQ(i.device, "Aravis-Fake-GONIO01");
  EXPECT_EQ(i.serial, "GONIO01");
  EXPECT_EQ(i.address, "127.0.0.1");
  EXPECT_EQ(i.model, "Aravis Fake");
  std::vector<std::string> formats;
  for (const CameraMode& m : i.modes) {
    formats.push_back(m.pixel_format);
    EXPECT_EQ(m.width, ARV_FAKE_CAMERA_SENSOR_WIDTH) << m.pixel_format;
    EXPECT_EQ(m.height, ARV_FAKE_CAMERA_SENSOR_HEIGHT) << m.pixel_format;
    EXPECT_GT(m.min_fps, 0) << m.pixel_format;
    EXPECT_GE(m.max_fps, 200) << m.pixel_format;
  }
  for (const char* want : {"Mono8", "Mono16", "BayerRG8"})
    EXPECT_NE(std::find(formats.begin(), formats.end(), want), formats.end()) << want;
  // The listing opened and closed the camera: the driver can take it now.
  auto cam = makeCamera(aravisConfig(320, 240));
  EXPECT_TRUE(cam && cam->start()) << (cam ? cam->error() : "");
}
