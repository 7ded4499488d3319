// The `gonio` command-line contract, end to end through the real binary:
// simulate -> calibrate -> measure -> report, compared with the truth, and
// every bad input: one error line naming the file, non-zero exit, no output.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli_util.h"
#include "gonio/io/calibration_file.h"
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

// Exactly one error line, naming `file`; exit `code`; `out` not created and
// no temporary left next to it.
void expectCleanFailure(const RunResult& r, int code, const std::string& file,
                        const std::string& out_path) {
  EXPECT_EQ(r.code, code) << test::describe(r);
  const auto errors = r.errorLines();
  ASSERT_EQ(errors.size(), 1u) << test::describe(r);
  EXPECT_CONTAINS(errors[0], file);
  if (!out_path.empty()) {
    EXPECT_FALSE(fs::exists(out_path)) << out_path << " was written";
    const fs::path dir = fs::path(out_path).parent_path();
    if (fs::is_directory(dir)) {
      for (const auto& e : fs::directory_iterator(dir)) {
        EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
      }
    }
  }
}

struct Comparison {
  int answered_unoccluded = 0, unoccluded = 0, answered_occluded = 0, occluded = 0;
  double max_err_deg = 0;
  int ok_but_wrong = 0;
};

// Checks ANGLES.csv against truth.csv: every ok angle within `tol_deg`.
Comparison compare(const std::string& truth_csv, const std::string& angles_csv, double tol_deg) {
  Comparison c;
  auto truth = readTruthCsv(truth_csv);
  auto angles = readAnglesCsv(angles_csv);
  EXPECT_TRUE(truth.ok()) << truth.error();
  EXPECT_TRUE(angles.ok()) << angles.error();
  if (!truth.ok() || !angles.ok()) return c;
  std::map<std::string, AngleRow> by;
  for (const auto& a : angles.value()) by[a.frame] = a;
  for (const auto& t : truth.value()) {
    const bool occ = t.occluded.value_or(false);
    (occ ? c.occluded : c.unoccluded)++;
    auto it = by.find(t.frame);
    EXPECT_NE(it, by.end()) << t.frame << " missing from " << angles_csv;
    if (it == by.end() || it->second.status != "ok") continue;
    (occ ? c.answered_occluded : c.answered_unoccluded)++;
    const double err = std::abs(wrapDeg(*it->second.angle_deg - t.angle_deg));
    c.max_err_deg = std::max(c.max_err_deg, err);
    if (err > tol_deg) {
      ++c.ok_but_wrong;
      ADD_FAILURE() << t.frame << ": measured " << *it->second.angle_deg << " deg, truth "
                    << t.angle_deg << " deg (tolerance " << tol_deg << ")";
    }
  }
  return c;
}

// ------------------------------------------------------------ end to end

TEST(Contract, PointsPipelineRecoversTheAngles) {
  TempDir d;
  ASSERT_RUN_OK(gonio(
      d, {"simulate", "--out", "sim", "--points-only", "--calibration-frames", "12", "--frames",
          "30", "--occluded-fraction", "0.4", "--point-noise", "0.05", "--seed", "3"}));
  for (const char* f :
       {"truth.csv", "target.yaml", "truth_axis.yaml", "calib_points.csv", "test_points.csv"})
    EXPECT_TRUE(fs::exists(d / (std::string("sim/") + f))) << f;
  const auto cal =
      gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--points",
                "sim/calib_points.csv", "--image-size", "640x480", "--out", "axis.yaml"});
  ASSERT_RUN_OK(cal);
  EXPECT_CONTAINS(cal.out, "axis.yaml");
  const auto me = gonio(d, {"measure", "--calibration", "axis.yaml", "--points",
                            "sim/test_points.csv", "--out", "angles.csv"});
  ASSERT_RUN_OK(me);
  EXPECT_EQ(test::lines(slurp(d / "angles.csv"))[0],
            "frame,angle_deg,sigma_deg,status,points,rms_px");
  const Comparison c = compare(d / "sim/truth.csv", d / "angles.csv", 0.05);
  EXPECT_EQ(c.answered_unoccluded, c.unoccluded);
  EXPECT_GE(c.answered_occluded, 0.85 * c.occluded);
  const auto rep = gonio(d, {"report", "--truth", "sim/truth.csv", "angles.csv"});
  ASSERT_RUN_OK(rep);
  EXPECT_CONTAINS(rep.out, "max_err_deg");
  EXPECT_CONTAINS(rep.out, "unoccluded");
  EXPECT_CONTAINS(rep.out, "ok_but_wrong");
}

