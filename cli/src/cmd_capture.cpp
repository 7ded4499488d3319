// `gonio capture`: frames from a camera saved to a folder for `gonio calibrate`
// (intrinsics from views of the board, `calibrate axis` from a rotation
// sequence), on a key press, every N seconds or when the board has moved
// enough, with live feedback on stderr.
#include <poll.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>

#include "capture.h"
#include "command.h"
#include "gonio/camera/camera_spec.h"
#include "gonio/camera/factory.h"
#include "gonio/io/calibration_file.h"
#include "gonio/io/target_file.h"

namespace gonio::cli {

namespace {

using Clock = std::chrono::steady_clock;

struct CaptureArgs {
  std::string camera, out, target, intrinsics;
  double every_s = 0, moved_px = 0, moved_deg = 0, timeout_s = 10;
  double still_px = 0;  // > 0: save only when the board moved less since the frame before
  int count = 0;
  bool append = false;
  int key_fd = 0;  // Enter on this descriptor saves a frame (key mode)
};

enum class Trigger { kKey, kEvery, kMovedPx, kMovedDeg };

volatile std::sig_atomic_t g_stop = 0;
void onStopSignal(int) { g_stop = 1; }

// Ctrl-C / SIGTERM end the capture cleanly (every saved frame is complete).
class StopSignals {
 public:
  StopSignals() {
    g_stop = 0;
    int_ = std::signal(SIGINT, onStopSignal);
    term_ = std::signal(SIGTERM, onStopSignal);
  }
  ~StopSignals() {
    std::signal(SIGINT, int_);
    std::signal(SIGTERM, term_);
  }

