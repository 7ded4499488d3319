// File formats of the command line: round trips and every reader error.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "cli_util.h"
#include "gonio/cli/report.h"
#include "gonio/cli/scenes.h"
#include "gonio/io/atomic_file.h"
#include "gonio/io/calibration_file.h"
#include "gonio/io/csv_files.h"
#include "gonio/io/target_file.h"

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary
namespace {

using test::slurp;
using test::spit;
using test::TempDir;

// Parameters print as one identifier-like word (they end up in ctest's test names).
std::string token(const char* text) {
  std::string t;
  for (const char* c = text; *c; ++c) {
    if (std::isalnum(static_cast<unsigned char>(*c)))
      t += *c;
    else if (!t.empty() && t.back() != '_')
      t += '_';
  }
  return t;
}

bool contains(const std::string& s, const std::string& sub) {
  return s.find(sub) != std::string::npos;
}

// ---------------------------------------------------------------- target

TEST(TargetFile, RoundTrips) {
  TempDir dir;
  vision::Target t;
  t.cols = 9;
  t.rows = 6;
  t.square_mm = 24.5;
  ASSERT_TRUE(writeTargetFile(dir / "t.yaml", t).ok());
  auto r = readTargetFile(dir / "t.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->cols, 9);
  EXPECT_EQ(r->rows, 6);
  EXPECT_DOUBLE_EQ(r->square_mm, 24.5);
}

struct BadTarget {
  const char* text;
  const char* expect;  // in the message, besides the file name
};

void PrintTo(const BadTarget& b, std::ostream* os) { *os << token(b.expect); }

class TargetFileErrors : public ::testing::TestWithParam<BadTarget> {};

TEST_P(TargetFileErrors, NameFileAndKey) {
  TempDir dir;
  const std::string path = dir / "bad.yaml";
  spit(path, GetParam().text);
  auto r = readTargetFile(path);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(contains(r.error(), path)) << r.error();
  EXPECT_TRUE(contains(r.error(), GetParam().expect)) << r.error();
  EXPECT_EQ(r.error().find('\n'), std::string::npos) << "one line: " << r.error();
}

INSTANTIATE_TEST_SUITE_P(
    All, TargetFileErrors,
    ::testing::Values(
        BadTarget{"type: charuco\ncols: 6\nrows: 8\nsquare_mm: 30\n",
                  "unknown target type 'charuco'"},
        BadTarget{"cols: 6\nrows: 8\nsquare_mm: 30\n", "'type'"},
        BadTarget{"type: checkerboard\nrows: 8\nsquare_mm: 30\n", "'cols'"},
        BadTarget{"type: checkerboard\ncols: 6\nsquare_mm: 30\n", "'rows'"},
        BadTarget{"type: checkerboard\ncols: 6\nrows: 8\n", "'square_mm'"},
        BadTarget{"type: checkerboard\ncols: six\nrows: 8\nsquare_mm: 30\n",
                  "'cols' must be an integer"},
        BadTarget{"type: checkerboard\ncols: 6.5\nrows: 8\nsquare_mm: 30\n",
                  "'cols' must be an integer"},
        BadTarget{"type: checkerboard\ncols: 6\nrows: 8\nsquare_mm: .nan\n",
                  "'square_mm' must be a finite"},
        BadTarget{"type: checkerboard\ncols: 6\nrows: 8\nsquare_mm: -3\n",
                  "square_mm must be a positive"},
        BadTarget{"type: checkerboard\ncols: 1\nrows: 8\nsquare_mm: 30\n", "at least 2 x 2"},
        BadTarget{"type: checkerboard\ncols: 6\nrows: 8\nsquare: 30\n", "unknown key 'square'"},
        BadTarget{"type: checkerboard\ncols: 6\nrows: 8\ncols: 9\nsquare_mm: 30\n",
                  "key 'cols' given twice"},
        BadTarget{"type: checkerboard\ncols: [6\n", "not valid YAML"},
        BadTarget{"- 1\n- 2\n", "expected a map"}, BadTarget{"", "empty target file"}));

TEST(TargetFile, ShippedTargetsParse) {
  for (const auto& e :
       std::filesystem::directory_iterator(std::string(GONIO_SOURCE_DIR) + "/config/targets")) {
    auto r = readTargetFile(e.path().string());
    EXPECT_TRUE(r.ok()) << r.error();
  }
}

TEST(TargetFile, MissingFileIsNamed) {
  auto r = readTargetFile("/nonexistent/target.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_CONTAINS(r.error(), "/nonexistent/target.yaml: no such file");
}

// ----------------------------------------------------------- calibration

CalibrationFile sampleAxisFile() {
  CalibrationFile f;
  f.camera.width = 640;
  f.camera.height = 480;
  f.camera.fx = 801.123456789012;
  f.camera.fy = 799.5;
  f.camera.cx = 321.25;
  f.camera.cy = 244.75;
  f.camera.dist = {-0.081234567, 0.0212, 1e-4, -2e-4, 0.001};
  f.target.cols = 6;
  f.target.rows = 8;
  f.target.square_mm = 30;
  f.has_target = true;
  f.axis.rvec_world_from_target = {-0.2917, 0.4050, -0.2588};
  f.axis.rvec_cam_from_world = {-2.2163, 1.0434, -0.0574};
  f.axis.t_mm = 200.000000001;
  f.axis.T_cam_from_world = {30, 540, -440};
  f.direction_rule = vision::chooseAxisDirection(f.axis.axisDirectionInCamera()).rule;
  f.direction_reversed = vision::chooseAxisDirection(f.axis.axisDirectionInCamera()).flip;
  f.has_axis = true;
  f.provenance.calibration_time = "2026-12-13T06:16:26Z";
  f.provenance.gonio_version = "0.1.0";
  f.provenance.source = "calib";
  f.provenance.rms_px = 0.1234;
  f.provenance.loss = {vision::RobustLossType::kWelsch, 1.5};
  f.provenance.frames = {"000", "c001", "2.5"};  // numeric-looking names stay strings
  f.provenance.per_view_rms_px = {0.1, 0.2, 0.3};
  f.provenance.intrinsics_stddev = {0.5, 0.4, 0.3, 0.2, 1e-3, 2e-3, 1e-5, 2e-5, 0};
  f.provenance.intrinsics_source = "sequence";
  f.provenance.warnings = {"angle range is small: 20 deg"};
  f.frame_angles_deg = {0, 12.5, -33.25};
  f.frame_angle_stddev_deg = {0, 0.001, 0.002};
  return f;
}

TEST(CalibrationFile, AxisRoundTripsExactly) {
  TempDir dir;
  const CalibrationFile f = sampleAxisFile();
  ASSERT_TRUE(writeCalibrationFile(dir / "axis.yaml", f).ok());
  auto r = readAxisCalibrationFile(dir / "axis.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  const CalibrationFile& g = r.value();
  EXPECT_EQ(g.camera.width, 640);
  EXPECT_EQ(g.camera.height, 480);
  EXPECT_EQ(g.camera.params(), f.camera.params());
  EXPECT_EQ(g.axis.params(), f.axis.params());
  EXPECT_EQ(g.target.cols, 6);
  EXPECT_EQ(g.target.rows, 8);
  EXPECT_EQ(g.target.square_mm, 30);
  EXPECT_EQ(g.provenance.frames, f.provenance.frames);
  EXPECT_EQ(g.provenance.per_view_rms_px, f.provenance.per_view_rms_px);
  EXPECT_EQ(g.provenance.intrinsics_stddev, f.provenance.intrinsics_stddev);
  EXPECT_EQ(g.provenance.loss.type, vision::RobustLossType::kWelsch);
  EXPECT_EQ(g.provenance.loss.scale_px, 1.5);
  EXPECT_EQ(g.provenance.rms_px, 0.1234);
  EXPECT_EQ(g.provenance.calibration_time, f.provenance.calibration_time);
  EXPECT_EQ(g.provenance.intrinsics_source, "sequence");
  EXPECT_EQ(g.provenance.warnings, f.provenance.warnings);
  EXPECT_EQ(g.frame_angles_deg, f.frame_angles_deg);
  EXPECT_EQ(g.frame_angle_stddev_deg, f.frame_angle_stddev_deg);
  EXPECT_TRUE(g.covariance.isZero(0));  // written as zeros, read as zeros
  EXPECT_EQ(g.direction_rule, f.direction_rule);
  EXPECT_EQ(g.direction_reversed, f.direction_reversed);
}

TEST(CalibrationFile, CovarianceRoundTripsAndIsChecked) {
  TempDir dir;
  CalibrationFile f = sampleAxisFile();
  for (int i = 0; i < 19; ++i)
    for (int j = 0; j < 19; ++j) f.covariance(i, j) = (i == j ? 1e-4 * (i + 1) : 1e-7 * (i - j));
  ASSERT_TRUE(writeCalibrationFile(dir / "axis.yaml", f).ok());
  auto r = readAxisCalibrationFile(dir / "axis.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->covariance, f.covariance);
  EXPECT_EQ(r->axisCalibration().covariance, f.covariance);
  f.covariance(3, 3) = -1;
  ASSERT_TRUE(writeCalibrationFile(dir / "bad.yaml", f).ok());
  auto bad = readAxisCalibrationFile(dir / "bad.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_CONTAINS(bad.error(), "covariance");
}

TEST(CalibrationFile, WritesOpenCvSampleNodes) {
  const std::string text = calibrationFileText(sampleAxisFile());
  EXPECT_CONTAINS(text, "%YAML:1.0");
  EXPECT_CONTAINS(text, "image_width: 640");
  EXPECT_CONTAINS(text, "camera_matrix: !!opencv-matrix");
  EXPECT_CONTAINS(text, "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5");
}

TEST(CalibrationFile, IntrinsicsFileLoadsAsIntrinsicsButNotAsAxis) {
  TempDir dir;
  CalibrationFile f = sampleAxisFile();
  f.has_axis = false;
  ASSERT_TRUE(writeCalibrationFile(dir / "intr.yaml", f).ok());
  auto r = readCalibrationFile(dir / "intr.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_FALSE(r->has_axis);
  EXPECT_EQ(r->camera.params(), f.camera.params());
  auto a = readAxisCalibrationFile(dir / "intr.yaml");
  ASSERT_FALSE(a.ok());
  EXPECT_CONTAINS(a.error(), dir / "intr.yaml");
  EXPECT_CONTAINS(a.error(), "'axis'");
}

TEST(CalibrationFile, ReadsOpenCvSampleOutput) {
  TempDir dir;
  // As opencv/samples/cpp/calibration.cpp writes it (5x1 distortion).
  spit(dir / "cv.yml", R"(%YAML:1.0
---
calibration_time: "Sun Dec 13 06:16:26 2026"
nframes: 20
image_width: 640
image_height: 480
board_width: 9
board_height: 6
square_size: 25.
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3e+02, 0., 3.4e+02, 0., 5.3e+02, 2.3e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -2.8e-01, 5.0e-02, 1.0e-03, -1.0e-04, 1.0e-01 ]
avg_reprojection_error: 3.9e-01
)");
  auto r = readCalibrationFile(dir / "cv.yml");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->camera.fx, 530);
  EXPECT_EQ(r->camera.cx, 340);
  EXPECT_EQ(r->camera.dist[0], -0.28);
  EXPECT_EQ(r->camera.dist[4], 0.1);
  EXPECT_EQ(r->provenance.rms_px, 0.39);
}

struct BadNode {
  const char* find;     // text in a valid axis file ...
  const char* replace;  // ... replaced by this
  const char* expect;   // in the message
};

void PrintTo(const BadNode& b, std::ostream* os) { *os << token(b.expect); }

class CalibrationFileErrors : public ::testing::TestWithParam<BadNode> {};

TEST_P(CalibrationFileErrors, NameFileAndNode) {
  TempDir dir;
  std::string text = calibrationFileText(sampleAxisFile());
  const auto pos = text.find(GetParam().find);
  ASSERT_NE(pos, std::string::npos) << GetParam().find << " not in\n" << text;
  text.replace(pos, std::string(GetParam().find).size(), GetParam().replace);
  const std::string path = dir / "axis.yaml";
  spit(path, text);
  auto r = readAxisCalibrationFile(path);
  ASSERT_FALSE(r.ok()) << text;
  EXPECT_TRUE(contains(r.error(), path)) << r.error();
  EXPECT_TRUE(contains(r.error(), GetParam().expect)) << r.error();
  EXPECT_EQ(r.error().find('\n'), std::string::npos) << r.error();
}

INSTANTIATE_TEST_SUITE_P(
    All, CalibrationFileErrors,
    ::testing::Values(
        BadNode{"image_width: 640", "", "missing node 'image_width'"},
        BadNode{"image_width: 640", "image_width: wide", "node 'image_width': expected an integer"},
        BadNode{"image_height: 480", "image_height: -480", "node 'image_height': must be positive"},
        BadNode{"camera_matrix: !!opencv-matrix", "camera_matrx: !!opencv-matrix",
                "missing node 'camera_matrix'"},
        BadNode{"   rows: 3\n   cols: 3", "   rows: 1\n   cols: 9",
                "node 'camera_matrix': expected 3x3, got 1x9"},
        BadNode{"data: [ 8.0112345678901", "data: [ .nan, 8.0112345678901", "node 'camera_matrix'"},
        BadNode{"   rows: 1\n   cols: 5", "   rows: 1\n   cols: 4",
                "node 'distortion_coefficients'"},
        BadNode{"distortion_coefficients: !!opencv-matrix",
                "distortion_coefficients: 3\nunused: !!opencv-matrix",
                "node 'distortion_coefficients': expected an !!opencv-matrix"},
        BadNode{"loss: welsch", "loss: tukey", "node 'loss': unknown loss 'tukey'"},
        BadNode{"rms_px: ", "rms_px: abc\nx: ", "node 'rms_px': expected a number"},
        BadNode{"target:\n", "targt:\n", "missing node 'target'"},
        BadNode{"type: checkerboard", "type: charuco",
                "node 'target/type': unknown target type 'charuco'"},
        BadNode{"cols: 6", "cols: 1", "node 'target'"},
        BadNode{"t_mm: ", "t_mm: x\n   y: ", "node 'axis/t_mm': expected a number"},
        BadNode{"rvec_world_from_target: [ ", "rvec_world_from_target: [ 1., ",
                "node 'axis/rvec_world_from_target': expected 3 numbers, got 4"},
        BadNode{"rvec_cam_from_world", "rvec_cam_from_wrld",
                "missing node 'axis/rvec_cam_from_world'"},
        BadNode{"T_cam_from_world: [ 30.", "T_cam_from_world: [ .inf",
                "node 'axis/T_cam_from_world[0]': not a finite number"},
        BadNode{"direction_in_camera: [ ", "direction_in_camera: [ 0.5, 0.5, 0.5 ]\n   old: [ ",
                "node 'axis/direction_in_camera': disagrees"},
        BadNode{"frame_angles_deg: [ 0., ", "frame_angles_deg: [ ",
                "node 'frame_angles_deg': expected one angle per frame"},
        BadNode{"%YAML:1.0", "%YAML:1.0\n: : [", "not a valid OpenCV YAML file"},
        // the parser's own words and line, not OpenCV's function names
        BadNode{"image_height: 480", "image_height: [480,",
                "axis.yaml:10: not a valid OpenCV YAML"},
        BadNode{"image_height: 480", "image_height: .Nax",
                "axis.yaml:9: not a valid OpenCV YAML file: Bad format of floating-point"},
        // an integer matrix would truncate the focal length silently
        BadNode{"   dt: d\n   data: [ 8.0112345678901", "   dt: i\n   data: [ 8.0112345678901",
                "node 'camera_matrix': dt must be d (double) or f (float)"}));

TEST(CalibrationFile, MissingFileIsNamed) {
  auto r = readCalibrationFile("/nonexistent/a.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_CONTAINS(r.error(), "/nonexistent/a.yaml: no such file");
}

// ------------------------------------------------------------- points CSV

TEST(PointsCsv, RoundTripsInOrderOfFirstAppearance) {
  TempDir dir;
  spit(dir / "p.csv", "frame,u,v,id\r\nb,1.5,2.5,3\r\n\r\na,10,20,\nb, 3.25 ,4,7\n");
  auto r = readPointsCsv(dir / "p.csv");
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ(r->at(0).name, "b");
  EXPECT_EQ(r->at(1).name, "a");
  ASSERT_EQ(r->at(0).uv.size(), 2u);
  EXPECT_EQ(r->at(0).uv[1].x(), 3.25);
  EXPECT_EQ(r->at(0).ids, (std::vector<int>{3, 7}));
  EXPECT_EQ(r->at(0).lines, (std::vector<int>{2, 5}));
  EXPECT_EQ(r->at(1).ids, (std::vector<int>{-1}));
  ASSERT_TRUE(writePointsCsv(dir / "q.csv", r.value()).ok());
  auto q = readPointsCsv(dir / "q.csv");
  ASSERT_TRUE(q.ok()) << q.error();
  EXPECT_EQ(q->at(0).ids, r->at(0).ids);
  EXPECT_EQ(q->at(1).uv, r->at(1).uv);
}

TEST(PointsCsv, AcceptsAByteOrderMark) {
  TempDir dir;
  spit(dir / "p.csv",
       "\xEF\xBB\xBF"
       "frame,u,v,id\nf,1,2,\n");
  auto r = readPointsCsv(dir / "p.csv");
  ASSERT_TRUE(r.ok()) << r.error();
}

TEST(PointsCsv, ExtraColumnsAreIgnored) {
  TempDir dir;
  spit(dir / "p.csv", "frame,u,v,id,strength\nf,1,2,,40.5\n");
  auto r = readPointsCsv(dir / "p.csv");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->at(0).uv.size(), 1u);
}

struct BadCsv {
  const char* text;
  const char* expect;  // after "path"
};

void PrintTo(const BadCsv& b, std::ostream* os) { *os << token(b.expect); }

class PointsCsvErrors : public ::testing::TestWithParam<BadCsv> {};

const std::string kLongHeader = "frame," + std::string(5000, 'x') + "\n";

TEST_P(PointsCsvErrors, NameFileLineAndProblem) {
  TempDir dir;
  const std::string path = dir / "p.csv";
  spit(path, GetParam().text);
  vision::Target t;
  t.cols = 6;
  t.rows = 8;
  t.square_mm = 30;
  auto r = readPointsCsv(path, &t);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(contains(r.error(), path + GetParam().expect)) << r.error();
}

INSTANTIATE_TEST_SUITE_P(
    All, PointsCsvErrors,
    ::testing::Values(
        BadCsv{"", ": empty file"}, BadCsv{"frame,u,v,id\n", ": no points"},
        BadCsv{"frame,x,v,id\nf,1,2,3\n", ":1: column 2 is 'x', expected 'u'"},
        // a binary file or a terminal escape is quoted printable and short
        BadCsv{"\x1b[31mgarbage,u,v,id\nf,1,2,3\n", ":1: column 1 is '\\x1b[31mgarbage', expected"},
        BadCsv{kLongHeader.c_str(),
               ":1: column 2 is 'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx... (5000 bytes)'"},
        BadCsv{"frame,u,v\nf,1,2\n", ":1: header lacks column 'id'"},
        BadCsv{"frame,u,v,id\nf,1,2,3\nf,one,2,4\n", ":3: u is not a finite number: 'one'"},
        BadCsv{"frame,u,v,id\nf,1,nan,3\n", ":2: v is not a finite number"},
        BadCsv{"frame,u,v,id\nf,1,2\n", ":2: expected 4 fields, got 3"},
        BadCsv{"frame,u,v,id\nf,1,2,3,4\n", ":2: expected 4 fields, got 5"},
        BadCsv{"frame,u,v,id\n,1,2,3\n", ":2: empty frame name"},
        BadCsv{"frame,u,v,id\nf,1,2,-1\n", ":2: id must be empty or a non-negative integer"},
        BadCsv{"frame,u,v,id\nf,1,2,2.5\n", ":2: id must be empty or a non-negative integer"},
        BadCsv{"frame,u,v,id\nf,1,2,48\n", ":2: id 48 is out of range for a 6x8 target"},
        BadCsv{"frame,u,v,id\nf,1,2,5\ng,1,2,5\nf,3,4,5\n",
               ":4: id 5 appears twice in frame 'f'"}));

// ------------------------------------------------------------- angles CSV

TEST(AnglesCsv, RoundTripsAndLeavesAngleEmptyUnlessOk) {
  TempDir dir;
  vision::AngleResult ok;
  ok.status = vision::AngleStatus::kOk;
  ok.theta_rad = 3 * M_PI / 2;  // 270 deg -> -90
  ok.sigma_rad = 1e-4;
  ok.points = 40;
  ok.rms_px = 0.2;
  vision::AngleResult bad = ok;
  bad.status = vision::AngleStatus::kAmbiguous;
  std::vector<AngleRow> rows = {angleRowFromResult("a", ok), angleRowFromResult("b", bad)};
  AngleRow none;
  none.frame = "c";
  none.status = "no_target";
  rows.push_back(none);
  ASSERT_TRUE(writeAnglesCsv(dir / "angles.csv", rows).ok());
  const std::string text = slurp(dir / "angles.csv");
  EXPECT_EQ(test::lines(text)[0], "frame,angle_deg,sigma_deg,status,points,rms_px");
  EXPECT_EQ(test::lines(text)[2], "b,,,ambiguous,40,0.2000");
  EXPECT_EQ(test::lines(text)[3], "c,,,no_target,0,");
  auto r = readAnglesCsv(dir / "angles.csv");
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->size(), 3u);
  EXPECT_NEAR(*r->at(0).angle_deg, -90.0, 1e-6);
  EXPECT_NEAR(*r->at(0).sigma_deg, 1e-4 * 180 / M_PI, 1e-6);
  EXPECT_FALSE(r->at(1).angle_deg.has_value());
  EXPECT_EQ(r->at(2).status, "no_target");
}

TEST(AnglesCsv, WrapsToHalfOpenInterval) {
  EXPECT_EQ(wrapDeg(-180.0), 180.0);
  EXPECT_EQ(wrapDeg(180.0), 180.0);
  EXPECT_EQ(wrapDeg(540.0), 180.0);
  EXPECT_NEAR(wrapDeg(-190.0), 170.0, 1e-12);
  EXPECT_NEAR(wrapDeg(359.0), -1.0, 1e-12);
}

class AnglesCsvErrors : public ::testing::TestWithParam<BadCsv> {};

TEST_P(AnglesCsvErrors, NameFileLineAndProblem) {
  TempDir dir;
  const std::string path = dir / "a.csv";
  spit(path, GetParam().text);
  auto r = readAnglesCsv(path);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(contains(r.error(), path + GetParam().expect)) << r.error();
}

INSTANTIATE_TEST_SUITE_P(
    All, AnglesCsvErrors,
    ::testing::Values(BadCsv{"frame,angle,sigma_deg,status,points\n", ":1: column 2 is 'angle'"},
                      BadCsv{"frame,angle_deg,sigma_deg,status,points\nf,,,ok,3\n",
                             ":2: status ok but no angle_deg"},
                      BadCsv{"frame,angle_deg,sigma_deg,status,points\nf,1,0.1,residual,3\n",
                             ":2: angle_deg given but status"},
                      BadCsv{"frame,angle_deg,sigma_deg,status,points\nf,-180,0.1,ok,3\n",
                             ":2: angle_deg -180 is outside"},
                      BadCsv{"frame,angle_deg,sigma_deg,status,points\nf,x,0.1,ok,3\n",
                             ":2: angle_deg is not a number"},
                      BadCsv{"frame,angle_deg,sigma_deg,status,points\nf,1,0.1,ok,many\n",
                             ":2: points is not"}));

TEST(TruthCsv, ReadsOptionalOccludedColumn) {
  TempDir dir;
  spit(dir / "t.csv", "frame,angle_deg\na,1.5\n");
  auto r = readTruthCsv(dir / "t.csv");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_FALSE(r->at(0).occluded.has_value());
  spit(dir / "u.csv", "frame,angle_deg,occluded\na,1.5,2\n");
  auto u = readTruthCsv(dir / "u.csv");
  ASSERT_FALSE(u.ok());
  EXPECT_CONTAINS(u.error(), dir / "u.csv:2: occluded must be 0 or 1");
}

// ----------------------------------------------------------------- scenes

TEST(Scenes, EveryPlacementKeepsTheBoardInViewOverItsCalibrationRange) {
  for (const auto& name : placementNames()) {
    for (const char* dist : {"none", "strong"}) {
      auto s = makeScene(name, nominalTarget(), dist);
      ASSERT_TRUE(s.ok()) << s.error();
      vision::AxisModel again = s->axis;
      EXPECT_FALSE(vision::canonicalizeAxisDirection(&again)) << name << " is not canonical";
      for (int k = 0; k <= 20; ++k) {
        const double deg = s->calib_min_deg + k * (s->calib_max_deg - s->calib_min_deg) / 20;
        const Eigen::Isometry3d T = s->axis.camFromTarget(deg * M_PI / 180);
        for (int id = 0; id < s->target.numPoints(); ++id) {
          const Eigen::Vector3d X = T * s->target.point(id);
          ASSERT_GT(X.z(), 0) << name << " at " << deg << " deg";
          const Eigen::Vector2d uv = vision::project(s->camera, X);
          EXPECT_GT(uv.x(), 10) << name << " " << dist << " at " << deg << " deg, id " << id;
          EXPECT_LT(uv.x(), 630) << name << " " << dist << " at " << deg << " deg, id " << id;
          EXPECT_GT(uv.y(), 10) << name << " " << dist << " at " << deg << " deg, id " << id;
          EXPECT_LT(uv.y(), 470) << name << " " << dist << " at " << deg << " deg, id " << id;
        }
      }
    }
  }
}

TEST(Scenes, DongPlacementUsesThePapersCamera) {
  auto s = makeScene("dong", nominalTarget());
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->camera.fx, 800);
  EXPECT_EQ(s->camera.fy, 800);
  EXPECT_EQ(s->camera.cx, 322);
  EXPECT_EQ(s->camera.cy, 243);
  EXPECT_EQ(s->camera.width, 640);
  EXPECT_EQ(s->axis.t_mm, 200);
  EXPECT_EQ(s->calib_min_deg, 0);  // Dong's (0, 90), counter-clockwise seen from the camera
  EXPECT_EQ(s->calib_max_deg, 90);
}

TEST(Scenes, ScaleWithImageAndBoard) {
  vision::Target big = nominalTarget();
  big.square_mm = 60;
  auto s = makeScene("oblique", big, "none", 1280, 960);
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(s->camera.fx, 1600);
  const Eigen::Vector2d uv = vision::project(s->camera, s->axis.camFromTarget(0) * big.point(0));
  auto n = makeScene("oblique", nominalTarget());
  const Eigen::Vector2d uv0 =
      vision::project(n->camera, n->axis.camFromTarget(0) * nominalTarget().point(0));
  EXPECT_NEAR(uv.x(), 2 * uv0.x(), 1e-6);
  EXPECT_NEAR(uv.y(), 2 * uv0.y(), 1e-6);
}

TEST(Scenes, UnknownNamesAreErrors) {
  EXPECT_CONTAINS(makeScene("sideways", nominalTarget()).error(), "unknown placement 'sideways'");
  EXPECT_CONTAINS(makeScene("dong", nominalTarget(), "fisheye").error(),
                  "unknown distortion 'fisheye'");
}

// ----------------------------------------------------------------- report

TEST(Report, WrapsErrorsAndCountsOkButWrong) {
  std::vector<TruthRow> truth = {
      {"a", 179.9, false}, {"b", 10, false}, {"c", 20, true}, {"d", 30, true}};
  std::vector<AngleRow> angles(3);
  angles[0].frame = "a";
  angles[0].angle_deg = -179.9;  // 0.2 deg off across the wrap
  angles[1].frame = "b";
  angles[1].angle_deg = 11;  // 1 deg off: ok but wrong
  angles[2].frame = "c";
  angles[2].status = "ambiguous";
  const auto rep = compareToTruth(truth, angles, 0.5);
  ASSERT_EQ(rep.rows.size(), 3u);
  const AccuracyRow& un = rep.rows[0];
  EXPECT_EQ(un.frames, 2);
  EXPECT_EQ(un.answered, 2);
  EXPECT_NEAR(un.max_abs_error_deg, 1.0, 1e-9);
  EXPECT_NEAR(un.rms_error_deg, std::sqrt((0.04 + 1.0) / 2), 1e-9);
  EXPECT_EQ(un.ok_but_wrong, 1);
  const AccuracyRow& occ = rep.rows[1];
  EXPECT_EQ(occ.answered, 0);
  EXPECT_EQ(occ.not_answered.at("ambiguous"), 1);
  EXPECT_EQ(occ.not_answered.at("missing"), 1);
  EXPECT_CONTAINS(formatAccuracyTable(rep), "ok_but_wrong");
}

}  // namespace
}  // namespace gonio::cli