TEST(Contract, MeasureWithTheTrueCalibrationIsAccurate) {
  TempDir d;
  ASSERT_RUN_OK(gonio(d, {"simulate", "--out", "sim", "--points-only", "--frames", "30",
                          "--occluded-fraction", "0.4", "--point-noise", "0.05", "--seed", "4"}));
  ASSERT_RUN_OK(gonio(d, {"measure", "--calibration", "sim/truth_axis.yaml", "--points",
                          "sim/test_points.csv", "--out", "angles.csv"}));
  const Comparison c = compare(d / "sim/truth.csv", d / "angles.csv", 0.02);
  EXPECT_EQ(c.answered_unoccluded, c.unoccluded);
}

// A board turning in its own plane in front of the camera does not determine
// the intrinsics (every view is parallel, Zhang's degenerate case), so they are
// given, here the true ones (an axis file is accepted as intrinsics).
TEST(Contract, InPlaneBoardOverTheWholeTurn) {
  TempDir d;
  ASSERT_RUN_OK(gonio(
      d, {"simulate", "--out", "sim", "--points-only", "--placement", "in-plane",
          "--calibration-frames", "12", "--frames", "36", "--point-noise", "0.05", "--seed", "5"}));
  ASSERT_RUN_OK(gonio(
      d, {"calibrate", "axis", "--target", "sim/target.yaml", "--points", "sim/calib_points.csv",
          "--intrinsics", "sim/truth_axis.yaml", "--out", "axis.yaml"}));
  ASSERT_RUN_OK(gonio(d, {"measure", "--calibration", "axis.yaml", "--points",
                          "sim/test_points.csv", "--out", "angles.csv"}));
  const Comparison c = compare(d / "sim/truth.csv", d / "angles.csv", 0.05);
  EXPECT_EQ(c.answered_unoccluded, c.unoccluded);
}

TEST(Contract, IntrinsicsThenAxisWithGivenIntrinsics) {
  TempDir d;
  ASSERT_RUN_OK(gonio(d, {"simulate", "--out", "sim", "--points-only", "--placement", "dong",
                          "--calibration-frames", "12", "--frames", "20", "--distortion", "mild",
                          "--point-noise", "0.05", "--seed", "6"}));
  ASSERT_RUN_OK(gonio(d, {"calibrate", "intrinsics", "--target", "sim/target.yaml", "--points",
                          "sim/calib_points.csv", "--image-size", "640x480", "--loss", "welsch",
                          "--loss-scale", "1.0", "--fix-k3", "--out", "intr.yaml"}));
  const std::string intr = slurp(d / "intr.yaml");
  EXPECT_CONTAINS(intr, "kind: intrinsics");
  EXPECT_CONTAINS(intr, "camera_matrix: !!opencv-matrix");
  EXPECT_CONTAINS(intr, "loss: welsch");
  ASSERT_RUN_OK(
      gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--intrinsics", "intr.yaml",
                "--refine-intrinsics", "--points", "sim/calib_points.csv", "--out", "axis.yaml"}));
  EXPECT_CONTAINS(slurp(d / "axis.yaml"), "intrinsics_source: \"given, refined\"");
  const auto diff = gonio(d, {"diff", "axis.yaml", "sim/truth_axis.yaml"});
  ASSERT_RUN_OK(diff);
  const double dbar = std::stod(diff.out);
  EXPECT_LT(dbar, 10.0) << diff.out;  // one rotation sequence: focal length and distance trade off
  ASSERT_RUN_OK(gonio(d, {"measure", "--calibration", "axis.yaml", "--points",
                          "sim/test_points.csv", "--out", "angles.csv"}));
  const Comparison c = compare(d / "sim/truth.csv", d / "angles.csv", 0.05);
  EXPECT_GT(c.answered_unoccluded, 0);
}

