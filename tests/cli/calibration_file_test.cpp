// Calibration files are complete or refused (a file cut at any byte), and the
// sign of the angle is one per rig (the rule of axis_model.h, stored in the
// file), through the real `gonio` binary and the reader both.
#include "gonio/io/calibration_file.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>

#include "cli_util.h"
#include "gonio/cli/scenes.h"
#include "gonio/io/csv_files.h"

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary
namespace {

namespace fs = std::filesystem;
using test::RunResult;
using test::slurp;
using test::spit;
using test::TempDir;

RunResult gonio(const TempDir& dir, const std::vector<std::string>& args) {
  return test::runGonio(dir, args);
}

// A real axis calibration (with its covariance) and an intrinsics file, made
// by the binary from a simulated oblique sequence.
void makeCalibrations(const TempDir& d) {
  ASSERT_RUN_OK(gonio(
      d, {"simulate", "--out", "sim", "--points-only", "--placement", "oblique",
          "--calibration-frames", "8", "--frames", "10", "--point-noise", "0.05", "--seed", "2"}));
  ASSERT_RUN_OK(
      gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--points",
                "sim/calib_points.csv", "--image-size", "640x480", "--out", "axis.yaml"}));
  ASSERT_RUN_OK(
      gonio(d, {"calibrate", "intrinsics", "--target", "sim/target.yaml", "--points",
                "sim/calib_points.csv", "--image-size", "640x480", "--out", "intr.yaml"}));
}

// Every proper prefix of `path`'s text is refused with a one-line message
// naming the file, and the whole text is accepted: every byte through the
// parser in memory, every 97th also through the file `read` (the same parser).
template <typename Read>
void expectEveryCutRefused(const TempDir& d, const std::string& path, bool axis, Read read) {
  const std::string text = slurp(path);
  ASSERT_GT(text.size(), 1000u);
  ASSERT_TRUE(read(path).ok()) << read(path).error();
  const std::string cut = d / "cut.yaml";
  int accepted = 0;
  for (size_t n = 0; n < text.size(); ++n) {
    auto r = parseCalibrationText(text.substr(0, n), cut);
    if (r.ok() && axis && !r->has_axis) r = Error{cut + ": no axis"};
    if (n % 97 == 0) {
      spit(cut, text.substr(0, n));
      auto f = read(cut);
      EXPECT_FALSE(f.ok()) << "cut to " << n << " bytes";
      if (!f.ok() && !r.ok()) {
        EXPECT_EQ(f.error(), r.error());
      }
    }
    if (r.ok()) {
      if (++accepted <= 3) ADD_FAILURE() << path << " cut to " << n << " bytes was accepted";
      continue;
    }
    if (r.error().rfind(cut, 0) != 0 || r.error().find('\n') != std::string::npos)
      ADD_FAILURE() << "cut to " << n
                    << " bytes: the message does not start with the file: " << r.error();
  }
  EXPECT_EQ(accepted, 0) << "of " << text.size() << " cuts of " << path;
}

TEST(CalibrationFileCut, AxisFileCutAtAnyByteIsRefused) {
  TempDir d;
  makeCalibrations(d);
  const auto t0 = std::chrono::steady_clock::now();
  expectEveryCutRefused(d, d / "axis.yaml", true,
                        [](const std::string& p) { return readAxisCalibrationFile(p); });
  expectEveryCutRefused(d, d / "intr.yaml", false,
                        [](const std::string& p) { return readCalibrationFile(p); });
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("every cut of axis.yaml (%zu bytes) and intr.yaml (%zu bytes): %.1f s\n",
              slurp(d / "axis.yaml").size(), slurp(d / "intr.yaml").size(), s);
}

