// LibcameraCamera against libcamera 0.0.3 itself.
//   LibcameraVimc.*  run inside the project's VM with vimc loaded
//                    (run_in_vm.sh): libcamera's vimc pipeline drives the
//                    kernel's virtual media-controller camera, whose sensor
//                    shows 75 % colour bars. Without vimc they skip, unless
//                    GONIO_EXPECT_VIMC=1 (the VM run), where that is a failure.
//   LibcameraHost.*  run on a machine where libcamera sees no camera (the
//                    build host): the no-camera error paths. They skip where
//                    there is a camera.
// The process exits 77 (ctest: skipped) when every test it ran skipped.
#include "libcamera/libcamera_camera.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <thread>

#include "gonio/base/clock.h"
#include "gonio/camera/factory.h"
#include "gonio/daemon/config.h"

using namespace gonio::camera;
using std::chrono::milliseconds;

namespace {

const char* kVimc = "platform/vimc.0 Sensor B";

bool expectVimc() {
  const char* e = std::getenv("GONIO_EXPECT_VIMC");
  return e != nullptr && std::string(e) == "1";
}

std::vector<CameraInfo> cameras() {
  std::vector<CameraInfo> list;
  std::string why;
  EXPECT_TRUE(listCameras("libcamera", &list, &why)) << why;
  return list;
}

bool haveVimc() {
  for (const auto& c : cameras())
    if (c.device == kVimc) return true;
  return false;
}

#define REQUIRE_VIMC()                                                                \
  do {                                                                                \
    if (!haveVimc()) {                                                                \
      if (expectVimc()) FAIL() << "libcamera does not list " << kVimc;                \
      GTEST_SKIP() << "libcamera sees no " << kVimc << " (vimc runs in the test VM)"; \
    }                                                                                 \
  } while (0)

CameraConfig vimcConfig(const std::string& format = "BGR888") {
  CameraConfig c;
  c.id = "vimc";
  c.backend = "libcamera";
  c.buffer_frames = 4;
  c.libcamera.device = kVimc;
  c.libcamera.pixel_format = format;
  c.libcamera.width = 640;
  c.libcamera.height = 480;
  return c;
}

std::unique_ptr<LibcameraCamera> make(const CameraConfig& c) {
  std::string why;
  auto cam = makeCamera(c, &why);
  EXPECT_NE(cam, nullptr) << why;
  auto* lc = dynamic_cast<LibcameraCamera*>(cam.get());
  EXPECT_NE(lc, nullptr);
  cam.release();
  return std::unique_ptr<LibcameraCamera>(lc);
}

// The median grey of each of the 8 bars (white, yellow, cyan, green, magenta,
// red, blue, black), over the lower quarter of the image (vimc writes its
// text at the top) and the middle half of each bar.
std::array<double, 8> barLevels(const cv::Mat& grey) {
  std::array<double, 8> out{};
  const int w = grey.cols, h = grey.rows;
  for (int i = 0; i < 8; ++i) {
    const int x0 = w * i / 8 + w / 32, x1 = w * (i + 1) / 8 - w / 32;
    std::vector<unsigned char> v;
    for (int y = h * 3 / 4; y < h - 2; ++y)
      for (int x = x0; x < x1; ++x) v.push_back(grey.at<unsigned char>(y, x));
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    out[i] = v[v.size() / 2];
  }
  return out;
}

// Each bar's grey against BT.601 luma (0.299 R + 0.587 G + 0.114 B) of its
// colour, relative to the white bar: this also catches swapped R and B
// (yellow and cyan would trade places).
void expectColourBarLuma(const cv::Mat& grey, const std::string& what) {
  const std::array<double, 8> luma = {1.0, 0.886, 0.701, 0.587, 0.413, 0.299, 0.114, 0.0};
  const auto bars = barLevels(grey);
  std::printf("%s bars:", what.c_str());
  for (double b : bars) std::printf(" %.0f", b);
  std::printf("\n");
  EXPECT_GT(bars[0], 150) << what << ": the white (75 %) bar";
  EXPECT_LT(bars[0], 235) << what << ": the white (75 %) bar";
  for (int i = 1; i < 8; ++i) EXPECT_NEAR(bars[i], bars[0] * luma[i], 2.0) << what << ": bar " << i;
}

struct StreamResult {
  std::vector<Frame> frames;  // the first and the last, plus their count
  std::uint64_t count = 0;
  std::int64_t first_mono_ns = 0, last_mono_ns = 0, last_device_ns = 0;
  std::uint64_t last_sequence = 0;
  std::vector<double> latency_ms;  // sensor timestamp to next() returning the frame
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(p * (v.size() - 1))];
}