TEST(Contract, DiffOfAFileWithItselfIsZero) {
  TempDir d;
  ASSERT_RUN_OK(gonio(d, {"simulate", "--out", "sim", "--points-only", "--frames", "1"}));
  const auto r = gonio(d, {"diff", "sim/truth_axis.yaml", "sim/truth_axis.yaml"});
  ASSERT_RUN_OK(r);
  EXPECT_EQ(std::stod(r.out), 0.0) << r.out;
  EXPECT_CONTAINS(r.out, "px");
  EXPECT_CONTAINS(r.out, "axis: 0.000000 px max");
}

// Rendered images, calibrated from the images as a user would.
TEST(Contract, ImagePipelineRecoversTheAngles) {
  TempDir d;
  const auto sim = gonio(d, {"simulate", "--out", "sim", "--calibration-frames", "10", "--frames",
                             "10", "--occluded-fraction", "0.3", "--blur", "0.8", "--noise", "1.5",
                             "--exposure-jitter", "0.2", "--seed", "8"});
  ASSERT_RUN_OK(sim);
  EXPECT_CONTAINS(sim.err, "simulate: rendering 1/20 calib/c000.png");
  EXPECT_TRUE(fs::exists(d / "sim/calib/c000.png"));
  EXPECT_TRUE(fs::exists(d / "sim/test/t009.png"));
  const auto cal = gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--images",
                             "sim/calib", "--out", "axis.yaml"});
  ASSERT_RUN_OK(cal);
  EXPECT_CONTAINS(cal.err, "calibrate: detecting 1/10 c000.png");
  const auto me = gonio(
      d, {"measure", "--calibration", "axis.yaml", "--images", "sim/test", "--out", "angles.csv"});
  ASSERT_RUN_OK(me);
  EXPECT_CONTAINS(me.err, "measure: 10/10 t009.png");
  const Comparison c = compare(d / "sim/truth.csv", d / "angles.csv", 0.05);
  EXPECT_EQ(c.answered_unoccluded, c.unoccluded);
  EXPECT_GE(c.answered_occluded, 0.85 * c.occluded);
}

// The board turns towards edge-on: near the ends the views must be refused,
// and whatever is answered must be right.
TEST(Contract, ImagePipelineEdgeOnWithDistortion) {
  TempDir d;
  ASSERT_RUN_OK(gonio(d, {"simulate", "--out",        "sim",  "--placement",
                          "edge-on",  "--distortion", "mild", "--calibration-frames",
                          "10",       "--frames",     "12",   "--occluded-fraction",
                          "0.4",      "--blur",       "0.8",  "--noise",
                          "1.5",      "--seed",       "9",    "-q"}));
  ASSERT_RUN_OK(gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--images",
                          "sim/calib", "--out", "axis.yaml", "-q"}));
  ASSERT_RUN_OK(gonio(d, {"measure", "--calibration", "axis.yaml", "--images", "sim/test", "--out",
                          "angles.csv", "-q"}));
  compare(d / "sim/truth.csv", d / "angles.csv", 0.05);
  auto truth = readTruthCsv(d / "sim/truth.csv");
  auto angles = readAnglesCsv(d / "angles.csv");
  ASSERT_TRUE(truth.ok() && angles.ok());
  ASSERT_EQ(truth->size(), angles->size());
  for (size_t i = 0; i < truth->size(); ++i) {
    const auto& t = truth->at(i);
    const auto& a = angles->at(i);
    ASSERT_EQ(t.frame, a.frame);
    if (std::abs(t.angle_deg) <= 60 && !t.occluded.value_or(false)) {
      EXPECT_EQ(a.status, "ok") << t.frame << " at " << t.angle_deg << " deg";
    }
  }
}

