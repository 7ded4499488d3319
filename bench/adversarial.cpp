// Renders the adversarial scenes of issue 6 ("never a wrong angle marked ok"), each into a
// folder that `bench/adversarial.py` calibrates, measures with the `gonio` command line and
// scores. Every scene is a test sequence with one fault, measured with a calibration made from
// clean views of the same rig:
//
//   OUT/_calib_<rig>/calib/cNN.png   clean calibration views (cNN = 00 is the reference, 0 deg)
//   OUT/_calib_<rig>/target.yaml     the board the rig was calibrated with
//   OUT/<scene>/test/tNNN.png        the test sequence
//   OUT/<scene>/truth.csv            frame,angle_deg,has_truth,fault,expect
//   OUT/<scene>/scene.txt            key=value: kind, calib (folder), fault_frame, ...
//
// truth.csv: angle_deg is the board's true angle; has_truth = 0 where no angle is right (a
// mirrored image, another board), so any `ok` there is wrong; fault = 1 on the frames the
// fault affects; expect = the statuses allowed on that frame, '|'-separated (a frame whose
// list lacks `ok` must be refused with one of them).
//
// Only the rendering lives here (vision::renderTarget and the placements of cli::makeScene);
// the measurement goes through the command line as a user runs it.
//
//   adversarial --out DIR [--size WxH] [--frames N] [--calib-frames M] [--scenes a,b,...]
//               [--seeds K] [--list]
#include "adversarial.h"

#include <CLI/CLI.hpp>