// Reads n frames, checking each: grey, the camera's size, timestamps strictly
// increasing (device and monotonic), never in the future, sequence increasing.
StreamResult stream(LibcameraCamera* cam, int n, const StreamResult* before = nullptr) {
  StreamResult r;
  if (before) {
    r.last_mono_ns = before->last_mono_ns;
    r.last_device_ns = before->last_device_ns;
  }
  const std::int64_t deadline = gonio::base::monotonicNs() + 120'000'000'000;
  Frame f;
  while (r.count < static_cast<std::uint64_t>(n) && gonio::base::monotonicNs() < deadline) {
    const FrameStatus s = cam->next(&f, milliseconds(3000));
    if (s == FrameStatus::kTimeout) continue;
    if (s != FrameStatus::kOk) {
      ADD_FAILURE() << "frame " << r.count << ": " << cam->error();
      break;
    }
    EXPECT_EQ(f.image.type(), CV_8UC1);
    EXPECT_EQ(f.image.cols, cam->width());
    EXPECT_EQ(f.image.rows, cam->height());
    EXPECT_EQ(f.camera_id, "vimc");
    EXPECT_GT(f.t_device_ns, r.last_device_ns) << "frame " << r.count;
    EXPECT_GT(f.t_capture_mono_ns, r.last_mono_ns) << "frame " << r.count;
    // vimc's sensor timestamps are CLOCK_MONOTONIC: they are the capture time
    EXPECT_EQ(f.t_capture_mono_ns, f.t_device_ns);
    const std::int64_t now = gonio::base::monotonicNs();
    EXPECT_LE(f.t_capture_mono_ns, now);
    r.latency_ms.push_back((now - f.t_capture_mono_ns) * 1e-6);
    if (r.count > 0) {
      EXPECT_GT(f.sequence, r.last_sequence);
    }
    if (r.count == 0) r.first_mono_ns = f.t_capture_mono_ns;
    r.last_device_ns = f.t_device_ns;
    r.last_mono_ns = f.t_capture_mono_ns;
    r.last_sequence = f.sequence;
    if (r.count == 0 || r.count + 1 == static_cast<std::uint64_t>(n)) r.frames.push_back(f);
    ++r.count;
  }
  EXPECT_EQ(r.count, static_cast<std::uint64_t>(n));
  return r;
}

// After stop(): every request queued came back (completed or cancelled), and
// the few allocated buffers went round many times.
void expectNoLeak(const LibcameraCamera& cam, std::uint64_t frames) {
  const auto c = cam.requestCounts();
  std::uint64_t uses = 0;
  for (auto u : c.buffer_uses) uses += u;
  std::printf("requests: queued %llu, completed %llu, cancelled %llu, %zu buffers\n",
              static_cast<unsigned long long>(c.queued),
              static_cast<unsigned long long>(c.completed),
              static_cast<unsigned long long>(c.cancelled), c.buffer_uses.size());
  EXPECT_EQ(c.queued, c.completed + c.cancelled);
  EXPECT_EQ(uses, c.completed);
  EXPECT_GE(c.completed, frames);
  ASSERT_FALSE(c.buffer_uses.empty());
  EXPECT_LE(c.buffer_uses.size(), 16u);
  for (size_t i = 0; i < c.buffer_uses.size(); ++i)
    EXPECT_GE(c.buffer_uses[i], frames / c.buffer_uses.size() / 2) << "buffer " << i;
}

TEST(LibcameraVimc, ListsSensorBWithItsModes) {
  REQUIRE_VIMC();
  for (const auto& c : cameras()) {
    if (c.device != kVimc) continue;
    EXPECT_EQ(c.backend, "libcamera");
    EXPECT_EQ(c.model, "Sensor B");
    auto has = [&](const char* format, int w, int h) {
      return std::any_of(c.modes.begin(), c.modes.end(), [&](const CameraMode& m) {
        return m.pixel_format == format && m.width == w && m.height == h;
      });
    };
    EXPECT_TRUE(has("BGR888", 640, 480));
    EXPECT_TRUE(has("RGB888", 1920, 1080));
    std::printf("%s: %s, %zu modes\n", c.device.c_str(), c.model.c_str(), c.modes.size());
  }
}

