// The fake GigE Vision camera of the Aravis tests, run in the test process on
// 127.0.0.1 (Aravis' ArvGvFakeCamera: real GVCP/GVSP over loopback), and what
// they share. Including this moves the process, before main, into a network
// namespace of its own where permitted (loopback only): a discovery broadcast
// stays inside it, and no other process' fake camera (ctest -j runs these tests
// at once) shares GVCP port 3956 with ours; two fake cameras on one port made a
// test talk to the other's camera, and fail. Without a namespace, cameras are
// opened by address (no broadcast) and ctest runs these tests one at a time
// (RESOURCE_LOCK aravis_gvcp_port).
#pragma once

#include <arv.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include "camera_test_util.h"
#include "gonio/base/units.h"
#include "gonio/camera/factory.h"
#include "gonio/vision/render.h"
#include "private_network.h"

namespace gonio::test {

using camera::CameraConfig;

// Before main, while the process has one thread: every thread started later
// (Aravis', the fake camera's) is in the namespace too.
inline std::string private_network_why;
inline const bool kPrivateNetwork = enterPrivateNetwork(&private_network_why);

// The fake camera and the image it sends (copied into every frame it fills;
// Mono10/12/16 frames get each pixel v as v << bits over bits just below half,
// which rounds down, e.g. Mono16: v << 8 | 0x7f). start(genicam): with another
// GenICam description (deepMonoGenicam()).
class FakeGigECamera {
 public:
  ~FakeGigECamera() { stop(); }
  bool start(const std::string& genicam = "") {
    gv_ = arv_gv_fake_camera_new_full("127.0.0.1", "GONIO01",
                                      genicam.empty() ? nullptr : genicam.c_str());
    if (gv_ == nullptr || !arv_gv_fake_camera_is_running(gv_)) return false;
    arv_fake_camera_set_fill_pattern(fake(), fill, this);
    return true;
  }
  void stop() {
    if (gv_) g_object_unref(gv_);
    gv_ = nullptr;
  }
  void show(const cv::Mat& image) {
    std::lock_guard lock(mu_);
    image_ = image.clone();
  }
  int filled() const { return filled_.load(); }
  // Each GVSP packet is lost with this probability (the fake camera does not resend).
  void losePackets(double ratio) { g_object_set(gv_, "gvsp-lost-ratio", ratio, nullptr); }
  ArvFakeCamera* fake() { return arv_gv_fake_camera_get_fake_camera(gv_); }
  std::uint32_t reg(std::uint32_t address) {
    guint32 v = 0;
    arv_fake_camera_read_register(fake(), address, &v);
    return v;
  }

 private:
  static void fill(ArvBuffer* b, void* self, guint32, guint32, ArvPixelFormat format) {
    auto* me = static_cast<FakeGigECamera*>(self);
    const int w = arv_buffer_get_image_width(b), h = arv_buffer_get_image_height(b);
    const size_t n = static_cast<size_t>(w) * h;
    auto* data = static_cast<unsigned char*>(const_cast<void*>(arv_buffer_get_data(b, nullptr)));
    std::lock_guard lock(me->mu_);
    const bool fits = me->image_.cols == w && me->image_.rows == h && me->image_.isContinuous();
    const int bits = format == ARV_PIXEL_FORMAT_MONO_16   ? 8
                     : format == ARV_PIXEL_FORMAT_MONO_12 ? 4
                     : format == ARV_PIXEL_FORMAT_MONO_10 ? 2
                                                          : 0;
    if (bits > 0) {
      for (size_t i = 0; i < n; ++i) {  // little endian, as GVSP sends it
        const unsigned v = ((fits ? me->image_.data[i] : 0u) << bits) | ((1u << (bits - 1)) - 1);
        data[2 * i] = static_cast<unsigned char>(v & 0xff);
        data[2 * i + 1] = static_cast<unsigned char>(v >> 8);
      }
    } else if (fits) {
      std::memcpy(data, me->image_.data, n);
    } else {
      std::memset(data, 0, n);
    }
    ++me->filled_;
  }

  ArvGvFakeCamera* gv_ = nullptr;
  std::mutex mu_;
  cv::Mat image_;
  std::atomic<int> filled_{0};
};

// Aravis' fake camera's GenICam description with Mono10 and Mono12 added to
// its pixel formats (it has Mono8 and Mono16), written to `path`; false if not.
inline bool deepMonoGenicam(const std::string& path) {
  ArvFakeCamera* c = arv_fake_camera_new("GENICAM");
  size_t size = 0;
  const char* xml = c ? arv_fake_camera_get_genicam_xml(c, &size) : nullptr;
  std::string text = xml ? std::string(xml, size) : "";
  if (c) g_object_unref(c);
  const size_t at = text.find("<pValue>PixelFormatRegister</pValue>");
  if (at == std::string::npos) return false;
  text.insert(at, "<EnumEntry Name=\"Mono10\"><Value>" + std::to_string(ARV_PIXEL_FORMAT_MONO_10) +
                      "</Value></EnumEntry><EnumEntry Name=\"Mono12\"><Value>" +
                      std::to_string(ARV_PIXEL_FORMAT_MONO_12) + "</Value></EnumEntry>");
  std::FILE* f = std::fopen(path.c_str(), "w");
  const bool ok = f && std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (f) std::fclose(f);
  return ok;
}

// The in-plane scene (half size and cheap unless full) rendered at an angle.
inline cv::Mat renderAt(double angle_deg, bool full = false) {
  const CameraConfig s = syntheticConfig(!full);
  return vision::renderTarget(s.synthetic.camera, s.synthetic.target,
                              s.synthetic.axis.camFromTarget(angle_deg * base::kDeg),
                              s.synthetic.render)
      .image;
}

inline CameraConfig aravisConfig(int width, int height) {
  CameraConfig c;
  c.id = "gige0";
  c.backend = "aravis";
  c.aravis.device = "127.0.0.1";
  c.aravis.width = width;
  c.aravis.height = height;
  c.aravis.frame_rate = 50;
  c.aravis.buffers = 4;
  c.aravis.lost_after_ms = 600;
  c.aravis.reopen_every_ms = 200;
  return c;
}

// Starts the fake camera, or exits 77 saying why when it cannot run here. A
// port another process holds is a failure: the fake camera does not report a
// failed bind, and the driver would reach the other camera.
inline void startOrSkip(FakeGigECamera* fake, const std::string& genicam = "") {
  if (gvcpPortTaken("127.0.0.1")) {
    FAIL() << "GVCP port 3956 on 127.0.0.1 is held by another process ("
           << (kPrivateNetwork ? "in our own network namespace?"
                               : "no private network namespace: " + private_network_why)
           << ")";
  }
  if (fake->start(genicam)) return;
  std::printf("skip: Aravis' fake GigE Vision camera cannot run on 127.0.0.1 here\n");
  std::fflush(stdout);
  std::_Exit(77);
}

}  // namespace gonio::test
