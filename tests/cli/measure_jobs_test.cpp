// `gonio measure --jobs N`: the frames of a folder are decoded and measured on
// N threads, and nothing a user sees depends on N: ANGLES.csv byte for byte,
// stdout, and stderr (progress lines in frame order, the moved-camera warning
// naming the same frames, the same error for the first bad file).

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "cli_util.h"
#include "gonio/io/csv_files.h"

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary
namespace {

namespace fs = std::filesystem;
using test::RunResult;
using test::TempDir;

// Frame `name` of folder `dir` moved 2 px to the right (as if the camera had
// moved since calibration): the calibration no longer fits it.
void shiftRight(const std::string& dir, const std::string& name) {
  const std::string path = dir + "/" + name + ".png";
  const cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty()) << path;
  cv::Mat moved(img.size(), img.type(), cv::Scalar(img.at<uchar>(0, 0)));
  img(cv::Rect(0, 0, img.cols - 2, img.rows)).copyTo(moved(cv::Rect(2, 0, img.cols - 2, img.rows)));
  ASSERT_TRUE(cv::imwrite(path, moved));
}

struct Measured {
  RunResult r;
  std::string csv;  // ANGLES.csv's bytes ("" when none was written)
};

Measured measure(const TempDir& d, const std::string& images, const std::string& jobs) {
  const std::string out = "angles_j" + jobs + ".csv";
  Measured run{test::runGonio(d, {"measure", "--calibration", "sim/truth_axis.yaml", "--images",
                                  images, "--out", out, "--jobs", jobs}),
               {}};
  if (fs::exists(d / out)) run.csv = test::slurp(d / out);
  return run;
}

// The "measure: i/n item" progress lines' counters, in the order printed.
std::vector<int> progressCounters(const std::string& err) {
  std::vector<int> out;
  for (const auto& l : test::lines(err)) {
    int i = 0, n = 0;
    if (std::sscanf(l.c_str(), "measure: %d/%d", &i, &n) == 2) out.push_back(i);
  }
  return out;
}

class MeasureJobs : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_RUN_OK(
        test::runGonio(d, {"simulate", "--out", "sim", "--frames", "16", "--calibration-frames",
                           "3", "--occluded-fraction", "0.25", "--seed", "11", "--quiet"}));
  }
  TempDir d;
};

TEST_F(MeasureJobs, AnglesAndWarningsAreTheSameForAnyNumberOfThreads) {
  // Bad frames among good ones: two without a board, seven the calibration
  // does not fit (t003 alone, then t010-t015: goniod's alarm rises at t014,
  // the fifth in a row).
  const std::string dir = d / "sim/test";
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  ASSERT_TRUE(cv::imwrite(dir + "/t005.png", blank));
  ASSERT_TRUE(cv::imwrite(dir + "/t009b.png", blank));
  for (const char* f : {"t003", "t010", "t011", "t012", "t013", "t014", "t015"}) shiftRight(dir, f);

  const Measured one = measure(d, "sim/test", "1");
  ASSERT_RUN_OK(one.r);
  auto rows = readAnglesCsv(d / "angles_j1.csv");
  ASSERT_TRUE(rows.ok()) << rows.error();
  ASSERT_EQ(rows->size(), 17u);
  int ok = 0;
  for (const auto& r : rows.value()) {
    ok += r.status == "ok";
    if (r.frame == "t005" || r.frame == "t009b") {
      EXPECT_EQ(r.status, "no_target") << r.frame;
    } else if (r.frame == "t003" || r.frame >= "t010") {
      EXPECT_TRUE(r.status == "calibration_mismatch" || r.status == "residual")
          << r.frame << ": " << r.status;
    }
  }
  EXPECT_EQ(ok, 8);  // the 8 untouched frames
  EXPECT_CONTAINS(one.r.err, "gonio: warning: the calibration no longer fits the images: 7 of 17");
  EXPECT_CONTAINS(one.r.err, "first: t003; goniod's alarm from t014");
  std::vector<int> in_order(17);
  for (int i = 0; i < 17; ++i) in_order[i] = i + 1;
  EXPECT_EQ(progressCounters(one.r.err), in_order) << one.r.err;

  for (const char* jobs : {"2", "3", "32"}) {
    const Measured many = measure(d, "sim/test", jobs);
    ASSERT_RUN_OK(many.r);
    EXPECT_EQ(many.csv, one.csv) << "--jobs " << jobs;
    EXPECT_EQ(many.r.err, one.r.err) << "--jobs " << jobs;
    // stdout names the output file, which differs by name only.
    EXPECT_EQ(many.r.out.substr(many.r.out.find(':')), one.r.out.substr(one.r.out.find(':')));
  }
}

TEST_F(MeasureJobs, TheFirstUnreadableFrameInNameOrderIsTheError) {
  const std::string dir = d / "sim/test";
  test::spit(dir + "/t004.png", "not a PNG");
  test::spit(dir + "/t011.png", "not a PNG either");
  const Measured one = measure(d, "sim/test", "1");
  EXPECT_EQ(one.r.code, 1) << test::describe(one.r);
  ASSERT_EQ(one.r.errorLines().size(), 1u) << test::describe(one.r);
  EXPECT_CONTAINS(one.r.errorLines()[0], "sim/test/t004.png: cannot decode image");
  EXPECT_TRUE(one.csv.empty());
  for (const char* jobs : {"2", "3"}) {
    const Measured many = measure(d, "sim/test", jobs);
    EXPECT_EQ(many.r.code, 1) << test::describe(many.r);
    EXPECT_EQ(many.r.err, one.r.err) << "--jobs " << jobs;
    EXPECT_TRUE(many.csv.empty()) << "--jobs " << jobs;
  }
}

TEST_F(MeasureJobs, JobsBelowOneIsAUsageError) {
  for (const char* jobs : {"0", "-2"}) {
    const Measured r = measure(d, "sim/test", jobs);
    EXPECT_EQ(r.r.code, 2) << test::describe(r.r);
    ASSERT_EQ(r.r.errorLines().size(), 1u) << test::describe(r.r);
    EXPECT_CONTAINS(r.r.errorLines()[0], "--jobs: must be in 1..1024");
    EXPECT_TRUE(r.csv.empty());
  }
}

}  // namespace
}  // namespace gonio::cli