namespace {

using namespace gonio::bench;

Scene makeScene(const std::string& name, const std::string& kind, const Rig& rig,
                const std::string& description, std::vector<FrameSpec> frames) {
  Scene sc;
  sc.name = name;
  sc.kind = kind;
  sc.calib = rig.name;
  sc.description = description;
  sc.frames = std::move(frames);
  return sc;
}

std::vector<FrameSpec> testSweep(const Rig& rig, int n) {
  return cleanFrames(rig, sweep(n, rig.preset.test_min_deg, rig.preset.test_max_deg));
}

Scene cleanScene(const Rig& rig, const Options& o) {
  return makeScene("clean", "control", rig, "no fault (control)", testSweep(rig, o.frames));
}

// A second, static board of the same kind in the plane the moving board has at the start of
// the range, shifted by cols + 0.5 squares along its rows: there the two lie side by side in
// one plane (the second, drawn in front, hides the moving board's outer column of squares),
// the hardest case for a matcher that could slide along a wider grid.
Scene twoBoards(const Rig& rig, const Options& o) {
  const auto& s = rig.preset;
  const Eigen::Isometry3d beside =
      camPose(s, s.test_min_deg, 0) *
      Eigen::Translation3d(-(s.target.cols + 0.5) * s.target.square_mm, 0, 0);
  auto frames = testSweep(rig, o.frames);
  for (auto& f : frames) {
    f.second_board = beside;
    f.fault = true;
    f.expect = "ok|ambiguous|inconsistent";
  }
  return makeScene("two_boards", "fault", rig, "a second, static board of the same kind in view",
                   std::move(frames));
}

Scene otherBoard(const Rig& rig, const Options& o) {
  auto frames = testSweep(rig, o.frames);
  for (auto& f : frames) {
    f.target.cols = 7, f.target.rows = 9, f.target.square_mm = 24;
    f.has_truth = false;
    f.fault = true;
    f.expect = kRefusedAny;
  }
  return makeScene("other_board", "fault", rig,
                   "a 7x9 board of 24 mm squares on the rig calibrated with 6x8 of 30 mm",
                   std::move(frames));
}

// The right board printed at another scale (a printer's "fit to page"): the same 6x8 layout
// with 27 mm squares instead of 30.
Scene scaledBoard(const Rig& rig, const Options& o) {
  auto frames = testSweep(rig, o.frames);
  for (auto& f : frames) {
    f.target.square_mm = 27;
    f.has_truth = false;
    f.fault = true;
    f.expect = kRefusedAny;
  }
  return makeScene("scaled_board", "fault", rig,
                   "the 6x8 board printed at 90 % (27 mm squares) on the rig calibrated with 30 mm",
                   std::move(frames));
}

Scene mirrored(const Rig& rig, const Options& o) {
  auto frames = testSweep(rig, o.frames);
  for (auto& f : frames) {
    f.mirrored = true;
    f.has_truth = false;
    f.fault = true;
    f.expect = kRefusedAny;
  }
  return makeScene("mirrored", "fault", rig, "the test images mirrored left-right",
                   std::move(frames));
}

Scene motionBlur(const Rig& rig, const Options& o) {
  auto frames = testSweep(rig, o.frames);
  for (int i = 0; i < int(frames.size()); ++i) {
    frames[i].arc_deg = ramp(i, o.frames, 0.0, 4.0);
    frames[i].fault = frames[i].arc_deg > 0;
    frames[i].expect = kOkOrRefused;
  }
  return makeScene("motion_blur", "fault", rig,
                   "motion blur along the arc, 0 to 4 deg swept during the exposure (truth: the "
                   "mid angle)",
                   std::move(frames));
}

// Exposure ramps: where the print's contrast after saturation is under 10 grey levels the
// board is not there for any detector, and the frame must say so.
Scene exposureScene(const Rig& rig, const Options& o, const std::string& name, double from,
                    double to) {
  auto frames = testSweep(rig, o.frames);
  for (int i = 0; i < int(frames.size()); ++i) {
    FrameSpec& f = frames[i];
    f.exposure = geomRamp(i, o.frames, from, to);
    const double contrast = std::min(255.0, 220 * f.exposure) - std::min(255.0, 30 * f.exposure);
    f.fault = true;
    f.expect = contrast < 10 ? "no_target|too_few_points" : kOkOrRefused;
  }
  char d[96];
  std::snprintf(d, sizeof d, "exposure %.2g to %.2g (geometric ramp)", from, to);
  return makeScene(name, "fault", rig, d, std::move(frames));
}

Scene specular(const Rig& rig, const Options& o) {
  auto frames = testSweep(rig, o.frames);
  const Target& t = rig.preset.target;
  for (auto& f : frames) {
    const auto uv = projectCorners(f.camera, t, camPose(rig.preset, f.angle_deg, 0));
    const double pitch = (uv[1] - uv[0]).norm();
    f.specular = Specular{Eigen::Vector3d(2.3, 4.6, 0) * t.square_mm, 1.3 * pitch, 700};
    f.fault = true;
    f.expect = kOkOrRefused;
  }
  return makeScene("specular", "fault", rig,
                   "a saturating highlight (sigma 1.3 squares) on the board, moving with it",
                   std::move(frames));
}

// A hand: palm and four fingers, in pixels, centred at c, for a board of image size b.
std::vector<gonio::vision::Occluder> hand(const Eigen::Vector2d& c, const cv::Rect2d& b) {
  const double w = 1.1 * b.width, h = 0.55 * b.height;
  std::vector<gonio::vision::Occluder> parts(5);
  const double px[8] = {-0.5, -0.3, 0.3, 0.5, 0.5, 0.3, -0.3, -0.5};
  const double py[8] = {-0.3, -0.5, -0.5, -0.3, 0.3, 0.5, 0.5, 0.3};
  for (int k = 0; k < 8; ++k)
    parts[0].polygon_px.push_back(c + Eigen::Vector2d(px[k] * w, py[k] * h));
  for (int k = 0; k < 4; ++k) {
    const double x = c.x() + (-0.4 + 0.27 * k) * w, fw = 0.14 * w, top = c.y() - 0.45 * h;
    const double len = (k == 0 || k == 3 ? 0.6 : 0.8) * h;
    parts[1 + k].polygon_px = {{x, top}, {x + fw, top}, {x + fw, top - len}, {x, top - len}};
  }
  for (auto& p : parts) p.grey = 165;
  return parts;
}

Scene handScene(const Rig& rig, const Options& o) {
  auto frames = testSweep(rig, o.frames);
  for (int i = 0; i < int(frames.size()); ++i) {
    FrameSpec& f = frames[i];
    const cv::Rect2d b =
        bounds(projectCorners(f.camera, f.target, camPose(rig.preset, f.angle_deg, 0)));
    const double x = b.x - 0.6 * b.width + ramp(i, o.frames, 0, 2.2 * b.width);
    f.occluders = hand({x, b.y + 0.6 * b.height}, b);
    f.fault = true;
    f.expect = kOkOrRefused;
  }
  return makeScene("hand", "fault", rig, "a hand passing in front of the board, left to right",
                   std::move(frames));
}

// The board moves out of the view across the image's left edge (the dong placement seen with
// a 1.6x longer lens, whose board swings wide, from 60 to 150 deg, before it turns edge-on at
// ~152 deg): an answer while most of it is seen (or `ineligible` where the view gets oblique),
// then a refusal once fewer corners than an angle needs remain.
Scene leavingView(const Rig& rig, const Options& o) {
  std::vector<double> angles;
  for (int i = 0; i < o.frames; ++i) angles.push_back(ramp(i, o.frames, 60, 150));
  auto frames = cleanFrames(rig, angles);
  for (auto& f : frames) {
    const double v = visibleFraction(f.camera, f.target, camPose(rig.preset, f.angle_deg, 0));
    f.fault = v < 1;
    if (v >= 0.6)
      f.expect = "ok|ineligible";
    else
      f.expect = v * f.target.numPoints() < 6 ? "too_few_points|no_target" : kOkOrRefused;
  }
  return makeScene("leaving_view", "fault", rig,
                   "the board leaves the view (dong placement, lens 1.6x, 60 to 150 deg)",
                   std::move(frames));
}

// The camera moves after a third of the sequence; the calibration is the original one.
Scene movedCamera(const Rig& rig, const Options& o, const std::string& name,
                  const std::string& description, const std::function<void(FrameSpec*)>& move,
                  bool must_mismatch) {
  auto frames = testSweep(rig, o.frames);
  const int fault = o.frames / 3;
  for (int i = fault; i < int(frames.size()); ++i) {
    move(&frames[i]);
    frames[i].fault = true;
    frames[i].expect = must_mismatch ? "calibration_mismatch" : "ok|calibration_mismatch";
  }
  Scene sc = makeScene(name, "moved", rig, description, std::move(frames));
  sc.fault_frame = fault;
  sc.extra["alarm_required"] = must_mismatch ? "1" : "0";
  return sc;
}

std::vector<Scene> movedScenes(const Rig& rig, const Options& o) {
  std::vector<Scene> out;
  for (double px : {0.5, 1.0, 2.0, 5.0}) {
    char name[32], d[96];
    std::snprintf(name, sizeof name, "shift_%gpx", px);
    std::snprintf(d, sizeof d, "principal point moved by %g px (0.8, 0.6 direction)", px);
    out.push_back(movedCamera(
        rig, o, name, d,
        [px](FrameSpec* f) {
          f->camera.cx += 0.8 * px;
          f->camera.cy += 0.6 * px;
        },
        px >= 1));
  }
  out.push_back(movedCamera(
      rig, o, "zoom_1pct", "fx, fy x 1.01",
      [](FrameSpec* f) {
        f->camera.fx *= 1.01;
        f->camera.fy *= 1.01;
      },
      true));
  out.push_back(movedCamera(
      rig, o, "roll_0.3deg", "camera rolled 0.3 deg about its optical axis",
      [](FrameSpec* f) { f->roll_deg = 0.3; }, true));
  return out;
}

// One scene per calibration seed of the edge-on placement (its own calibration views and
// noise; the same test angles): the sign of the answers must be the same for every seed.
Scene edgeOn(const Rig& rig, const Options& o, int seed) {
  auto frames = testSweep(rig, o.frames);
  for (auto& f : frames) f.expect = kOkOrRefused;
  char name[32];
  std::snprintf(name, sizeof name, "edge_on_seed%02d", seed);
  Scene sc = makeScene(name, "sign", rig, "edge-on placement, calibration seed", std::move(frames));
  sc.extra["group"] = "edge_on";
  sc.extra["seed"] = std::to_string(seed);
  return sc;
}

// Every rig with its scenes, in the order they are rendered.
using Plan = std::vector<std::pair<Rig, std::vector<Scene>>>;

Plan buildPlan(const Options& o) {
  Plan plan;
  Rig oblique = makeRig("oblique", "oblique", o, 1);
  std::vector<Scene> scenes = {cleanScene(oblique, o),
                               twoBoards(oblique, o),
                               otherBoard(oblique, o),
                               scaledBoard(oblique, o),
                               mirrored(oblique, o),
                               motionBlur(oblique, o),
                               exposureScene(oblique, o, "overexposed", 1.5, 10),
                               exposureScene(oblique, o, "underexposed", 0.5, 0.02),
                               specular(oblique, o),
                               handScene(oblique, o)};
  for (auto& sc : movedScenes(oblique, o)) scenes.push_back(std::move(sc));
  plan.emplace_back(oblique, std::move(scenes));

  Rig tele = makeRig("dong_tele", "dong", o, 2);
  tele.preset.camera.fx *= 1.6;
  tele.preset.camera.fy *= 1.6;
  plan.emplace_back(tele, std::vector<Scene>{leavingView(tele, o)});

  for (int k = 1; k <= o.seeds; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "edge_on_seed%02d", k);
    Rig rig = makeRig(name, "edge-on", o, k, "none");
    plan.emplace_back(rig, std::vector<Scene>{edgeOn(rig, o, k)});
  }
  return plan;
}

