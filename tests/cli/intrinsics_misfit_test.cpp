// `gonio calibrate axis --intrinsics` warns when the given intrinsics fit the
// axis views clearly worse than the same intrinsics refined on them: off
// where the board turns, they would put a scale error on every angle (the
// side view of issue 6). The true intrinsics give no such warning.

#include <gtest/gtest.h>

#include "cli_util.h"

namespace gonio::cli {

namespace {

using test::TempDir;

TEST(IntrinsicsMisfit, GivenIntrinsicsOffWhereTheBoardTurnsAreWarnedAbout) {
  TempDir d;
  ASSERT_RUN_OK(test::runGonio(
      d, {"simulate", "--out", "sim", "--points-only", "--placement", "edge-on", "--distortion",
          "mild", "--point-noise", "0.02", "--calibration-frames", "12", "--seed", "5"}));
  const auto good = test::runGonio(
      d, {"calibrate", "axis", "--target", "sim/target.yaml", "--intrinsics", "sim/truth_axis.yaml",
          "--points", "sim/calib_points.csv", "--out", "good.yaml"});
  ASSERT_RUN_OK(good);
  EXPECT_EQ(good.err.find("the given intrinsics fit these views"), std::string::npos) << good.err;

  // k1, the first distortion coefficient, off by 0.03.
  const std::string wrong = test::withMatrixElementShifted(test::slurp(d / "sim/truth_axis.yaml"),
                                                           "distortion_coefficients", 0, 0.03);
  ASSERT_FALSE(wrong.empty());
  test::spit(d / "wrong.yaml", wrong);
  const auto bad =
      test::runGonio(d, {"calibrate", "axis", "--target", "sim/target.yaml", "--intrinsics",
                         "wrong.yaml", "--points", "sim/calib_points.csv", "--out", "bad.yaml"});
  ASSERT_RUN_OK(bad);
  EXPECT_CONTAINS(bad.err, "the given intrinsics fit these views at");
  EXPECT_CONTAINS(bad.err, "--refine-intrinsics");
  EXPECT_CONTAINS(test::slurp(d / "bad.yaml"), "the given intrinsics fit these views at");
}

}  // namespace
}  // namespace gonio::cli
