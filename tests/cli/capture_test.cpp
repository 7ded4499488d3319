// `gonio capture`, `gonio cameras` and `gonio --version` with the backends
// every build has (the synthetic scene, image folders); the Aravis fake camera
// runs in capture_aravis_test.cpp.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "cli_util.h"
#include "gonio/camera/factory.h"
#include "gonio/io/calibration_file.h"
#include "gonio/io/csv_files.h"
#include "gonio/io/target_file.h"
#include "gonio/vision/corner_detect.h"

namespace gonio::cli {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

std::vector<std::string> filesIn(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// `gonio simulate --points-only`: the scene's truth (an axis file the synthetic
// camera renders) and its target file, in d/sim.
void makeScene(const TempDir& d) {
  ASSERT_RUN_OK(test::runGonio(d, {"simulate", "--out", "sim", "--points-only", "-q"}));
}

// The board turning at 10 deg/s from 0 deg to 80 deg (8 s, however slowly the
// frames are taken under load: the angle follows the time), 10 frames a second.
const char* kTurningBoard =
    "synthetic:scene=sim/truth_axis.yaml,trajectory.kind=ramp,trajectory.from_deg=0,"
    "trajectory.to_deg=80,trajectory.rate_deg_s=10,fps=10";

TEST(GonioVersion, NamesTheVersionAndWhichCameraBackendsAreBuilt) {
  TempDir d;
  const auto r = test::runGonio(d, {"--version"});
  ASSERT_RUN_OK(r);
  const auto out = test::lines(r.out);
  ASSERT_EQ(out.size(), 2u) << r.out;
  EXPECT_EQ(out[0].rfind("gonio 0.", 0), 0u) << out[0];
  EXPECT_EQ(out[1].rfind("camera backends: synthetic folder video", 0), 0u) << out[1];
  for (const auto& b : camera::cameraBackends()) {
    if (camera::backendBuilt(b)) {
      EXPECT_CONTAINS(out[1].substr(0, out[1].find('(')), " " + b);
    } else {
      EXPECT_CONTAINS(out[1], "(" + b + ": not built)");
    }
  }
}

TEST(GonioCameras, SaysForEachDiscoveryBackendWhetherItIsBuilt) {
  TempDir d;
  const auto r = test::runGonio(d, {"cameras", "--json", "--backend", "libcamera"});
  if (camera::backendBuilt("libcamera")) {
    // built: this host has no camera, which is an empty list, not an error,
    // and nothing of libcamera's own INFO log on stderr
    EXPECT_EQ(r.code, 0) << test::describe(r);
    EXPECT_CONTAINS(r.out, "{\"backend\": \"libcamera\", \"built\": true, \"ok\": true");
    EXPECT_CONTAINS(r.out, "\"cameras\": []");
    EXPECT_EQ(r.err.find("INFO"), std::string::npos) << r.err;
  } else {
    EXPECT_EQ(r.code, 1) << test::describe(r);
    EXPECT_CONTAINS(r.out, "{\"backend\": \"libcamera\", \"built\": false, \"ok\": false");
    EXPECT_CONTAINS(r.err, "gonio: error: libcamera: not built in this gonio");
  }
  const auto file = test::runGonio(d, {"cameras", "--backend", "folder"});
  EXPECT_EQ(file.code, 2) << test::describe(file);
  EXPECT_CONTAINS(file.err, "'folder' is not a backend with discovery");
}

TEST(GonioCapture, TurningBoardGivesASequenceCalibrateAxisAccepts) {
  TempDir d;
  makeScene(d);
  const auto cap =
      test::runGonio(d, {"capture", "--camera", kTurningBoard, "--target", "sim/target.yaml",
                         "--moved-deg", "8", "--count", "6", "--out", "cap"});
  ASSERT_RUN_OK(cap);
  EXPECT_EQ(filesIn(d / "cap"),
            (std::vector<std::string>{"c00000.png", "c00001.png", "c00002.png", "c00003.png",
                                      "c00004.png", "c00005.png"}));
  EXPECT_CONTAINS(cap.err, "capture: saved c00000.png (1/6): board found, 48/48 corners");
  EXPECT_CONTAINS(cap.err, "coverage");
  EXPECT_CONTAINS(cap.err, "range");
  EXPECT_CONTAINS(cap.out, "cap: 6 frame(s) saved, c00000.png to c00005.png");
  ASSERT_RUN_OK(test::runGonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--images",
                                   "cap", "--out", "axis.yaml", "-q"}));
  auto cal = io::readAxisCalibrationFile(d / "axis.yaml");
  ASSERT_TRUE(cal.ok()) << cal.error();
  ASSERT_EQ(cal->frame_angles_deg.size(), 6u);
  // Each frame was saved when the board had turned 8 deg (as capture saw it,
  // without intrinsics: approximately) since the one before: the calibration's
  // angles say so.
  for (size_t i = 1; i < 6; ++i) {
    const double step = cal->frame_angles_deg[i] - cal->frame_angles_deg[i - 1];
    EXPECT_GE(step, 7.5) << "frame " << i;
    EXPECT_LT(step, 24) << "frame " << i;
  }
}