// In-plane board over the whole turn from images (intrinsics given).
TEST(Contract, ImagePipelineInPlaneWholeTurn) {
  TempDir d;
  ASSERT_RUN_OK(gonio(d, {"simulate", "--out",        "sim",  "--placement",
                          "in-plane", "--distortion", "mild", "--calibration-frames",
                          "10",       "--frames",     "12",   "--occluded-fraction",
                          "0.4",      "--blur",       "0.8",  "--noise",
                          "1.5",      "--seed",       "10",   "-q"}));
  ASSERT_RUN_OK(
      gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--intrinsics",
                "sim/truth_axis.yaml", "--images", "sim/calib", "--out", "axis.yaml", "-q"}));
  ASSERT_RUN_OK(gonio(d, {"measure", "--calibration", "axis.yaml", "--images", "sim/test", "--out",
                          "angles.csv", "-q"}));
  const Comparison c = compare(d / "sim/truth.csv", d / "angles.csv", 0.05);
  EXPECT_EQ(c.answered_unoccluded, c.unoccluded);
  EXPECT_GE(c.answered_occluded, 0.85 * c.occluded);
}

TEST(Contract, ImageWithoutCornersGivesNoTarget) {
  TempDir d;
  ASSERT_RUN_OK(gonio(d, {"simulate", "--out", "sim", "--points-only", "--frames", "1"}));
  fs::create_directory(d / "img");
  cv::imwrite(d / "img/blank.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
  ASSERT_RUN_OK(gonio(d, {"measure", "--calibration", "sim/truth_axis.yaml", "--images", "img",
                          "--out", "angles.csv"}));
  auto rows = readAnglesCsv(d / "angles.csv");
  ASSERT_TRUE(rows.ok()) << rows.error();
  ASSERT_EQ(rows->size(), 1u);
  EXPECT_EQ(rows->at(0).frame, "blank");
  EXPECT_EQ(rows->at(0).status, "no_target");
  EXPECT_FALSE(rows->at(0).angle_deg.has_value());
}

// A calibration points file from the simulator with frame `drop` cut to 3 points.
void writeThinnedPoints(const TempDir& d, const std::string& drop) {
  const auto ls = test::lines(slurp(d / "sim/calib_points.csv"));
  std::string out = ls[0] + "\n";
  int kept = 0;
  for (size_t i = 1; i < ls.size(); ++i) {
    if (ls[i].rfind(drop + ",", 0) == 0 && kept++ >= 3) continue;
    out += ls[i] + "\n";
  }
  spit(d / "thin.csv", out);
}

TEST(Contract, FrameWithoutBoardIsSkippedWithAWarningOrAnErrorWhenStrict) {
  TempDir d;
  ASSERT_RUN_OK(gonio(d, {"simulate", "--out", "sim", "--points-only", "--calibration-frames", "8",
                          "--frames", "1"}));
  writeThinnedPoints(d, "c003");
  const auto r = gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--points",
                           "thin.csv", "--image-size", "640x480", "--out", "axis.yaml"});
  ASSERT_RUN_OK(r);
  EXPECT_CONTAINS(r.err, "gonio: warning: thin.csv: frame 'c003' has only 3 points");
  auto strict =
      gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--points", "thin.csv",
                "--image-size", "640x480", "--strict", "--out", "strict.yaml"});
  expectCleanFailure(strict, 1, "thin.csv", d / "strict.yaml");
  EXPECT_CONTAINS(strict.err, "c003");
}

