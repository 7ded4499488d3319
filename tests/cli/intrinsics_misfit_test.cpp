// `gonio calibrate axis --intrinsics` warns when the given intrinsics fit the
// axis views clearly worse than the same intrinsics refined on them: off
// where the board turns, they would put a scale error on every angle (the
// side view of issue 6). The true intrinsics give no such warning.
#pragma GCC diagnostic ignored "-Wrestrict"  // GCC bug 105329, as in contract_test.cpp

#include <gtest/gtest.h>

#include <regex>

#include "cli_util.h"

namespace gonio::app {
namespace {

using test::TempDir;

// `src` with the first distortion coefficient (k1) changed by `dk1`.
void writeWrongK1(const std::string& src, const std::string& dst, double dk1) {
  const std::string text = test::slurp(src);
  const std::regex k1(R"((distortion_coefficients:[\s\S]*?data:\s*\[\s*)([^,]+),)");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(text, m, k1)) << src;
  const double v = std::stod(m[2].str()) + dk1;
  test::spit(dst, m.prefix().str() + m[1].str() + std::to_string(v) + "," + m.suffix().str());
}

TEST(IntrinsicsMisfit, GivenIntrinsicsOffWhereTheBoardTurnsAreWarnedAbout) {
  TempDir d;
  ASSERT_RUN_OK(test::runGonio(d, {"simulate", "--out", "sim", "--points-only", "--placement",
                                   "edge-on", "--distortion", "mild", "--point-noise", "0.02",
                                   "--calibration-frames", "12", "--seed", "5"}));
  const auto good = test::runGonio(d, {"calibrate", "axis", "--target", "sim/target.yaml",
                                       "--intrinsics", "sim/truth_axis.yaml", "--points",
                                       "sim/calib_points.csv", "--out", "good.yaml"});
  ASSERT_RUN_OK(good);
  EXPECT_EQ(good.err.find("the given intrinsics fit these views"), std::string::npos) << good.err;

  writeWrongK1(d / "sim/truth_axis.yaml", d / "wrong.yaml", 0.03);
  const auto bad = test::runGonio(d, {"calibrate", "axis", "--target", "sim/target.yaml",
                                      "--intrinsics", "wrong.yaml", "--points",
                                      "sim/calib_points.csv", "--out", "bad.yaml"});
  ASSERT_RUN_OK(bad);
  EXPECT_CONTAINS(bad.err, "the given intrinsics fit these views at");
  EXPECT_CONTAINS(bad.err, "--refine-intrinsics");
  EXPECT_CONTAINS(test::slurp(d / "bad.yaml"), "the given intrinsics fit these views at");
}

}  // namespace
}  // namespace gonio::app