// Open file descriptors (the frame buffers' dmabufs among them) and mappings.
size_t openFds() {
  size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/fd")) n += !e.path().empty();
  return n;
}
size_t dmabufMappings() {
  std::ifstream maps("/proc/self/maps");
  size_t n = 0;
  for (std::string line; std::getline(maps, line);) n += line.find("/dmabuf:") != std::string::npos;
  return n;
}

// 300 frames (about 11 s at vimc's ~27 fps under emulation), then a restart;
// at the end every buffer's file descriptor and mapping is gone again (counted
// after a first start and stop: libcamera opens an eventfd of its own then).
TEST(LibcameraVimc, Streams300GreyFramesWithoutLeakThenRestarts) {
  REQUIRE_VIMC();
  auto cam = make(vimcConfig(""));  // the first format gonio converts: BGR888 on vimc
  ASSERT_TRUE(cam->start()) << cam->error();
  cam->stop();
  const size_t fds = openFds(), maps = dmabufMappings();
  ASSERT_TRUE(cam->start()) << cam->error();
  EXPECT_GT(openFds(), fds) << "the frame buffers are dmabufs";
  EXPECT_GT(dmabufMappings(), maps) << "the frame buffers are mapped";
  EXPECT_EQ(cam->pixelFormat(), "BGR888");
  std::printf("streaming %s %dx%d\n", cam->pixelFormat().c_str(), cam->width(), cam->height());
  const StreamResult a = stream(cam.get(), 300);
  const CameraStats s = cam->stats();
  cam->stop();
  ASSERT_EQ(a.frames.size(), 2u);
  const double secs = (a.last_mono_ns - a.first_mono_ns) * 1e-9;
  std::printf("300 frames in %.2f s (%.1f fps), %llu dropped, last sequence %llu\n", secs,
              299 / secs, static_cast<unsigned long long>(s.frames_dropped),
              static_cast<unsigned long long>(a.last_sequence));
  std::printf("sensor timestamp to next(): median %.2f ms, p99 %.2f ms, max %.2f ms\n",
              percentile(a.latency_ms, 0.5), percentile(a.latency_ms, 0.99),
              percentile(a.latency_ms, 1.0));
  for (size_t i = 0; i < a.latency_ms.size(); ++i)
    if (a.latency_ms[i] > 500) std::printf("  frame %zu: %.0f ms\n", i, a.latency_ms[i]);
  EXPECT_EQ(s.frames_delivered, 300u);
  // every sequence number skipped between the delivered frames was counted
  EXPECT_LE(a.last_sequence + 1 - 300, s.frames_dropped);
  expectColourBarLuma(a.frames[0].image, "BGR888 first frame");
  expectColourBarLuma(a.frames[1].image, "BGR888 frame 300");
  expectNoLeak(*cam, 300);

  ASSERT_TRUE(cam->start()) << cam->error();
  const StreamResult b = stream(cam.get(), 20, &a);
  cam->stop();
  expectNoLeak(*cam, 20);
  EXPECT_GT(b.last_sequence, a.last_sequence) << "Frame::sequence goes on across a restart";
  cam.reset();
  EXPECT_EQ(openFds(), fds);
  EXPECT_EQ(dmabufMappings(), maps);
}

TEST(LibcameraVimc, Rgb888GivesTheSameGrey) {
  REQUIRE_VIMC();
  CameraConfig c = vimcConfig("RGB888");
  c.libcamera.role = "video";  // StreamRole::VideoRecording; vimc treats every role alike
  auto cam = make(c);
  ASSERT_TRUE(cam->start()) << cam->error();
  EXPECT_EQ(cam->pixelFormat(), "RGB888");
  const StreamResult r = stream(cam.get(), 10);
  cam->stop();
  ASSERT_FALSE(r.frames.empty());
  expectColourBarLuma(r.frames[0].image, "RGB888");
  expectNoLeak(*cam, 10);
}