TEST(Contract, ImageWithoutBoardIsSkippedWithAWarningOrAnErrorWhenStrict) {
  TempDir d;
  ASSERT_RUN_OK(
      gonio(d, {"simulate", "--out", "sim", "--calibration-frames", "6", "--frames", "1", "-q"}));
  cv::imwrite(d / "sim/calib/c003b.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(110)));
  const auto r = gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--images",
                           "sim/calib", "--out", "axis.yaml"});
  ASSERT_RUN_OK(r);
  EXPECT_CONTAINS(r.err, "gonio: warning: sim/calib/c003b.png: no board found");
  auto cal = readAxisCalibrationFile(d / "axis.yaml");
  ASSERT_TRUE(cal.ok()) << cal.error();
  EXPECT_EQ(cal->provenance.frames.size(), 6u);  // c003b not among them
  const auto strict = gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--images",
                                "sim/calib", "--strict", "--out", "strict.yaml"});
  expectCleanFailure(strict, 1, "sim/calib/c003b.png", d / "strict.yaml");
  const auto intr = gonio(d, {"calibrate", "intrinsics", "--target", "sim/target.yaml", "--images",
                              "sim/calib", "--strict", "--out", "intr.yaml"});
  expectCleanFailure(intr, 1, "sim/calib/c003b.png", d / "intr.yaml");
}

TEST(Contract, ReferenceFrameWithoutBoardIsAnError) {
  TempDir d;
  ASSERT_RUN_OK(gonio(d, {"simulate", "--out", "sim", "--points-only", "--calibration-frames", "8",
                          "--frames", "1"}));
  writeThinnedPoints(d, "c000");
  const auto r = gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--points",
                           "thin.csv", "--image-size", "640x480", "--out", "axis.yaml"});
  expectCleanFailure(r, 1, "thin.csv", d / "axis.yaml");
  EXPECT_CONTAINS(r.err, "reference");
}

TEST(Contract, CalibrationWithLargeResidualsIsRefused) {
  TempDir d;
  ASSERT_RUN_OK(gonio(d, {"simulate", "--out", "sim", "--points-only", "--calibration-frames", "8",
                          "--frames", "1"}));
  // Mislabel three frames (id -> 5 id mod 48, not a symmetry of the grid).
  const auto ls = test::lines(slurp(d / "sim/calib_points.csv"));
  std::string out = ls[0] + "\n";
  for (size_t i = 1; i < ls.size(); ++i) {
    const std::string& l = ls[i];
    if (l.rfind("c002,", 0) == 0 || l.rfind("c004,", 0) == 0 || l.rfind("c006,", 0) == 0) {
      const auto comma = l.rfind(',');
      out +=
          l.substr(0, comma + 1) + std::to_string(std::stoi(l.substr(comma + 1)) * 5 % 48) + "\n";
    } else {
      out += l + "\n";
    }
  }
  spit(d / "bad.csv", out);
  const auto r = gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--points",
                           "bad.csv", "--image-size", "640x480", "--out", "axis.yaml"});
  expectCleanFailure(r, 1, "bad.csv", d / "axis.yaml");
}

// ------------------------------------------------------------- bad input

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_RUN_OK(gonio(d, {"simulate", "--out", "sim", "--points-only", "--calibration-frames",
                            "6", "--frames", "2"}));
  }
  RunResult axisFromPoints(const std::string& target, const std::string& points) {
    return gonio(d, {"calibrate", "axis", "--target", target, "--points", points, "--image-size",
                     "640x480", "--out", "axis.yaml"});
  }
  TempDir d;
};

TEST_F(BadInput, MissingTargetFile) {
  expectCleanFailure(axisFromPoints("nope.yaml", "sim/calib_points.csv"), 1,
                     "nope.yaml: no such file", d / "axis.yaml");
}

TEST_F(BadInput, UnknownTargetType) {
  spit(d / "t.yaml", "type: charuco\ncols: 6\nrows: 8\nsquare_mm: 30\n");
  const auto r = axisFromPoints("t.yaml", "sim/calib_points.csv");
  expectCleanFailure(r, 1, "t.yaml", d / "axis.yaml");
  EXPECT_CONTAINS(r.err, "unknown target type 'charuco'");
}

TEST_F(BadInput, MalformedTargetFile) {
  spit(d / "t.yaml", "type: checkerboard\ncols: [6\n");
  expectCleanFailure(axisFromPoints("t.yaml", "sim/calib_points.csv"), 1, "t.yaml",
                     d / "axis.yaml");
}