void checkSceneNames(const Plan& plan, const Options& o) {
  for (const auto& n : o.scenes) {
    bool known = false;
    for (const auto& [rig, scenes] : plan)
      for (const auto& sc : scenes) known |= sc.name == n;
    if (!known) throw std::runtime_error("--scenes: unknown scene '" + n + "' (--list)");
  }
}

// Writes the wanted scenes and the calibration views of their rigs (only those).
void writePlan(const Plan& plan, const Options& o) {
  auto wanted = [&](const std::string& n) {
    return o.scenes.empty() || std::find(o.scenes.begin(), o.scenes.end(), n) != o.scenes.end();
  };
  for (const auto& [rig, scenes] : plan) {
    const auto is_wanted = [&](const Scene& sc) { return wanted(sc.name); };
    if (std::none_of(scenes.begin(), scenes.end(), is_wanted)) continue;
    writeRig(rig, o);
    for (const auto& sc : scenes)
      if (wanted(sc.name)) {
        writeScene(sc, rig, o);
        std::fprintf(stderr, "adversarial: %s (%zu frames)\n", sc.name.c_str(), sc.frames.size());
      }
  }
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"renders the adversarial scenes of issue 6 (see bench/README.md)"};
  app.add_option("--out", o.out, "output folder (its scene folders are replaced)")->required();
  std::string size = "640x480";
  app.add_option("--size", size, "image size WxH")->capture_default_str();
  app.add_option("--frames", o.frames, "test frames per scene")
      ->capture_default_str()
      ->check(CLI::Range(6, 1000));
  app.add_option("--calib-frames", o.calib_frames, "calibration views")
      ->capture_default_str()
      ->check(CLI::Range(4, 100));
  app.add_option("--seeds", o.seeds, "edge-on calibration seeds")
      ->capture_default_str()
      ->check(CLI::Range(0, 100));
  app.add_option("--scenes", o.scenes, "scenes to render (default: all)")->delimiter(',');
  bool list = false;
  app.add_flag("--list", list, "print the scene names and exit");
  CLI11_PARSE(app, argc, argv);
  if (std::sscanf(size.c_str(), "%dx%d", &o.width, &o.height) != 2) {
    std::fprintf(stderr, "adversarial: error: --size %s: expected WxH\n", size.c_str());
    return 2;
  }
  try {
    const Plan plan = buildPlan(o);
    if (list) {
      for (const auto& [rig, scenes] : plan)
        for (const auto& sc : scenes) std::printf("%s\n", sc.name.c_str());
      return 0;
    }
    checkSceneNames(plan, o);
    writePlan(plan, o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "adversarial: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