// goniod's acquisition thread asks with a 50 ms timeout, shorter than a
// frame time under emulation: timeouts, never an error.
TEST(LibcameraVimc, ShortTimeoutsAreTimeoutsNotErrors) {
  REQUIRE_VIMC();
  auto cam = make(vimcConfig());
  ASSERT_TRUE(cam->start()) << cam->error();
  int ok = 0, timeouts = 0, errors = 0;
  Frame f;
  const std::int64_t end = gonio::base::monotonicNs() + 5'000'000'000;
  while (gonio::base::monotonicNs() < end) {
    const FrameStatus s = cam->next(&f, milliseconds(50));
    ok += s == FrameStatus::kOk;
    timeouts += s == FrameStatus::kTimeout;
    if (s == FrameStatus::kError && errors++ < 3) ADD_FAILURE() << cam->error();
  }
  cam->stop();
  std::printf("5 s of next(50 ms): %d frames, %d timeouts, %d errors\n", ok, timeouts, errors);
  EXPECT_GT(ok, 10);
  EXPECT_EQ(errors, 0);
}

void expectStartFails(const CameraConfig& c, const std::vector<std::string>& words) {
  auto cam = make(c);
  EXPECT_FALSE(cam->start());
  Frame f;
  EXPECT_EQ(cam->next(&f, milliseconds(10)), FrameStatus::kError);  // and keeps the reason
  for (const auto& w : words) EXPECT_NE(cam->error().find(w), std::string::npos) << cam->error();
  std::printf("refused: %s\n", cam->error().c_str());
}

TEST(LibcameraVimc, RefusesWhatTheCameraCannotDo) {
  REQUIRE_VIMC();
  CameraConfig c = vimcConfig();
  c.libcamera.device = "platform/vimc.0 Sensor Z";
  expectStartFails(c, {"Sensor Z", "no such camera", kVimc});
  c = vimcConfig("YUYV");
  expectStartFails(c, {"does not offer YUYV", "BGR888", "RGB888"});
  c = vimcConfig();
  c.libcamera.exposure_us = 10000;  // vimc has Brightness, Contrast, Saturation only
  expectStartFails(c, {"exposure_us", "ExposureTime"});
}

TEST(LibcameraVimc, SecondUserOfTheCameraIsRefused) {
  REQUIRE_VIMC();
  auto first = make(vimcConfig());
  ASSERT_TRUE(first->start()) << first->error();
  expectStartFails(vimcConfig(), {"cannot acquire", kVimc});
  EXPECT_EQ(stream(first.get(), 5).count, 5u);
  first->stop();
  expectNoLeak(*first, 5);
}

bool writeFile(const char* path, const char* text) {
  std::FILE* f = std::fopen(path, "w");
  if (f == nullptr) return false;
  const bool ok = std::fputs(text, f) >= 0;
  return std::fclose(f) == 0 && ok;
}