TEST_F(BadInput, MissingPointsFile) {
  expectCleanFailure(axisFromPoints("sim/target.yaml", "none.csv"), 1, "none.csv: no such file",
                     d / "axis.yaml");
}

TEST_F(BadInput, WrongColumn) {
  spit(d / "p.csv", "frame,x,y,id\nc000,1,2,0\n");
  const auto r = axisFromPoints("sim/target.yaml", "p.csv");
  expectCleanFailure(r, 1, "p.csv:1", d / "axis.yaml");
  EXPECT_CONTAINS(r.err, "expected 'u'");
}

TEST_F(BadInput, NonNumericValue) {
  std::string text = slurp(d / "sim/calib_points.csv");
  text += "c000,abc,2,0\n";
  spit(d / "p.csv", text);
  const auto r = axisFromPoints("sim/target.yaml", "p.csv");
  expectCleanFailure(r, 1, "p.csv:", d / "axis.yaml");
  EXPECT_CONTAINS(r.err, "u is not a finite number: 'abc'");
}

TEST_F(BadInput, UnlabeledPointsForCalibration) {
  const auto r = axisFromPoints("sim/target.yaml", "sim/test_points.csv");
  expectCleanFailure(r, 1, "sim/test_points.csv:2", d / "axis.yaml");
  EXPECT_CONTAINS(r.err, "labeled");
}

TEST_F(BadInput, TooFewViews) {
  const auto ls = test::lines(slurp(d / "sim/calib_points.csv"));
  std::string text = ls[0] + "\n";
  for (size_t i = 1; i < ls.size(); ++i)
    if (ls[i].rfind("c000,", 0) == 0 || ls[i].rfind("c001,", 0) == 0) text += ls[i] + "\n";
  spit(d / "two.csv", text);
  const auto r = axisFromPoints("sim/target.yaml", "two.csv");
  expectCleanFailure(r, 1, "two.csv", d / "axis.yaml");
  EXPECT_CONTAINS(r.err, "need at least 3");
}

TEST_F(BadInput, ImagesWithNoBoard) {
  fs::create_directory(d / "img");
  for (const char* n : {"a.png", "b.png", "c.png", "d.png"})
    cv::imwrite(d / (std::string("img/") + n), cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
  const auto r = gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--images", "img",
                           "--out", "axis.yaml"});
  expectCleanFailure(r, 1, "img/a.png", d / "axis.yaml");
  EXPECT_CONTAINS(r.err, "no board");
  const auto ri = gonio(d, {"calibrate", "intrinsics", "--target", "sim/target.yaml", "--images",
                            "img", "--out", "intr.yaml"});
  expectCleanFailure(ri, 1, "img", d / "intr.yaml");
}

TEST_F(BadInput, CorruptImage) {
  fs::create_directory(d / "img");
  spit(d / "img/a.png", "not a png");
  const auto r = gonio(d, {"measure", "--calibration", "sim/truth_axis.yaml", "--images", "img",
                           "--out", "angles.csv"});
  expectCleanFailure(r, 1, "img/a.png", d / "angles.csv");
}

TEST_F(BadInput, MissingImageFolder) {
  const auto r = gonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--images", "noimg",
                           "--out", "axis.yaml"});
  expectCleanFailure(r, 1, "noimg: no such folder", d / "axis.yaml");
}

TEST_F(BadInput, UnknownLossIsAUsageError) {
  const auto r = gonio(
      d, {"calibrate", "axis", "--target", "sim/target.yaml", "--points", "sim/calib_points.csv",
          "--image-size", "640x480", "--loss", "tukey", "--out", "axis.yaml"});
  expectCleanFailure(r, 2, "--loss", d / "axis.yaml");
  EXPECT_CONTAINS(r.err, "tukey");
}