 private:
  void (*int_)(int);
  void (*term_)(int);
};

std::optional<Failure> checkArgs(const CaptureArgs& a, Trigger* trigger) {
  const int modes = (a.every_s > 0) + (a.moved_px > 0) + (a.moved_deg > 0);
  if (modes > 1) return usage("give one of --every, --moved, --moved-deg (or none: key press)");
  if (a.every_s < 0 || a.moved_px < 0 || a.moved_deg < 0)
    return usage("--every, --moved and --moved-deg must be above 0");
  if ((a.moved_px > 0 || a.moved_deg > 0) && a.target.empty())
    return usage("--moved / --moved-deg need --target (the board whose motion they measure)");
  if (a.still_px < 0) return usage("--still must be above 0 px");
  if (a.still_px > 0 && a.target.empty())
    return usage("--still needs --target (the board whose motion it measures)");
  if (!a.intrinsics.empty() && a.target.empty())
    return usage("--intrinsics needs --target (they give the board's pose)");
  if (a.count < 0 || a.count >= kMaxCaptureFrames)
    return usage("--count must be 0 (no limit) to " + std::to_string(kMaxCaptureFrames - 1));
  if (!(a.timeout_s > 0)) return usage("--timeout must be above 0 s");
  *trigger = a.every_s > 0     ? Trigger::kEvery
             : a.moved_px > 0  ? Trigger::kMovedPx
             : a.moved_deg > 0 ? Trigger::kMovedDeg
                               : Trigger::kKey;
  return std::nullopt;
}

// --camera, parsed (a usage error when it is not a spec).
std::optional<Failure> parseSpec(const std::string& text, camera::CameraSpec* spec) {
  std::string why;
  if (!camera::parseCameraSpec(text, spec, &why)) return usage("--camera: " + why);
  return std::nullopt;
}

// The camera the spec names, started.
io::Result<std::unique_ptr<camera::Camera>> openCamera(const std::string& text,
                                                       camera::CameraSpec spec) {
  std::string why;
  if (spec.config.backend == "synthetic") {
    if (spec.scene.empty())
      return io::Error{"--camera: synthetic: give scene=FILE (an axis calibration file)"};
    auto f = io::readAxisCalibrationFile(spec.scene);
    if (!f) return io::Error{"--camera: synthetic: scene: " + f.error()};
    spec.config.synthetic.camera = f->camera;
    spec.config.synthetic.target = f->target;
    spec.config.synthetic.axis = f->axis;
  }
  auto cam = camera::makeCamera(spec.config, &why);
  if (!cam) return io::Error{"--camera: " + why};
  if (!cam->start()) return io::Error{"camera " + text + " cannot start: " + cam->error()};
  return cam;
}

// Key mode: a line on the descriptor asks for a frame; end of input ends it.
void readKeys(int fd, bool* pending, bool* eof) {
  pollfd p{fd, POLLIN, 0};
  while (!*eof && ::poll(&p, 1, 0) > 0) {
    char buf[256];
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) {
      *eof = true;
      return;
    }
    for (ssize_t i = 0; i < n; ++i)
      if (buf[i] == '\n') *pending = true;
  }
}

struct Capture {
  Capture(const CaptureArgs& args, Trigger t, Console& con) : a(args), trigger(t), console(con) {}
  const CaptureArgs& a;
  Trigger trigger;
  Console& console;
  std::unique_ptr<camera::Camera> cam;
  std::optional<vision::Target> target;
  std::optional<vision::CameraIntrinsics> intrinsics;
  CaptureFolder folder;
  std::unique_ptr<CaptureCoverage> coverage;
  int saved = 0;
  Clock::time_point last_save{}, last_status{};
  bool key_pending = false, key_eof = false;
  BoardView previous;      // the frame analysed before this one
  std::string last_error;  // of the camera, while it is away
  cv::Size size;           // of the first frame
};

double secondsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// --still: the board moved less than that since the frame before (a moving
// board blurs).
bool still(const Capture& c, const BoardView& view) {
  if (c.a.still_px <= 0) return true;
  const auto d = boardDisplacementPx(*c.target, c.previous, view);
  return d && *d < c.a.still_px;
}

// Whether this frame is to be saved (the board, when there is a target, must
// be in it, and still with --still).
bool wantSave(Capture& c, const BoardView& view, Clock::time_point now) {
  if (c.target && (!view.found || !still(c, view))) return false;
  if (c.saved == 0 && c.trigger != Trigger::kKey) return true;
  switch (c.trigger) {
    case Trigger::kKey:
      return c.key_pending;
    case Trigger::kEvery:
      return secondsBetween(c.last_save, now) >= c.a.every_s;
    case Trigger::kMovedPx: {
      const auto d = c.coverage->displacementFromLastPx(view);
      return d && *d >= c.a.moved_px;
    }
    case Trigger::kMovedDeg: {
      const auto d = c.coverage->angleFromLastDeg(view);
      return d && *d >= c.a.moved_deg;
    }
  }
  return false;
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// board found / corners, coverage so far, the angle from the first saved view
// and the range so far.
std::string feedback(const Capture& c, const BoardView& view) {
  if (!c.target) return std::to_string(c.saved) + " saved (no --target: no board feedback)";
  const int n = c.target->numPoints();
  std::string s = view.found ? "board found, " + std::to_string(view.corners) + "/" +
                                   std::to_string(n) + " corners"
                             : "no board (" + std::to_string(view.corners) + " corners seen" +
                                   (view.why.empty() ? "" : ": " + view.why) + ")";
  s += ", coverage " + fmt("%.0f%%", 100 * c.coverage->coverage());
  if (const auto a = c.coverage->angleFromFirstDeg(view)) s += ", angle " + fmt("%.1f deg", *a);
  if (c.a.still_px > 0 && view.found) s += still(c, view) ? ", still" : ", moving";
  if (c.saved > 1)
    s += ", range " + fmt("%.1f deg", c.coverage->angleRangeDeg()) +
         (c.coverage->approximate() ? " (approx.: no --intrinsics)" : "");
  return s;
}

std::optional<Failure> save(Capture& c, const camera::Frame& f, const BoardView& view) {
  const int index = c.folder.next_index + c.saved;
  if (index >= kMaxCaptureFrames)
    return input(c.folder.dir + ": the folder already holds the most frames a capture names");
  if (auto st = saveCaptureFrame(c.folder, index, f.image); !st) return input(st.error());
  if (c.coverage) c.coverage->addSaved(view);
  ++c.saved;
  c.last_save = Clock::now();
  c.key_pending = false;
  const std::string of = c.a.count > 0 ? "/" + std::to_string(c.a.count) : "";
  c.console.info("capture: saved " + captureFrameName(index) + " (" + std::to_string(c.saved) + of +
                 "): " + feedback(c, view));
  return std::nullopt;
}

// The per-frame line: rewritten in place on a terminal, else at most once a second.
void showStatus(Capture& c, const camera::Frame& f, const BoardView& view, bool refused_key) {
  const auto now = Clock::now();
  std::string line = "capture: frame " + std::to_string(f.sequence) + ": " + feedback(c, view);
  if (refused_key) line += "; not saved: no board in view";
  if (!refused_key && !c.console.tty() && secondsBetween(c.last_status, now) < 1) return;
  c.last_status = now;
  c.console.status(line);
}

// Every frame of a capture must have one size (calibrate refuses a folder of
// mixed sizes), the one --intrinsics is for.
std::optional<Failure> checkSize(Capture& c, const camera::Frame& f) {
  if (c.size.empty()) c.size = f.image.size();
  if (f.image.size() != c.size)
    return input("camera " + c.a.camera + ": the image size changed from " +
                 std::to_string(c.size.width) + "x" + std::to_string(c.size.height) + " to " +
                 std::to_string(f.image.cols) + "x" + std::to_string(f.image.rows) +
                 "; the frames of one capture must have one size");
  if (c.intrinsics && (f.image.cols != c.intrinsics->width || f.image.rows != c.intrinsics->height))
    return input(c.a.intrinsics + ": calibration is for " + std::to_string(c.intrinsics->width) +
                 "x" + std::to_string(c.intrinsics->height) + ", the camera gives " +
                 std::to_string(f.image.cols) + "x" + std::to_string(f.image.rows));
  return std::nullopt;
}

std::optional<Failure> onFrame(Capture& c, const camera::Frame& f) {
  if (auto fail = checkSize(c, f)) return fail;
  if (c.target && !c.coverage)
    c.coverage =
        std::make_unique<CaptureCoverage>(*c.target, f.image.cols, f.image.rows, c.intrinsics);
  const BoardView view = c.target ? detectBoard(f.image, *c.target) : BoardView{};
  std::optional<Failure> failure;
  if (wantSave(c, view, Clock::now())) {
    failure = save(c, f, view);
  } else {
    // Enter without the board in view is refused; with it, moving, it waits.
    const bool refused_key = c.trigger == Trigger::kKey && c.key_pending && !view.found;
    if (refused_key) c.key_pending = false;
    showStatus(c, f, view, refused_key);
  }
  c.previous = view;
  return failure;
}

bool done(const Capture& c) {
  return g_stop || (c.a.count > 0 && c.saved >= c.a.count) ||
         (c.trigger == Trigger::kKey && c.key_eof && !c.key_pending);
}

// Frames until done, the camera's end, or no frame for --timeout.
std::optional<Failure> captureLoop(Capture& c) {
  Clock::time_point last_frame = Clock::now();
  while (!done(c)) {
    if (c.trigger == Trigger::kKey) readKeys(c.a.key_fd, &c.key_pending, &c.key_eof);
    camera::Frame f;
    const camera::FrameStatus s = c.cam->next(&f, std::chrono::milliseconds(100));
    if (s == camera::FrameStatus::kOk) {
      last_frame = Clock::now();
      if (!c.last_error.empty()) c.console.info("capture: camera " + c.a.camera + " is back");
      c.last_error.clear();
      if (auto fail = onFrame(c, f)) return fail;
      continue;
    }
    if (s == camera::FrameStatus::kEnd) break;
    if (s == camera::FrameStatus::kError && c.cam->error() != c.last_error) {
      c.last_error = c.cam->error();
      c.console.warn("camera " + c.a.camera + ": " + c.last_error + " (waiting for it)");
    }
    if (secondsBetween(last_frame, Clock::now()) > c.a.timeout_s)
      return input("camera " + c.a.camera + ": no frame for " + fmt("%g", c.a.timeout_s) + " s" +
                   (c.last_error.empty() ? "" : " (" + c.last_error + ")") + "; " +
                   std::to_string(c.saved) + " frame(s) saved");
  }
  return std::nullopt;
}

std::optional<Failure> loadInputs(const CaptureArgs& a, Capture* c) {
  if (!a.target.empty()) {
    auto t = io::readTargetFile(a.target);
    if (!t) return input(t.error());
    c->target = t.value();
  }
  if (!a.intrinsics.empty()) {
    auto intr = io::readCalibrationFile(a.intrinsics);
    if (!intr) return input(intr.error());
    c->intrinsics = intr->camera;
  }
  return std::nullopt;
}

// The camera started, frames until done, the camera stopped.
std::optional<Failure> runCapture(Capture& c, const camera::CameraSpec& spec) {
  auto cam = openCamera(c.a.camera, spec);
  if (!cam) return input(cam.error());
  c.cam = std::move(cam.value());
  if (c.trigger == Trigger::kKey)
    c.console.info("capture: press Enter to save a frame, end the input (Ctrl-D) to finish");
  StopSignals signals;
  auto failure = captureLoop(c);
  c.cam->stop();
  c.console.finish();
  if (failure) return failure;
  if (c.saved == 0)
    return input("camera " + c.a.camera + ": no frame saved" +
                 (c.trigger == Trigger::kKey && c.key_eof
                      ? " (the input ended: Enter on stdin saves a frame; or use --every, "
                        "--moved, --moved-deg)"
                      : ""));
  return std::nullopt;
}

void printSummary(const Capture& c) {
  std::printf("%s: %d frame(s) saved, %s to %s", c.a.out.c_str(), c.saved,
              captureFrameName(c.folder.next_index).c_str(),
              captureFrameName(c.folder.next_index + c.saved - 1).c_str());
  if (c.coverage)
    std::printf(", coverage %.0f%%, angle range %.1f deg", 100 * c.coverage->coverage(),
                c.coverage->angleRangeDeg());
  std::printf("\n");
}

std::optional<Failure> cmdCapture(const CaptureArgs& a, Console& console) {
  Trigger trigger = Trigger::kKey;
  if (auto f = checkArgs(a, &trigger)) return f;
  camera::CameraSpec spec;
  if (auto f = parseSpec(a.camera, &spec)) return f;
  Capture c(a, trigger, console);
  if (auto f = loadInputs(a, &c)) return f;
  auto folder = prepareCaptureFolder(a.out, a.append);
  if (!folder) return input(folder.error());
  c.folder = folder.value();
  const auto failure = runCapture(c, spec);
  removeIfUnused(c.folder);
  if (failure) return failure;
  printSummary(c);
  return std::nullopt;
}

}  // namespace

Command addCaptureCommand(CLI::App& app, bool* quiet) {
  auto a = std::make_shared<CaptureArgs>();
  auto* c = app.add_subcommand("capture",
                               "save frames from a camera to a folder for `gonio calibrate` "
                               "(on Enter, every N seconds, or when the board moved)");
  c->add_option("--camera", a->camera,
                "BACKEND[:key=value,...] with goniod.yaml's camera keys, e.g. "
                "aravis:device=192.168.1.20,exposure_us=2000 or v4l2:device=/dev/video0")
      ->required();
  c->add_option("--out", a->out, "folder for the frames (c00000.png, ...); new or empty")
      ->required();
  c->add_option("--target", a->target,
                "target file (YAML): detect the board, save only frames showing it, feedback");
  c->add_option("--intrinsics", a->intrinsics,
                "camera calibration: exact board poses for the angle feedback");
  c->add_option("--every", a->every_s, "save a frame every S seconds");
  c->add_option("--moved", a->moved_px,
                "save when the board's corners moved PX pixels (mean) since the last saved frame");
  c->add_option(
      "--moved-deg", a->moved_deg,
      "save when the board turned DEG degrees since the last saved frame (axis sequence)");
  c->add_option("--still", a->still_px,
                "save only when the board's corners moved less than PX pixels (mean) since the "
                "frame before (no motion blur)");
  c->add_option("--count", a->count, "stop after N saved frames (0: until stopped)");
  c->add_option("--timeout", a->timeout_s, "fail when no frame comes for S seconds");
  c->add_flag("--append", a->append, "add to a folder that holds an earlier capture");
  addQuiet(c, quiet);
  return {c, [a](Console& console) { return cmdCapture(*a, console); }};
}

}  // namespace gonio::cli
