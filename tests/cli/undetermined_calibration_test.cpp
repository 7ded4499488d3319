// A calibration whose views leave a parameter undetermined carries an infinite
// variance (the covariance helper never reports 0 there): the axis file writes
// it as .Inf and reads it back, and every angle measured with it is
// `uncertain` (infinite sigma), never ok. NaN or an infinite covariance off the
// diagonal is still refused.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "cli_util.h"
#include "gonio/cli/scenes.h"
#include "gonio/io/calibration_file.h"
#include "gonio/vision/angle_estimator.h"

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary
namespace {

using test::slurp;
using test::TempDir;

constexpr double kInf = std::numeric_limits<double>::infinity();

CalibrationFile sceneFile() {
  auto s = makeScene("dong", nominalTarget());
  EXPECT_TRUE(s.ok()) << s.error();
  CalibrationFile f;
  f.camera = s->camera;
  f.target = s->target;
  f.has_target = true;
  f.axis = s->axis;
  f.has_axis = true;
  f.provenance.source = "test";
  f.provenance.rms_px = 0.02;
  f.provenance.frames = {"c0", "c1"};
  f.frame_angles_deg = {0, 30};
  f.frame_angle_stddev_deg = {0, kInf};
  for (int i = 0; i < 19; ++i) f.covariance(i, i) = 1e-8;
  f.covariance(0, 0) = kInf;  // fx undetermined
  f.provenance.intrinsics_stddev[0] = kInf;
  return f;
}

TEST(UndeterminedCalibration, InfiniteVarianceRoundTripsThroughTheFile) {
  TempDir dir;
  ASSERT_TRUE(writeCalibrationFile(dir / "axis.yaml", sceneFile()).ok());
  EXPECT_NE(slurp(dir / "axis.yaml").find(".Inf"), std::string::npos);
  auto r = readAxisCalibrationFile(dir / "axis.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_TRUE(std::isinf(r->covariance(0, 0)));
  EXPECT_EQ(r->covariance(1, 1), 1e-8);
  EXPECT_TRUE(std::isinf(r->provenance.intrinsics_stddev[0]));
  ASSERT_EQ(r->frame_angle_stddev_deg.size(), 2u);
  EXPECT_TRUE(std::isinf(r->frame_angle_stddev_deg[1]));
}

TEST(UndeterminedCalibration, EveryAngleIsUncertainNeverOk) {
  TempDir dir;
  const CalibrationFile f = sceneFile();
  ASSERT_TRUE(writeCalibrationFile(dir / "axis.yaml", f).ok());
  auto r = readAxisCalibrationFile(dir / "axis.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  vision::AngleEstimatorOptions o;
  o.max_sigma_deg = 1e9;
  const vision::AngleEstimator est(r->axisCalibration(), o);
  for (const double deg : {5.0, 30.0, 60.0, 85.0}) {
    const Eigen::Isometry3d T = f.axis.camFromTarget(deg * M_PI / 180);
    std::vector<Eigen::Vector2d> uv;
    for (int i = 0; i < f.target.numPoints(); ++i)
      uv.push_back(vision::project(f.camera, T * f.target.point(i)));
    const vision::AngleResult a = est.estimate(uv);
    EXPECT_EQ(a.status, vision::AngleStatus::kUncertain) << deg << " deg";
    EXPECT_TRUE(std::isinf(a.sigma_rad)) << deg << " deg";
    EXPECT_NEAR(a.theta_rad, deg * M_PI / 180, 1e-6);  // the angle itself is unaffected
  }
}

TEST(UndeterminedCalibration, NanAndInfiniteCovariancesAreRefused) {
  TempDir dir;
  for (const auto& [i, j, v] :
       {std::tuple{2, 3, kInf}, std::tuple{4, 4, std::nan("")}, std::tuple{5, 5, -kInf}}) {
    CalibrationFile f = sceneFile();
    f.covariance(i, j) = v;
    ASSERT_TRUE(writeCalibrationFile(dir / "bad.yaml", f).ok());
    auto r = readAxisCalibrationFile(dir / "bad.yaml");
    ASSERT_FALSE(r.ok()) << i << "," << j;
    EXPECT_NE(r.error().find("covariance"), std::string::npos) << r.error();
  }
}

}  // namespace
}  // namespace gonio::cli