// The case found in issue 6: cut before `covariance`, the old reader measured
// with a zero calibration covariance (sigma too small). Now gonio refuses it.
TEST(CalibrationFileCut, MeasureRefusesAFileCutBeforeTheCovariance) {
  TempDir d;
  makeCalibrations(d);
  const std::string text = slurp(d / "axis.yaml");
  const auto pos = text.find("covariance: !!opencv-matrix");
  ASSERT_NE(pos, std::string::npos);
  for (size_t n : {pos, pos + 200, text.size() - 5}) {
    spit(d / "cut.yaml", text.substr(0, n));
    const auto r = gonio(d, {"measure", "--calibration", "cut.yaml", "--points",
                             "sim/test_points.csv", "--out", "angles.csv"});
    EXPECT_EQ(r.code, 1) << test::describe(r);
    ASSERT_EQ(r.errorLines().size(), 1u) << test::describe(r);
    EXPECT_CONTAINS(r.errorLines()[0], "cut.yaml: incomplete calibration file");
    EXPECT_CONTAINS(r.errorLines()[0], "run gonio calibrate axis again");
    EXPECT_FALSE(fs::exists(d / "angles.csv"));
  }
}

// A file from before these nodes existed is refused with what to do.
TEST(CalibrationFileCut, OldFileWithoutTheNewNodesSaysHowToRegenerate) {
  TempDir d;
  makeCalibrations(d);
  std::string text = slurp(d / "axis.yaml");
  const auto rule = text.find("# the sign rule");
  const auto cov = text.find("# covariance");
  ASSERT_NE(rule, std::string::npos);
  ASSERT_NE(cov, std::string::npos);
  text.erase(rule, cov - rule);                   // no axis_direction_* nodes
  text.erase(text.find("# required last node"));  // and no end marker
  spit(d / "old.yaml", text);
  auto r = readAxisCalibrationFile(d / "old.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_CONTAINS(r.error(), d / "old.yaml");
  EXPECT_CONTAINS(r.error(), "missing node 'end_of_calibration: complete'");
  EXPECT_CONTAINS(r.error(), "written by an older gonio; run gonio calibrate axis again");
  // With the end marker back but still no rule: the rule node is named.
  spit(d / "old.yaml", text + "end_of_calibration: complete\n");
  r = readAxisCalibrationFile(d / "old.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_CONTAINS(r.error(), "missing node 'axis_direction_rule'");
}

TEST(CalibrationFileCut, DirectionRuleNodesAreChecked) {
  TempDir d;
  makeCalibrations(d);
  const std::string text = slurp(d / "axis.yaml");
  const auto r0 = readAxisCalibrationFile(d / "axis.yaml");
  ASSERT_TRUE(r0.ok()) << r0.error();
  EXPECT_EQ(r0->direction_rule, vision::AxisDirectionRule::kUpInImage);  // oblique: 15 deg
  EXPECT_FALSE(r0->direction_reversed);
  const std::map<std::string, std::string> edits = {
      {"axis_direction_rule: up_in_image", "axis_direction_rule: sideways"},
      {"axis_direction_rule: up_in_image", "axis_direction_rule: towards_camera"},
      {"axis_direction_reversed: 0", "axis_direction_reversed: 2"},
      {"axis_direction_reversed: 0", "axis_direction_reversed: 1"}};
  const std::map<std::string, std::string> expect = {
      {"sideways", "unknown rule 'sideways'"},
      {"towards_camera", "towards_camera disagrees with axis/rvec_cam_from_world"},
      {"reversed: 2", "node 'axis_direction_reversed': must be 0 or 1"},
      {"reversed: 1", "up_in_image, reversed, disagrees"}};
  for (const auto& [from, to] : edits) {
    std::string t = text;
    const auto pos = t.find(from);
    ASSERT_NE(pos, std::string::npos) << from;
    t.replace(pos, from.size(), to);
    spit(d / "edit.yaml", t);
    auto r = readAxisCalibrationFile(d / "edit.yaml");
    ASSERT_FALSE(r.ok()) << to;
    for (const auto& [key, msg] : expect)
      if (to.find(key) != std::string::npos) {
        EXPECT_CONTAINS(r.error(), msg);
      }
    EXPECT_CONTAINS(r.error(), d / "edit.yaml");
  }
}

// The files shipped in config/ are in the current format.
TEST(CalibrationFileCut, ShippedCalibrationsLoad) {
  const fs::path dir = fs::path(GONIO_SOURCE_DIR) / "config" / "calibration";
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".yaml") continue;
    auto r = readAxisCalibrationFile(e.path().string());
    EXPECT_TRUE(r.ok()) << r.error();
    ++n;
  }
  EXPECT_GT(n, 0);
}

