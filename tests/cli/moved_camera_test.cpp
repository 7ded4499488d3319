// `gonio measure` with a camera that moved after calibration: the images of a
// simulated scene measured with the scene's own calibration whose principal
// point is off by 2 px (the image has moved by 2 px since). Every frame is
// calibration_mismatch, none ok, and one warning line says the calibration no
// longer fits. The same images with the true calibration: all ok, no warning.

#include <gtest/gtest.h>

#include "cli_util.h"
#include "gonio/io/csv_files.h"

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary
namespace {

using test::TempDir;

TEST(MovedCamera, EveryFrameIsCalibrationMismatchWithOneWarning) {
  TempDir d;
  ASSERT_RUN_OK(test::runGonio(d, {"simulate", "--out", "sim", "--placement", "oblique", "--frames",
                                   "8", "--calibration-frames", "3", "--seed", "3", "--quiet"}));
  // cx is element 2 of the camera matrix.
  const std::string moved_text = test::withMatrixElementShifted(
      test::slurp(d / "sim/truth_axis.yaml"), "camera_matrix", 2, 2.0);
  ASSERT_FALSE(moved_text.empty());
  test::spit(d / "moved.yaml", moved_text);
  const auto moved = test::runGonio(d, {"measure", "--calibration", "moved.yaml", "--images",
                                        "sim/test", "--out", "moved.csv", "--quiet"});
  ASSERT_RUN_OK(moved);
  auto rows = readAnglesCsv(d / "moved.csv");
  ASSERT_TRUE(rows.ok()) << rows.error();
  ASSERT_EQ(rows->size(), 8u);
  for (const auto& r : rows.value()) {
    EXPECT_EQ(r.status, "calibration_mismatch") << r.frame;
    EXPECT_FALSE(r.angle_deg.has_value()) << r.frame;
  }
  EXPECT_CONTAINS(moved.err, "gonio: warning: the calibration no longer fits the images: 8 of 8");
  EXPECT_CONTAINS(moved.err, "goniod's alarm from t004");  // the 5th consecutive misfit

  const auto truth = test::runGonio(d, {"measure", "--calibration", "sim/truth_axis.yaml",
                                        "--images", "sim/test", "--out", "truth.csv", "--quiet"});
  ASSERT_RUN_OK(truth);
  EXPECT_EQ(truth.err.find("warning"), std::string::npos) << truth.err;
  rows = readAnglesCsv(d / "truth.csv");
  ASSERT_TRUE(rows.ok()) << rows.error();
  for (const auto& r : rows.value()) EXPECT_EQ(r.status, "ok") << r.frame;
}

}  // namespace
}  // namespace gonio::cli