TEST(GonioCapture, EveryFrameOfAFolderInOrderThenAppendContinues) {
  TempDir d;
  fs::create_directory(d / "imgs");
  for (int i = 0; i < 3; ++i)
    cv::imwrite(d / ("imgs/f" + std::to_string(i) + ".png"),
                cv::Mat(48, 64, CV_8UC1, cv::Scalar(40 + 50 * i)));
  const std::vector<std::string> args = {
      "capture", "--camera", "folder:path=imgs,loop=false,fps=50", "--every", "0.001",
      "--out",   "cap"};
  ASSERT_RUN_OK(test::runGonio(d, args));
  EXPECT_EQ(filesIn(d / "cap"),
            (std::vector<std::string>{"c00000.png", "c00001.png", "c00002.png"}));
  for (int i = 0; i < 3; ++i) {
    const cv::Mat got = cv::imread(d / ("cap/c0000" + std::to_string(i) + ".png"), 0);
    ASSERT_FALSE(got.empty());
    EXPECT_EQ(got.at<unsigned char>(0, 0), 40 + 50 * i) << "frame " << i;
  }
  const auto again = test::runGonio(d, args);
  EXPECT_EQ(again.code, 1);
  EXPECT_CONTAINS(again.err, "cap: folder is not empty (holds c0000");
  EXPECT_CONTAINS(again.err, "--append");
  auto append = args;
  append.push_back("--append");
  const auto more = test::runGonio(d, append);
  ASSERT_RUN_OK(more);
  EXPECT_CONTAINS(more.out, "c00003.png to c00005.png");
  EXPECT_EQ(filesIn(d / "cap").size(), 6u);
  test::spit(d / "cap/notes.txt", "x");
  const auto foreign = test::runGonio(d, append);
  EXPECT_EQ(foreign.code, 1);
  EXPECT_CONTAINS(foreign.err, "--append: notes.txt is not a frame of a capture");
}

// Enter on stdin saves the next frame that shows the board; end of input ends.
TEST(GonioCapture, KeyPressSavesAFrame) {
  TempDir d;
  makeScene(d);
  const std::string cmd = "cd " + test::quote(d.path()) + " && printf '\\n' | " +
                          test::quote(test::gonioBinary()) + " capture --camera " +
                          test::quote(kTurningBoard) +
                          " --target sim/target.yaml --out key >key.out 2>key.err";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << test::slurp(d / "key.err");
  EXPECT_EQ(filesIn(d / "key"), (std::vector<std::string>{"c00000.png"}));
  EXPECT_CONTAINS(test::slurp(d / "key.err"), "press Enter to save a frame");
}

// Mean corner displacement (px) between two views of the whole board, by id.
double meanMotionPx(const std::string& a, const std::string& b, const vision::Target& t) {
  const auto va = vision::detectBoardLabeled(cv::imread(a, 0), t);
  const auto vb = vision::detectBoardLabeled(cv::imread(b, 0), t);
  if (!va || !vb || va->ids != vb->ids) return -1;
  double sum = 0;
  for (size_t k = 0; k < va->uv.size(); ++k) sum += (va->uv[k] - vb->uv[k]).norm();
  return sum / va->uv.size();
}