// ------------------------------------------------------------ the sign

struct Angles {
  std::map<std::string, double> truth;
  std::map<std::string, AngleRow> measured;
};

Angles readAngles(const TempDir& d, const std::string& truth_csv, const std::string& angles_csv) {
  Angles a;
  auto truth = readTruthCsv(d / truth_csv);
  auto angles = readAnglesCsv(d / angles_csv);
  EXPECT_TRUE(truth.ok() && angles.ok());
  if (!truth.ok() || !angles.ok()) return a;
  for (const auto& t : truth.value()) a.truth[t.frame] = t.angle_deg;
  for (const auto& m : angles.value()) a.measured[m.frame] = m;
  return a;
}

// Every ok answer within tol_deg of the truth; returns how many were ok.
int expectTruth(const Angles& a, double tol_deg, const std::string& what) {
  int ok = 0;
  for (const auto& [frame, deg] : a.truth) {
    auto it = a.measured.find(frame);
    if (it == a.measured.end() || it->second.status != "ok") continue;
    ++ok;
    EXPECT_NEAR(wrapDeg(*it->second.angle_deg - deg), 0, tol_deg) << what << " " << frame;
  }
  return ok;
}

// Issue 6, finding 1: the edge-on placement from 20 calibration seeds (images,
// so the detector numbers the symmetric board either way). The documented
// rule, checked without the code under test: in that scene world +Z is up in
// the image (the camera is built with it as its up vector), the axis lies in
// the image plane, so the positive direction is up: a.y < 0 in camera
// coordinates, and the angles are those of the physical turns the frames were
// rendered at.
TEST(SignRule, EdgeOnSignIsTheSameForTwentySeeds) {
  auto scene = makeScene("edge-on", nominalTarget());
  ASSERT_TRUE(scene.ok());
  const Eigen::Vector3d up_in_camera = scene->axis.R_cam_from_world() * Eigen::Vector3d::UnitZ();
  ASSERT_LT(up_in_camera.y(), -0.999);  // the scene's truth is not flipped
  for (int seed = 1; seed <= 20; ++seed) {
    TempDir d;
    const std::string s = std::to_string(seed);
    ASSERT_RUN_OK(gonio(d, {"simulate", "--out", "sim", "--placement", "edge-on",
                            "--calibration-frames", "6", "--frames", "3", "--seed", s, "-q"}));
    ASSERT_RUN_OK(gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--images",
                            "sim/calib", "--out", "axis.yaml", "-q"}));
    auto cal = readAxisCalibrationFile(d / "axis.yaml");
    ASSERT_TRUE(cal.ok()) << cal.error();
    EXPECT_LT(cal->axis.axisDirectionInCamera().y(), -0.99) << "seed " << seed;
    EXPECT_EQ(cal->direction_rule, vision::AxisDirectionRule::kUpInImage) << "seed " << seed;
    ASSERT_RUN_OK(gonio(d, {"measure", "--calibration", "axis.yaml", "--images", "sim/test",
                            "--out", "angles.csv", "-q"}));
    EXPECT_GT(expectTruth(readAngles(d, "sim/truth.csv", "angles.csv"), 0.05, "seed " + s), 0);
  }
}