// Unbinding the vimc platform device removes the camera under libcamera's
// feet (as unplugging would). The VM has no udevd, so libcamera hears of it
// only through the stream stopping: next() says so after lost_after_ms, and
// the reopen attempts that follow say the camera is gone. Only in the VM (it
// takes the camera away): last, after the other vimc tests.
TEST(LibcameraVimc, RemovedCameraIsAFaultNotACrash) {
  REQUIRE_VIMC();
  if (!expectVimc()) GTEST_SKIP() << "removes the vimc device: only in the test VM";
  CameraConfig c = vimcConfig();
  c.libcamera.lost_after_ms = 1500;
  c.libcamera.reopen_every_ms = 200;
  auto cam = make(c);
  ASSERT_TRUE(cam->start()) << cam->error();
  EXPECT_EQ(stream(cam.get(), 5).count, 5u);
  ASSERT_TRUE(writeFile("/sys/bus/platform/drivers/vimc/unbind", "vimc.0"));
  const std::int64_t t0 = gonio::base::monotonicNs();
  Frame f;
  FrameStatus s = FrameStatus::kOk;
  while (s != FrameStatus::kError && gonio::base::monotonicNs() - t0 < 30'000'000'000)
    s = cam->next(&f, milliseconds(500));
  ASSERT_EQ(s, FrameStatus::kError);
  std::printf("after %.1f s: %s\n", (gonio::base::monotonicNs() - t0) * 1e-9, cam->error().c_str());
  const std::string e = cam->error();
  EXPECT_NE(e.find("no frame for 1500 ms (a V4L2 device node is gone: removed)"), std::string::npos)
      << e;
  EXPECT_NE(e.find("reopening every 200 ms"), std::string::npos) << e;
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_EQ(cam->next(&f, milliseconds(100)), FrameStatus::kError);
  std::printf("reopening: %s\n", cam->error().c_str());
  // libcamera (no udevd) still lists the camera, held by the abandoned session
  EXPECT_NE(cam->error().find("cannot acquire"), std::string::npos) << cam->error();
  cam->stop();
}

bool hostHasCamera() { return !cameras().empty(); }

TEST(LibcameraHost, NoCameraAtAll) {
  if (hostHasCamera()) GTEST_SKIP() << "libcamera sees a camera here";
  CameraConfig c;
  c.backend = "libcamera";
  expectStartFails(c, {"(first found)", "libcamera sees no camera"});
  c.libcamera.device = kVimc;
  expectStartFails(c, {"no such camera", "libcamera sees none"});
}

TEST(LibcameraHost, NextBeforeStartSaysSo) {
  CameraConfig c;
  c.backend = "libcamera";
  auto cam = make(c);
  Frame f;
  EXPECT_EQ(cam->next(&f, milliseconds(1)), FrameStatus::kError);
  EXPECT_NE(cam->error().find("not started"), std::string::npos) << cam->error();
}

TEST(LibcameraConfigTest, ValidateNamesWhatIsWrong) {
  LibcameraConfig c;
  EXPECT_EQ(c.validate(), "");
  c.role = "raw";
  c.pixel_format = "MJPEG";
  c.width = 640;
  c.buffers = 65;
  c.exposure_us = -1;
  const std::string e = c.validate();
  for (const char* w : {"role 'raw'", "pixel_format 'MJPEG' is not one of R8", "width and height",
                        "buffers must be", "exposure_us"})
    EXPECT_NE(e.find(w), std::string::npos) << w << " in: " << e;
  EXPECT_TRUE(backendBuilt("libcamera"));
}

// goniod's reader (daemon/src/config.cpp) maps every key of the libcamera
// block, and a bad value is refused naming it.
TEST(LibcameraConfigTest, GoniodReadsTheLibcameraKeys) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("gonio-libcamera-" + std::to_string(::getpid()) + ".yaml"))
                               .string();
  auto load = [&](const std::string& format) {
    std::ofstream(path) << "axes:\n  - name: rudder\n    calibration: c.yaml\n    camera:\n"
                           "      backend: libcamera\n      libcamera:\n"
                           "        device: \"platform/vimc.0 Sensor B\"\n        role: video\n"
                           "        pixel_format: "
                        << format
                        << "\n        width: 640\n        height: 480\n"
                           "        exposure_us: 8000\n        gain: 2.5\n        frame_rate: 25\n"
                           "        buffers: 6\n        lost_after_ms: 2000\n"
                           "        reopen_every_ms: 500\n";
    return gonio::daemon::loadConfig(path);
  };
  auto c = load("NV12");
  std::filesystem::remove(path);
  ASSERT_TRUE(c.ok()) << c.error();
  const LibcameraConfig& l = c->axes.at(0).camera.libcamera;
  EXPECT_EQ(l.device, kVimc);
  EXPECT_EQ(l.role, "video");
  EXPECT_EQ(l.pixel_format, "NV12");
  EXPECT_EQ(l.width, 640);
  EXPECT_EQ(l.height, 480);
  EXPECT_EQ(l.exposure_us, 8000);
  EXPECT_EQ(l.gain, 2.5);
  EXPECT_EQ(l.frame_rate, 25);
  EXPECT_EQ(l.buffers, 6);
  EXPECT_EQ(l.lost_after_ms, 2000);
  EXPECT_EQ(l.reopen_every_ms, 500);
  auto bad = load("H264");
  std::filesystem::remove(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("pixel_format 'H264'"), std::string::npos) << bad.error();
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  const int rc = RUN_ALL_TESTS();
  const auto* u = testing::UnitTest::GetInstance();
  if (rc == 0 && u->test_to_run_count() > 0 && u->skipped_test_count() == u->test_to_run_count())
    return 77;
  return rc;
}