TEST_F(BadInput, ImagesAndPointsTogetherIsAUsageError) {
  const auto r = gonio(d, {"measure", "--calibration", "sim/truth_axis.yaml", "--images", "sim",
                           "--points", "sim/test_points.csv", "--out", "angles.csv"});
  EXPECT_EQ(r.code, 2) << test::describe(r);
  EXPECT_EQ(r.errorLines().size(), 1u) << test::describe(r);
  EXPECT_FALSE(fs::exists(d / "angles.csv"));
}

TEST_F(BadInput, MissingRequiredOptionIsAUsageError) {
  const auto r = gonio(d, {"measure", "--points", "sim/test_points.csv", "--out", "angles.csv"});
  expectCleanFailure(r, 2, "--calibration", d / "angles.csv");
}

TEST_F(BadInput, MissingCalibrationFile) {
  const auto r = gonio(d, {"measure", "--calibration", "axis.yaml", "--points",
                           "sim/test_points.csv", "--out", "angles.csv"});
  expectCleanFailure(r, 1, "axis.yaml: no such file", d / "angles.csv");
}

TEST_F(BadInput, IntrinsicsFileGivenToMeasure) {
  std::string text = slurp(d / "sim/truth_axis.yaml");
  // Drop the axis nodes and call it an intrinsics file (complete: end marker).
  text = text.substr(0, text.find("# p_out")) + "end_of_calibration: complete\n";
  text.replace(text.find("kind: axis"), 10, "kind: intrinsics");
  spit(d / "intr.yaml", text);
  const auto r = gonio(d, {"measure", "--calibration", "intr.yaml", "--points",
                           "sim/test_points.csv", "--out", "angles.csv"});
  expectCleanFailure(r, 1, "intr.yaml", d / "angles.csv");
  EXPECT_CONTAINS(r.err, "'axis'");
}

TEST_F(BadInput, MalformedCalibrationNode) {
  std::string text = slurp(d / "sim/truth_axis.yaml");
  text.replace(text.find("t_mm: "), 6, "t_mm: far\n   x: ");
  spit(d / "bad.yaml", text);
  const auto r = gonio(d, {"measure", "--calibration", "bad.yaml", "--points",
                           "sim/test_points.csv", "--out", "angles.csv"});
  expectCleanFailure(r, 1, "bad.yaml", d / "angles.csv");
  EXPECT_CONTAINS(r.err, "axis/t_mm");
}

TEST_F(BadInput, OutputFolderMissing) {
  const auto r = gonio(d, {"measure", "--calibration", "sim/truth_axis.yaml", "--points",
                           "sim/test_points.csv", "--out", "nodir/angles.csv"});
  expectCleanFailure(r, 1, "nodir/angles.csv", "");
  EXPECT_FALSE(fs::exists(d / "nodir"));
}

TEST_F(BadInput, DiffOfDifferentImageSizes) {
  ASSERT_RUN_OK(gonio(
      d, {"simulate", "--out", "big", "--points-only", "--frames", "1", "--size", "1280x960"}));
  const auto r = gonio(d, {"diff", "sim/truth_axis.yaml", "big/truth_axis.yaml"});
  expectCleanFailure(r, 1, "big/truth_axis.yaml", "");
}

TEST_F(BadInput, ReportWithBadTruth) {
  spit(d / "truth.csv", "frame,angle\nt000,1\n");
  ASSERT_RUN_OK(gonio(d, {"measure", "--calibration", "sim/truth_axis.yaml", "--points",
                          "sim/test_points.csv", "--out", "angles.csv"}));
  const auto r = gonio(d, {"report", "--truth", "truth.csv", "angles.csv"});
  expectCleanFailure(r, 1, "truth.csv:1", "");
}