// The presets' truth follows the rule, checked from how they are built: the
// camera's up vector is world +Z in dong, oblique and edge-on (the axis, at
// most 15 deg out of the image plane, so +Z must stay up); in-plane looks
// along the axis (+Z towards the camera).
TEST(SignRule, PlacementsFollowTheRule) {
  for (const char* placement : {"dong", "oblique", "edge-on", "in-plane"}) {
    auto s = makeScene(placement, nominalTarget());
    ASSERT_TRUE(s.ok()) << s.error();
    const Eigen::Vector3d a = s->axis.axisDirectionInCamera();
    const vision::AxisDirectionChoice c = vision::chooseAxisDirection(a);
    EXPECT_FALSE(c.flip) << placement;
    EXPECT_TRUE(c.close_call.empty()) << placement << ": " << c.close_call;
    if (std::string(placement) == "in-plane") {
      EXPECT_LT(a.z(), -0.99) << placement;
      EXPECT_EQ(c.rule, vision::AxisDirectionRule::kTowardsCamera) << placement;
    } else {
      EXPECT_LT(std::abs(a.z()), std::sin(20 * M_PI / 180)) << placement;
      EXPECT_LT(a.y(), -0.96) << placement;
      EXPECT_EQ(c.rule, vision::AxisDirectionRule::kUpInImage) << placement;
    }
  }
}

TEST(SignRule, EveryPlacementMeasuresItsTruth) {
  for (const char* placement : {"dong", "oblique", "edge-on", "in-plane"}) {
    TempDir d;
    ASSERT_RUN_OK(gonio(d, {"simulate", "--out", "sim", "--points-only", "--placement", placement,
                            "--calibration-frames", "10", "--frames", "20", "--point-noise", "0.05",
                            "--seed", "8"}));
    std::vector<std::string> args = {"calibrate",       "axis",     "--target",
                                     "sim/target.yaml", "--points", "sim/calib_points.csv",
                                     "--out",           "axis.yaml"};
    // An in-plane board does not determine the intrinsics: give the true ones.
    for (const char* a : {"--intrinsics", "sim/truth_axis.yaml"}) args.push_back(a);
    ASSERT_RUN_OK(gonio(d, args));
    ASSERT_RUN_OK(gonio(d, {"measure", "--calibration", "axis.yaml", "--points",
                            "sim/test_points.csv", "--out", "angles.csv"}));
    EXPECT_GE(expectTruth(readAngles(d, "sim/truth.csv", "angles.csv"), 0.05, placement), 10)
        << placement;
  }
}

TEST(SignRule, ReverseDirectionNegatesTheAnglesAndIsRecorded) {
  TempDir d;
  makeCalibrations(d);
  ASSERT_RUN_OK(gonio(
      d, {"calibrate", "axis", "--target", "sim/target.yaml", "--points", "sim/calib_points.csv",
          "--image-size", "640x480", "--direction", "reverse", "--out", "rev.yaml"}));
  const std::string text = slurp(d / "rev.yaml");
  EXPECT_CONTAINS(text, "axis_direction_rule: up_in_image\naxis_direction_reversed: 1\n");
  ASSERT_RUN_OK(gonio(d, {"measure", "--calibration", "rev.yaml", "--points", "sim/test_points.csv",
                          "--out", "rev.csv"}));
  ASSERT_RUN_OK(gonio(d, {"measure", "--calibration", "axis.yaml", "--points",
                          "sim/test_points.csv", "--out", "fwd.csv"}));
  const Angles fwd = readAngles(d, "sim/truth.csv", "fwd.csv");
  const Angles rev = readAngles(d, "sim/truth.csv", "rev.csv");
  int both = 0;
  for (const auto& [frame, row] : fwd.measured) {
    auto it = rev.measured.find(frame);
    if (row.status != "ok" || it == rev.measured.end() || it->second.status != "ok") continue;
    ++both;
    EXPECT_NEAR(*row.angle_deg, -*it->second.angle_deg, 0.005) << frame;
  }
  EXPECT_GE(both, 8);
  const auto bad = gonio(
      d, {"calibrate", "axis", "--target", "sim/target.yaml", "--points", "sim/calib_points.csv",
          "--image-size", "640x480", "--direction", "left", "--out", "x.yaml"});
  EXPECT_EQ(bad.code, 2) << test::describe(bad);
  EXPECT_CONTAINS(bad.err, "--direction");
}

}  // namespace
}  // namespace gonio::cli