TEST(GonioCapture, MovedSavesWhenTheCornersHaveMovedThatFar) {
  TempDir d;
  makeScene(d);
  ASSERT_RUN_OK(
      test::runGonio(d, {"capture", "--camera", kTurningBoard, "--target", "sim/target.yaml",
                         "--moved", "25", "--count", "4", "--out", "cap", "-q"}));
  const auto target = io::readTargetFile(d / "sim/target.yaml");
  ASSERT_TRUE(target.ok());
  for (int i = 1; i < 4; ++i) {
    const double px = meanMotionPx(d / ("cap/c0000" + std::to_string(i - 1) + ".png"),
                                   d / ("cap/c0000" + std::to_string(i) + ".png"), target.value());
    EXPECT_GE(px, 25 - 0.05) << "frame " << i;
    EXPECT_LT(px, 250) << "frame " << i;
  }
}

// With the camera's intrinsics the angle range capture reports is the one
// the axis calibration finds.
TEST(GonioCapture, AngleRangeWithIntrinsicsIsTheCalibratedRange) {
  TempDir d;
  makeScene(d);
  const auto cap = test::runGonio(
      d, {"capture", "--camera", kTurningBoard, "--target", "sim/target.yaml", "--intrinsics",
          "sim/truth_axis.yaml", "--moved-deg", "8", "--count", "5", "--out", "cap"});
  ASSERT_RUN_OK(cap);
  EXPECT_EQ(cap.err.find("approx."), std::string::npos) << cap.err;
  const auto cal = test::runGonio(d, {"calibrate", "axis", "--target", "sim/target.yaml",
                                      "--images", "cap", "--out", "axis.yaml", "-q"});
  ASSERT_RUN_OK(cal);
  double captured = -1, calibrated = -1;
  ASSERT_EQ(std::sscanf(cap.out.substr(cap.out.find("angle range")).c_str(), "angle range %lf",
                        &captured),
            1)
      << cap.out;
  ASSERT_EQ(std::sscanf(cal.out.substr(cal.out.find("angle range")).c_str(), "angle range %lf",
                        &calibrated),
            1)
      << cal.out;
  EXPECT_GE(captured, 32);
  EXPECT_NEAR(captured, calibrated, 0.1);
}

// --still: only frames where the board rests are saved. The board turns from
// 0 to 30 deg, rests there 2 s, turns back and rests at 0 deg: the frames
// saved are at 30 and 0 deg, none on the way (the first frame would be at the
// start of the turn without --still).
TEST(GonioCapture, StillSavesOnlyWhereTheBoardRests) {
  TempDir d;
  makeScene(d);
  const auto cap = test::runGonio(
      d, {"capture", "--camera",
          "synthetic:scene=sim/truth_axis.yaml,trajectory.kind=ramp,trajectory.from_deg=0,"
          "trajectory.to_deg=30,trajectory.rate_deg_s=15,trajectory.hold_s=2,fps=10",
          "--target", "sim/target.yaml", "--moved-deg", "8", "--still", "0.3", "--count", "2",
          "--out", "cap"});
  ASSERT_RUN_OK(cap);
  EXPECT_CONTAINS(cap.err, ", moving");
  ASSERT_RUN_OK(test::runGonio(d, {"measure", "--calibration", "sim/truth_axis.yaml", "--images",
                                   "cap", "--out", "angles.csv", "-q"}));
  auto rows = io::readAnglesCsv(d / "angles.csv");
  ASSERT_TRUE(rows.ok()) << rows.error();
  ASSERT_EQ(rows->size(), 2u);
  ASSERT_TRUE(rows->at(0).angle_deg && rows->at(1).angle_deg) << test::slurp(d / "angles.csv");
  EXPECT_NEAR(*rows->at(0).angle_deg, 30, 0.05);
  EXPECT_NEAR(*rows->at(1).angle_deg, 0, 0.05);
}

