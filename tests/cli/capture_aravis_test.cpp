// `gonio capture` and `gonio cameras` against Aravis' own fake GigE Vision
// camera, run in this process on 127.0.0.1 (real GVCP/GVSP over loopback):
//  - capture, opening the camera by address (no broadcast), of an axis sequence
//    rendered at known angles; `gonio calibrate axis` on the folder; `gonio
//    measure` of other known-angle frames within the vision accuracy;
//  - `gonio cameras`, whose discovery broadcasts: run inside a private network
//    namespace (unshare -rn, loopback only), so no broadcast leaves the machine.
#include <arv.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "cli_util.h"
#include "gonio/base/units.h"
#include "gonio/cli/scenes.h"
#include "gonio/io/csv_files.h"
#include "gonio/io/target_file.h"
#include "gonio/vision/render.h"

namespace gonio::cli {
namespace {

namespace fs = std::filesystem;
using base::kDeg;
using test::TempDir;

// The fake camera and the image it sends (copied whole into every frame it fills).
class FakeGigECamera {
 public:
  ~FakeGigECamera() {
    if (gv_) g_object_unref(gv_);
  }
  bool start() {
    gv_ = arv_gv_fake_camera_new("127.0.0.1", "GONIO01");
    if (gv_ == nullptr || !arv_gv_fake_camera_is_running(gv_)) return false;
    arv_fake_camera_set_fill_pattern(arv_gv_fake_camera_get_fake_camera(gv_), fill, this);
    return true;
  }
  void show(const cv::Mat& image) {
    std::lock_guard lock(mu_);
    image_ = image.clone();
  }

 private:
  static void fill(ArvBuffer* b, void* self, guint32, guint32, ArvPixelFormat) {
    auto* me = static_cast<FakeGigECamera*>(self);
    const int w = arv_buffer_get_image_width(b), h = arv_buffer_get_image_height(b);
    auto* data = static_cast<unsigned char*>(const_cast<void*>(arv_buffer_get_data(b, nullptr)));
    std::lock_guard lock(me->mu_);
    if (me->image_.cols == w && me->image_.rows == h && me->image_.isContinuous())
      std::memcpy(data, me->image_.data, static_cast<size_t>(w) * h);
    else
      std::memset(data, 0, static_cast<size_t>(w) * h);
  }

