// fake_gige_camera: Aravis' own fake GigE Vision camera (GVCP/GVSP on a real
// socket, 127.0.0.1 by default) serving target images rendered at known angles,
// for goniod's end-to-end test and benchmark through the Aravis backend.
//
// The angles are a staircase in wall time: frame k of the camera shows
// angle[floor(t / hold) mod N], t its fill time (CLOCK_REALTIME, the camera's
// own timestamp, which the fake camera also sends in the GVSP leader). Every
// frame it fills is written to --truth as "frame_id,timestamp_ns,angle_deg"
// (angle "nan" when the driver asked for a size the images do not have), so
// a test knows what every frame showed (all of it written when it stops, on
// SIGTERM, SIGINT or "quit"). Commands on stdin, one a line: "lost-ratio R"
// (each GVSP packet lost with probability R; the fake camera does not
// resend) and "quit". Prints "ready" on stdout once it serves.
#include <arv.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "gonio/base/units.h"
#include "gonio/io/calibration_file.h"
#include "gonio/vision/render.h"
#include "private_network.h"

namespace {

struct Options {
  std::string scene, address = "127.0.0.1", serial = "GONIO01", truth;
  double amplitude_deg = 20, hold_ms = 400, lost_ratio = 0, blur_px = 0.8, noise_grey = 1.5;
  int steps = 12;
};

// The images and the truth log, shared with the fake camera's thread. The
// camera thread only appends to `pending` (a file write there would delay the
// frame it stamped); the writer thread writes it out every 20 ms and at exit.
struct Server {
  std::vector<double> angles;
  std::vector<cv::Mat> images;
  std::int64_t hold_ns = 0;
  std::FILE* truth = nullptr;
  std::mutex mu;
  std::condition_variable cv;
  std::string pending;
  bool done = false;
};

// angle[k] = A sin(2 pi k / N): a rudder swept in steps, each held hold_ms.
std::vector<double> staircase(const Options& o) {
  std::vector<double> a;
  for (int k = 0; k < o.steps; ++k) a.push_back(o.amplitude_deg * std::sin(2 * M_PI * k / o.steps));
  return a;
}

bool render(const Options& o, Server* s, std::string* why) {
  auto f = gonio::io::readAxisCalibrationFile(o.scene);
  if (!f) {
    *why = f.error();
    return false;
  }
  gonio::vision::RenderOptions r;
  r.blur_sigma_px = o.blur_px;
  r.noise_sigma_grey = o.noise_grey;
  s->angles = staircase(o);
  for (size_t k = 0; k < s->angles.size(); ++k) {
    r.seed = k + 1;  // each image its own noise
    s->images.push_back(
        gonio::vision::renderTarget(f->camera, f->target,
                                    f->axis.camFromTarget(s->angles[k] * gonio::base::kDeg), r)
            .image);
  }
  return true;
}

// Called by the fake camera's thread for every frame, after it set the
// frame's id and timestamp (arvfakecamera.c, arv_fake_camera_fill_buffer).
// (The fake camera checked that the buffer holds width x height pixels.)
void fill(ArvBuffer* b, void* data, guint32, guint32, ArvPixelFormat format) {
  auto* s = static_cast<Server*>(data);
  const std::int64_t t = static_cast<std::int64_t>(arv_buffer_get_timestamp(b));
  const size_t k =
      static_cast<size_t>((t / s->hold_ns) % static_cast<std::int64_t>(s->images.size()));
  const cv::Mat& img = s->images[k];
  const int w = arv_buffer_get_image_width(b), h = arv_buffer_get_image_height(b);
  auto* out = static_cast<unsigned char*>(const_cast<void*>(arv_buffer_get_data(b, nullptr)));
  const bool fits = img.cols == w && img.rows == h && format == ARV_PIXEL_FORMAT_MONO_8;
  if (fits)
    std::memcpy(out, img.data, img.total());
  else
    std::memset(out, 0, static_cast<size_t>(w) * h * ARV_PIXEL_FORMAT_BIT_PER_PIXEL(format) / 8);
  char line[96];
  std::snprintf(line, sizeof line, "%llu,%lld,%s\n",
                static_cast<unsigned long long>(arv_buffer_get_frame_id(b)),
                static_cast<long long>(t), fits ? std::to_string(s->angles[k]).c_str() : "nan");
  std::lock_guard lock(s->mu);
  s->pending += line;
}

void writeTruth(Server* s) {
  std::unique_lock lock(s->mu);
  for (bool last = false; !last;) {
    s->cv.wait_for(lock, std::chrono::milliseconds(20), [s] { return s->done; });
    last = s->done;
    std::string out;
    out.swap(s->pending);
    lock.unlock();
    if (s->truth && !out.empty()) {
      std::fputs(out.c_str(), s->truth);
      std::fflush(s->truth);
    }
    lock.lock();
  }
}

// Reads stdin commands ("quit": stop; the end of input: serve until a signal).
void commands(ArvGvFakeCamera* gv) {
  std::string line;
  while (std::getline(std::cin, line)) {
    double r = 0;
    if (line == "quit") {
      ::kill(::getpid(), SIGTERM);
      return;
    }
    if (std::sscanf(line.c_str(), "lost-ratio %lf", &r) == 1) {
      g_object_set(gv, "gvsp-lost-ratio", r, nullptr);
      std::printf("lost-ratio %g\n", r);
    } else {
      std::printf("unknown command '%s' (lost-ratio R | quit)\n", line.c_str());
    }
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"Aravis' fake GigE Vision camera serving rendered target images at known angles"};
  app.add_option("--scene", o.scene, "axis calibration file: the camera, board and axis rendered")
      ->required();
  app.add_option("--address", o.address, "interface address or name to serve on");
  app.add_option("--serial", o.serial, "the camera's serial number");
  app.add_option("--truth", o.truth, "CSV of every frame filled: frame_id,timestamp_ns,angle_deg");
  app.add_option("--amplitude", o.amplitude_deg, "staircase amplitude, deg");
  app.add_option("--steps", o.steps, "angles in the staircase")->check(CLI::Range(1, 1000));
  app.add_option("--hold-ms", o.hold_ms, "how long each angle is shown")
      ->check(CLI::PositiveNumber);
  app.add_option("--lost-ratio", o.lost_ratio, "GVSP packet loss probability")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--blur", o.blur_px, "render blur, px");
  app.add_option("--noise", o.noise_grey, "render noise, grey levels");
  CLI11_PARSE(app, argc, argv);

  Server s;
  s.hold_ns = static_cast<std::int64_t>(o.hold_ms * 1e6);
  std::string why;
  if (!render(o, &s, &why)) {
    std::fprintf(stderr, "fake_gige_camera: %s\n", why.c_str());
    return 1;
  }
  if (!o.truth.empty() && (s.truth = std::fopen(o.truth.c_str(), "w")) == nullptr) {
    std::fprintf(stderr, "fake_gige_camera: cannot write %s: %s\n", o.truth.c_str(),
                 std::strerror(errno));
    return 1;
  }
  if (gonio::test::gvcpPortTaken(o.address.c_str())) {
    std::fprintf(stderr, "fake_gige_camera: GVCP port 3956 on %s is taken (another camera?)\n",
                 o.address.c_str());
    return 1;
  }
  // Every thread from here on leaves the stop signals to sigwait below.
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGTERM);
  sigaddset(&stop, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop, nullptr);
  ArvGvFakeCamera* gv = arv_gv_fake_camera_new(o.address.c_str(), o.serial.c_str());
  if (gv == nullptr || !arv_gv_fake_camera_is_running(gv)) {
    std::fprintf(stderr, "fake_gige_camera: cannot serve on %s\n", o.address.c_str());
    return 1;
  }
  std::thread writer(writeTruth, &s);
  g_object_set(gv, "gvsp-lost-ratio", o.lost_ratio, nullptr);
  arv_fake_camera_set_fill_pattern(arv_gv_fake_camera_get_fake_camera(gv), fill, &s);
  std::printf("ready %s on %s, %zu angles held %g ms\n", o.serial.c_str(), o.address.c_str(),
              s.angles.size(), o.hold_ms);
  std::fflush(stdout);
  std::thread(commands, gv).detach();
  int sig = 0;
  sigwait(&stop, &sig);  // SIGTERM, SIGINT or "quit": stop, with every frame in the truth log
  g_object_unref(gv);    // joins the camera's thread
  {
    std::lock_guard lock(s.mu);
    s.done = true;
  }
  s.cv.notify_all();
  writer.join();
  if (s.truth) std::fclose(s.truth);
  return 0;
}