// Enter while the board is out of view: said, and nothing saved.
TEST(GonioCapture, KeyPressWithoutTheBoardSavesNothing) {
  TempDir d;
  makeScene(d);
  fs::create_directory(d / "blank");
  cv::imwrite(d / "blank/b.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
  const std::string cmd = "cd " + test::quote(d.path()) + " && printf '\\n' | " +
                          test::quote(test::gonioBinary()) +
                          " capture --camera folder:path=blank,fps=20 --target sim/target.yaml "
                          "--out key >key.out 2>key.err";
  const int status = std::system(cmd.c_str());
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string err = test::slurp(d / "key.err");
  EXPECT_CONTAINS(err, "no board (0 corners seen");
  EXPECT_CONTAINS(err, "not saved: no board in view");
  EXPECT_CONTAINS(err, "gonio: error: camera folder:path=blank,fps=20: no frame saved");
  EXPECT_FALSE(fs::exists(d / "key"));  // made by capture, nothing saved: removed
}

// Ctrl-C ends a capture without a count cleanly: exit 0, whole frames only.
TEST(GonioCapture, InterruptEndsTheCaptureKeepingTheFrames) {
  TempDir d;
  makeScene(d);
  const std::string cmd =
      "cd " + test::quote(d.path()) + " && { " + test::quote(test::gonioBinary()) +
      " capture --camera " + test::quote(kTurningBoard) +
      " --every 0.2 --out cap >cap.out 2>cap.err & pid=$!; i=0; "
      "while [ ! -e cap/c00001.png ] && [ $i -lt 600 ]; do sleep 0.05; i=$((i+1)); done; "
      "kill -INT $pid; wait $pid; }";
  const int status = std::system(cmd.c_str());
  EXPECT_EQ(WEXITSTATUS(status), 0) << test::slurp(d / "cap.err");
  const auto names = filesIn(d / "cap");
  ASSERT_GE(names.size(), 2u);
  for (const auto& n : names) {
    EXPECT_EQ(n.substr(n.size() - 4), ".png") << n;  // no temporary file left
    EXPECT_FALSE(cv::imread(d / ("cap/" + n), 0).empty()) << n;
  }
  EXPECT_CONTAINS(test::slurp(d / "cap.out"),
                  "cap: " + std::to_string(names.size()) + " frame(s) saved");
}

TEST(GonioCapture, MistakesAreClearErrors) {
  TempDir d;
  makeScene(d);
  auto run = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = {"capture", "--out", "out"};
    a.insert(a.end(), extra.begin(), extra.end());
    return test::runGonio(d, a);
  };
  auto r = run({"--camera", "aravis:device=1,exposure=20"});
  EXPECT_EQ(r.code, 2);
  EXPECT_CONTAINS(r.err, "gonio: error: --camera: aravis: unknown key 'exposure'");
  r = run({"--camera", "folder:path=nowhere", "--every", "1"});
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "camera folder:path=nowhere cannot start");
  EXPECT_FALSE(fs::exists(d / "out")) << "the folder capture made for nothing is left behind";
  r = run({"--camera", "folder:path=sim", "--moved", "5"});
  EXPECT_EQ(r.code, 2);
  EXPECT_CONTAINS(r.err, "--moved / --moved-deg need --target");
  r = run({"--camera", "folder:path=sim", "--every", "1", "--moved", "5"});
  EXPECT_EQ(r.code, 2);
  r = run({"--camera", "folder:path=sim", "--every", "1", "--still", "0.5"});
  EXPECT_EQ(r.code, 2);
  EXPECT_CONTAINS(r.err, "--still needs --target");
  r = test::runGonio(d, {"capture", "--camera", "folder:path=sim", "--out", "no/such/dir"});
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "no/such/dir: cannot create the folder");
  r = run({"--camera", "synthetic:fps=10"});
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "synthetic: give scene=FILE");
  // A camera that sends nothing: the capture gives up after --timeout.
  r = run({"--camera", std::string(kTurningBoard) + ",faults.stall_at_s=0,faults.stall_for_s=60",
           "--every", "1", "--timeout", "0.5"});
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "no frame for 0.5 s; 0 frame(s) saved");
}

}  // namespace
}  // namespace gonio::cli