  ArvGvFakeCamera* gv_ = nullptr;
  std::mutex mu_;
  cv::Mat image_;
};

void startOrSkip(FakeGigECamera* fake) {
  if (fake->start()) return;
  std::printf("skip: Aravis' fake GigE Vision camera cannot run on 127.0.0.1 here\n");
  std::fflush(stdout);
  std::_Exit(77);
}

// Dong 2015's scene (640x480, the board turning about an axis in view), rendered
// as `gonio simulate` renders it.
struct Scene {
  ScenePreset preset = makeScene("dong", nominalTarget()).value();
  cv::Mat at(double angle_deg, std::uint64_t seed) const {
    vision::RenderOptions ro;
    ro.seed = seed;
    return vision::renderTarget(preset.camera, preset.target,
                                preset.axis.camFromTarget(angle_deg * kDeg), ro)
        .image;
  }
};

int pngsIn(const std::string& dir) {
  std::error_code ec;
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".png") ++n;
  return n;
}

// Shows frame k + 1 once capture has saved frame k: the sequence steps as fast
// as capture takes it, whatever the load.
void feedSequence(FakeGigECamera* fake, const std::vector<cv::Mat>& frames, const std::string& dir,
                  const std::atomic<bool>* stop) {
  for (size_t k = 1; k < frames.size() && !*stop; ++k) {
    while (pngsIn(dir) < static_cast<int>(k) && !*stop)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    fake->show(frames[k]);
  }
}

TEST(GonioCaptureAravis, CapturedSequenceCalibratesAndMeasuresKnownAngles) {
  TempDir d;
  const Scene scene;
  ASSERT_TRUE(io::writeTargetFile(d / "target.yaml", scene.preset.target).ok());
  std::vector<double> angles;
  std::vector<cv::Mat> frames;
  for (double a = 0; a <= 60; a += 6) {
    angles.push_back(a);
    frames.push_back(scene.at(a, 100 + angles.size()));
  }
  FakeGigECamera fake;
  fake.show(frames[0]);
  startOrSkip(&fake);
  std::atomic<bool> stop{false};
  std::thread feeder(feedSequence, &fake, std::cref(frames), d / "cap", &stop);
  const auto cap = test::runGonio(
      d, {"capture", "--camera", "aravis:device=127.0.0.1,width=640,height=480,frame_rate=20",
          "--target", "target.yaml", "--moved-deg", "3", "--count", std::to_string(frames.size()),
          "--timeout", "30", "--out", "cap"});
  stop = true;
  feeder.join();
  ASSERT_RUN_OK(cap);
  std::printf("%s", cap.out.c_str());
  // Every saved frame is the image the camera sent for its step, bit for bit.
  for (size_t k = 0; k < frames.size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "cap/c%05zu.png", k);
    const cv::Mat got = cv::imread(d / name, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(got.size(), frames[k].size()) << name;
    EXPECT_EQ(cv::norm(got, frames[k], cv::NORM_INF), 0) << name << " is not step " << k;
  }
  const auto cal = test::runGonio(
      d, {"calibrate", "axis", "--target", "target.yaml", "--images", "cap", "--out", "axis.yaml"});
  ASSERT_RUN_OK(cal);
  std::printf("%s", cal.out.c_str());

  // Other frames at known angles (the reference, step 0, is at 0 deg).
  fs::create_directory(d / "test");
  const std::vector<double> test_deg = {2.5, 17.75, 33.0, 46.25, 58.5};
  for (size_t i = 0; i < test_deg.size(); ++i)
    cv::imwrite(d / ("test/t" + std::to_string(i) + ".png"), scene.at(test_deg[i], 500 + i));
  ASSERT_RUN_OK(test::runGonio(d, {"measure", "--calibration", "axis.yaml", "--images", "test",
                                   "--out", "angles.csv", "-q"}));
  auto rows = io::readAnglesCsv(d / "angles.csv");
  ASSERT_TRUE(rows.ok()) << rows.error();
  ASSERT_EQ(rows->size(), test_deg.size());
  for (size_t i = 0; i < test_deg.size(); ++i) {
    const auto& r = rows->at(i);
    ASSERT_EQ(r.status, "ok") << r.frame;
    ASSERT_TRUE(r.angle_deg.has_value());
    // the vision accuracy the image pipeline tests hold (tests/cli/contract_test.cpp)
    EXPECT_NEAR(*r.angle_deg, test_deg[i], 0.05) << r.frame;
    std::printf("rendered %6.2f deg, measured after capture + calibrate axis %8.4f deg\n",
                test_deg[i], *r.angle_deg);
  }
}

// --- discovery in a private network namespace -------------------------------

constexpr const char* kInNetns = "GONIO_TEST_IN_NETNS";

std::string selfPath() {
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  return n > 0 ? std::string(buf, n) : std::string();
}

// Runs this test again inside `unshare -rn` with loopback up, or exits 77
// saying why it cannot; true when already inside.
bool insidePrivateNetwork(const std::string& test) {
  if (std::getenv(kInNetns)) return true;
  if (std::system("unshare -rn ip link set lo up >/dev/null 2>&1") != 0) {
    std::printf(
        "skip: no private network namespace with loopback up here (unshare -rn ip link set lo "
        "up fails: not permitted, or no unshare / ip)\n");
    std::fflush(stdout);
    std::_Exit(77);
  }
  const std::string cmd = std::string(kInNetns) +
                          "=1 unshare -rn sh -c 'ip link set lo up && exec \"$0\" \"$@\"' " +
                          test::quote(selfPath()) + " --gtest_filter=" + test;
  const int status = std::system(cmd.c_str());
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == 77) std::_Exit(77);
  EXPECT_EQ(code, 0) << "the test inside the private network namespace failed";
  return false;
}

TEST(GonioCamerasAravis, ListsTheFakeCameraInAPrivateNetwork) {
  if (!insidePrivateNetwork("GonioCamerasAravis.ListsTheFakeCameraInAPrivateNetwork")) return;
  FakeGigECamera fake;
  startOrSkip(&fake);
  TempDir d;
  const auto text = test::runGonio(d, {"cameras", "--backend", "aravis"});
  ASSERT_RUN_OK(text);
  std::printf("%s", text.out.c_str());
  EXPECT_CONTAINS(text.out, "aravis: 1 camera(s)");
  EXPECT_CONTAINS(text.out, "serial  GONIO01");
  EXPECT_CONTAINS(text.out, "address 127.0.0.1");
  const auto json = test::runGonio(d, {"cameras", "--json"});
  ASSERT_RUN_OK(json);
  EXPECT_CONTAINS(json.out, "{\"backend\": \"aravis\", \"built\": true, \"ok\": true");
  EXPECT_CONTAINS(json.out, "\"serial\": \"GONIO01\", \"address\": \"127.0.0.1\"");
}

}  // namespace
}  // namespace gonio::cli