// A truth frame given twice would count twice; a report that matches no
// frame (another run's truth) is an error, not an empty table with exit 0.
TEST_F(BadInput, ReportRefusesRepeatedFramesAndNoMatch) {
  ASSERT_RUN_OK(gonio(d, {"measure", "--calibration", "sim/truth_axis.yaml", "--points",
                          "sim/test_points.csv", "--out", "angles.csv"}));
  const std::string truth = slurp(d / "sim/truth.csv");
  const auto rows = test::lines(truth);
  ASSERT_GE(rows.size(), 2u);
  spit(d / "twice.csv", truth + rows[1] + "\n");
  expectCleanFailure(gonio(d, {"report", "--truth", "twice.csv", "angles.csv"}), 1,
                     "twice.csv: frame", "");
  std::string other = rows[0] + "\n";
  for (size_t i = 1; i < rows.size(); ++i) other += "other_" + rows[i] + "\n";
  spit(d / "other.csv", other);
  const auto r = gonio(d, {"report", "--truth", "other.csv", "angles.csv"});
  expectCleanFailure(r, 1, "angles.csv", "");
  EXPECT_CONTAINS(r.err, "none of its");
}

TEST_F(BadInput, BadSimulateValueIsAUsageError) {
  const auto r = gonio(d, {"simulate", "--out", "s3", "--occluded-fraction", "1.5"});
  expectCleanFailure(r, 2, "--occluded-fraction", "");
  EXPECT_FALSE(fs::exists(d / "s3"));
}

TEST_F(BadInput, BadImageSizeIsAUsageError) {
  const auto r = gonio(d, {"calibrate", "intrinsics", "--target", "sim/target.yaml", "--points",
                           "sim/calib_points.csv", "--image-size", "640", "--out", "intr.yaml"});
  expectCleanFailure(r, 2, "--image-size", d / "intr.yaml");
}

TEST(Contract, SimulateRefusesToMixWithAnEarlierRun) {
  TempDir d;
  ASSERT_RUN_OK(
      gonio(d, {"simulate", "--out", "sim", "--calibration-frames", "4", "--frames", "2", "-q"}));
  const auto again =
      gonio(d, {"simulate", "--out", "sim", "--calibration-frames", "3", "--frames", "1", "-q"});
  expectCleanFailure(again, 1, "sim", "");
  EXPECT_CONTAINS(again.err, "--overwrite");
  ASSERT_RUN_OK(gonio(d, {"simulate", "--out", "sim", "--calibration-frames", "3", "--frames", "1",
                          "--overwrite", "-q"}));
  EXPECT_TRUE(fs::exists(d / "sim/calib/c002.png"));
  EXPECT_FALSE(fs::exists(d / "sim/calib/c003.png"));
  EXPECT_FALSE(fs::exists(d / "sim/test/t001.png"));
}

TEST_F(BadInput, UnknownPlacementIsAUsageError) {
  const auto r = gonio(d, {"simulate", "--out", "s2", "--placement", "sideways"});
  expectCleanFailure(r, 2, "sideways", "");
  EXPECT_FALSE(fs::exists(d / "s2"));
}

// ------------------------------------------------------------------ help

TEST(Contract, HelpDocumentsEveryOptionWithDefaults) {
  TempDir d;
  const auto top = gonio(d, {"--help"});
  ASSERT_RUN_OK(top);
  for (const char* sub : {"calibrate", "measure", "diff", "simulate", "report"})
    EXPECT_CONTAINS(top.out, sub);
  const auto axis = gonio(d, {"calibrate", "axis", "--help"});
  ASSERT_RUN_OK(axis);
  for (const char* opt : {"--target", "--intrinsics", "--images", "--points", "--out", "--loss",
                          "--loss-scale", "--refine-intrinsics", "--strict", "huber"})
    EXPECT_CONTAINS(axis.out, opt);
  const auto me = gonio(d, {"measure", "--help"});
  ASSERT_RUN_OK(me);
  EXPECT_CONTAINS(me.out, "--eligibility-ratio");
  const auto si = gonio(d, {"simulate", "--help"});
  ASSERT_RUN_OK(si);
  for (const char* opt : {"--frames", "--calibration-frames", "--placement", "--range-deg",
                          "--blur", "--noise", "--exposure-jitter", "--occluded-fraction",
                          "--distortion", "--size", "--seed", "--points-only", "640x480", "dong"})
    EXPECT_CONTAINS(si.out, opt);
}

}  // namespace
}  // namespace gonio::cli
