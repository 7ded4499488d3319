// FrameMeasurer: one frame-to-answer path, one gate. Every status is reached
// through it, by detection and by tracking, on rendered images or points.
#include "gonio/vision/frame_measurer.h"

#include <gtest/gtest.h>

#include <random>

#include "gonio/base/units.h"
#include "gonio/vision/render.h"
#include "synthetic.h"

using namespace gonio::vision;
using gonio::test::projectAll;

namespace {

using gonio::base::kDeg;

cv::Mat render(const AxisCalibration& c, double deg, int seed = 1,
               const CameraIntrinsics* camera = nullptr) {
  RenderOptions ro;
  ro.blur_sigma_px = 0.8;
  ro.noise_sigma_grey = 1.5;
  ro.seed = seed;
  return renderTarget(camera ? *camera : c.camera, c.target, c.axis.camFromTarget(deg * kDeg), ro)
      .image;
}

std::vector<Eigen::Vector2d> noisyPoints(const AxisCalibration& c, double deg, double sigma,
                                         std::mt19937_64& rng) {
  std::vector<Eigen::Vector2d> uv;
  projectAll(c, deg * kDeg, &uv);
  std::normal_distribution<double> n(0, sigma);
  for (auto& p : uv) p += Eigen::Vector2d(n(rng), n(rng));
  std::shuffle(uv.begin(), uv.end(), rng);
  return uv;
}

FrameMeasurerOptions detectionOnly() {
  FrameMeasurerOptions o;
  o.tracking = false;
  return o;
}

}  // namespace

TEST(FrameMeasurer, OkByDetectionThenByTracking) {
  const auto s = gonio::test::obliqueScene();
  FrameMeasurer fm(s.truth);
  const auto first = fm.measure(render(s.truth, 12));
  ASSERT_TRUE(first.result.ok()) << angleStatusName(first.result.status);
  EXPECT_FALSE(first.tracked);
  EXPECT_NEAR(first.result.theta_rad / kDeg, 12, 0.02);
  const auto second = fm.measure(render(s.truth, 12.5, 2));
  ASSERT_TRUE(second.result.ok()) << angleStatusName(second.result.status);
  EXPECT_TRUE(second.tracked);
  EXPECT_NEAR(second.result.theta_rad / kDeg, 12.5, 0.02);
}

TEST(FrameMeasurer, BlankFrameIsNoTarget) {
  const auto s = gonio::test::obliqueScene();
  FrameMeasurer fm(s.truth);
  const cv::Mat blank(s.truth.camera.height, s.truth.camera.width, CV_8UC1, cv::Scalar(110));
  EXPECT_EQ(fm.measure(blank).result.status, AngleStatus::kNoTarget);
  EXPECT_EQ(fm.measurePoints({}).status, AngleStatus::kNoTarget);
}

TEST(FrameMeasurer, AFewCornersAreTooFewPoints) {
  const auto s = gonio::test::dongScene();
  const FrameMeasurer fm(s.truth, detectionOnly());
  std::vector<Eigen::Vector2d> uv;
  projectAll(s.truth, 30 * kDeg, &uv);
  uv.resize(4);
  EXPECT_EQ(fm.measurePoints(uv).status, AngleStatus::kTooFewPoints);
}

TEST(FrameMeasurer, AFitTheNoiseExplainsButLooserThanTheLimitIsResidual) {
  // A calibration that saw 1 px corners, a 0.5 px residual limit: frames at
  // that noise fit the calibration (no misfit) but are refused as residual.
  auto s = gonio::test::inPlaneScene();
  s.truth.rms_px = std::sqrt(2.0) * 1.0;
  AngleEstimatorOptions eo;
  eo.max_rms_px = 0.5;
  eo.outlier_px = 6;  // keep the noisy points in the fit
  const FrameMeasurer fm(s.truth, {eo, {}, false});
  std::mt19937_64 rng(3);
  for (int k = 0; k < 10; ++k) {
    const AngleResult r = fm.measurePoints(noisyPoints(s.truth, 20 + 10 * k, 1.0, rng));
    EXPECT_EQ(r.status, AngleStatus::kResidual) << k << ": " << angleStatusName(r.status);
  }
}

TEST(FrameMeasurer, SigmaAboveTheLimitIsUncertain) {
  const auto s = gonio::test::obliqueScene();
  AngleEstimatorOptions eo;
  eo.max_sigma_deg = 1e-6;
  FrameMeasurer fm(s.truth, {eo, {}, true});
  EXPECT_EQ(fm.measure(render(s.truth, 5)).result.status, AngleStatus::kUncertain);
}

TEST(FrameMeasurer, ObliqueViewIsIneligible) {
  const auto s = gonio::test::obliqueScene();
  AngleEstimatorOptions eo;
  eo.eligibility_ratio = 1.5;
  FrameMeasurer fm(s.truth, {eo, {}, true});
  EXPECT_EQ(fm.measure(render(s.truth, 50)).result.status, AngleStatus::kIneligible);
}

TEST(FrameMeasurer, UnexplainedCornersInsideTheBoardAreInconsistent) {
  // The board's corners plus the centres of its squares (a finer pattern on
  // the same plane): a fifth of the points inside the predicted board stay
  // unmatched whatever the angle, so no answer is consistent.
  const auto s = gonio::test::dongScene();
  const FrameMeasurer fm(s.truth, detectionOnly());
  const Target& t = s.truth.target;
  const Eigen::Isometry3d T = s.truth.axis.camFromTarget(40 * kDeg);
  std::vector<Eigen::Vector2d> uv;
  projectAll(s.truth, 40 * kDeg, &uv);
  for (int r = 0; r + 1 < t.rows; ++r)
    for (int c = 0; c + 1 < t.cols; ++c)
      uv.push_back(project(s.truth.camera, T * Eigen::Vector3d((c + 0.5) * t.square_mm,
                                                               (r + 0.5) * t.square_mm, 0)));
  EXPECT_EQ(fm.measurePoints(uv).status, AngleStatus::kInconsistent);
}

TEST(FrameMeasurer, SymmetricBoardOnTheAxisIsAmbiguous) {
  // Board in the plane of rotation with its centre on the axis: the image at
  // theta and theta + 180 deg is the same point set.
  auto s = gonio::test::inPlaneScene();
  s.truth.target = {Target::Type::kCheckerboard, 8, 6, 20.0};
  s.truth.rms_px = 0.1;
  const double ang = std::atan2(50.0, -70.0);
  s.truth.axis.t_mm = std::hypot(70.0, 50.0);
  s.truth.axis.rvec_world_from_target =
      rvecFromRotation(Rz(-ang) * Eigen::Matrix3d(Eigen::Vector3d(1, -1, -1).asDiagonal()));
  s.truth.axis.rvec_cam_from_world =
      rvecFromRotation(rotationFromRvec(s.truth.axis.rvec_cam_from_world) * Rz(ang));
  ASSERT_LT(s.truth.axis.targetPointInWorld({70, 50, 0}).head<2>().norm(), 1e-9);
  const FrameMeasurer fm(s.truth, detectionOnly());
  std::mt19937_64 rng(7);
  EXPECT_EQ(fm.measurePoints(noisyPoints(s.truth, 33, 0.05, rng)).status, AngleStatus::kAmbiguous);
}

TEST(FrameMeasurer, ALabelingShiftedByAColumnIsNeverOk) {
  // Tracking with every id one column off (a lock that slipped by a square):
  // the refinement settles one square's angle away, and the gate must not
  // call that ok.
  const auto s = gonio::test::inPlaneScene();
  const AngleEstimator est(s.truth);
  const int cols = s.truth.target.cols;
  for (double deg : {-60.0, 0.0, 45.0, 135.0}) {
    std::vector<Eigen::Vector2d> all, uv;
    projectAll(s.truth, deg * kDeg, &all);
    std::vector<int> ids;
    for (int id = 0; id < static_cast<int>(all.size()); ++id)
      if (id % cols + 1 < cols) uv.push_back(all[id]), ids.push_back(id + 1);
    const AngleResult r = est.estimateLabeled(uv, ids, deg * kDeg);
    EXPECT_FALSE(r.ok()) << deg << ": " << r.theta_rad / kDeg << " deg, rms " << r.rms_px;
    // And the true labeling is ok.
    for (int& id : ids) --id;
    EXPECT_TRUE(est.estimateLabeled(uv, ids, deg * kDeg).ok()) << deg;
  }
}

TEST(FrameMeasurer, MovedCameraIsCalibrationMismatchByDetectionAndTracking) {
  const auto s = gonio::test::obliqueScene();
  for (const double shift_px : {1.0, 2.0}) {
    CameraIntrinsics moved = s.truth.camera;
    moved.cx += shift_px;  // the image moved by shift_px: the camera turned a little
    FrameMeasurer detect(s.truth, detectionOnly());
    FrameMeasurer track(s.truth);
    ASSERT_TRUE(track.measure(render(s.truth, 0)).result.ok());
    int mismatch_detect = 0, mismatch_track = 0;
    for (int k = 1; k <= 6; ++k) {
      const cv::Mat img = render(s.truth, 3 * k, k + 1, &moved);
      mismatch_detect += detect.measure(img).result.status == AngleStatus::kCalibrationMismatch;
      const auto out = track.measure(img, 3 * k * kDeg);
      EXPECT_FALSE(out.result.ok()) << shift_px << " px, frame " << k;
      mismatch_track += out.result.status == AngleStatus::kCalibrationMismatch;
    }
    EXPECT_EQ(mismatch_detect, 6) << shift_px << " px";
    EXPECT_EQ(mismatch_track, 6) << shift_px << " px";
  }
}

TEST(FrameMeasurer, CameraMovedTooFarForAnyAngleIsStillCalibrationMismatch) {
  // 5 px: every corner fits no angle within outlier_px (3 px), so Algorithm 1
  // finds too few points; the moved-camera probe finds the board in an image
  // that moved.
  const auto s = gonio::test::obliqueScene();
  CameraIntrinsics moved = s.truth.camera;
  moved.cx += 5;
  FrameMeasurer fm(s.truth, detectionOnly());
  for (int k = 0; k < 4; ++k) {
    const AngleResult r = fm.measure(render(s.truth, -10 + 7 * k, k + 1, &moved)).result;
    EXPECT_EQ(r.status, AngleStatus::kCalibrationMismatch)
        << k << ": " << angleStatusName(r.status);
    EXPECT_GE(r.points, 24);
  }
}

TEST(FrameMeasurer, ClutterIsNeverACalibrationMismatch) {
  // Random corners (no board in view) must not raise the moved-camera alarm.
  const auto s = gonio::test::inPlaneScene();
  const FrameMeasurer fm(s.truth, detectionOnly());
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> U(0, 1);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<Eigen::Vector2d> uv;
    for (int k = 0; k < 20 + trial % 80; ++k) uv.emplace_back(U(rng) * 640, U(rng) * 480);
    const AngleResult r = fm.measurePoints(uv);
    EXPECT_NE(r.status, AngleStatus::kCalibrationMismatch) << trial;
    EXPECT_FALSE(r.ok()) << trial;
  }
}

TEST(FrameMeasurer, UnmovedCameraPassesTheFitTestAtTheCalibrationsNoise) {
  // Points at the noise the calibration saw: the moved-camera test's false
  // alarms stay rare (mismatch_p = 1e-6 per frame).
  auto s = gonio::test::dongScene();
  const double sigma = 0.3;
  s.truth.rms_px = std::sqrt(2.0) * sigma;
  const FrameMeasurer fm(s.truth, detectionOnly());
  std::mt19937_64 rng(11);
  int mismatch = 0;
  for (int k = 0; k < 300; ++k)
    mismatch += fm.measurePoints(noisyPoints(s.truth, 5 + 0.25 * k, sigma, rng)).status ==
                AngleStatus::kCalibrationMismatch;
  EXPECT_EQ(mismatch, 0);
}

TEST(MismatchAlarm, RaisedAfterNConsecutiveMisfitsClearedAfterNFits) {
  MismatchAlarm a(3);
  EXPECT_FALSE(a.update(AngleStatus::kCalibrationMismatch));
  EXPECT_FALSE(a.update(AngleStatus::kResidual));
  EXPECT_FALSE(a.update(AngleStatus::kOk));  // the run is broken
  EXPECT_FALSE(a.update(AngleStatus::kCalibrationMismatch));
  EXPECT_FALSE(a.update(AngleStatus::kNoTarget));  // neither: the run goes on
  EXPECT_FALSE(a.update(AngleStatus::kCalibrationMismatch));
  EXPECT_TRUE(a.update(AngleStatus::kCalibrationMismatch));
  EXPECT_TRUE(a.update(AngleStatus::kOk));
  EXPECT_TRUE(a.update(AngleStatus::kOk));
  EXPECT_FALSE(a.update(AngleStatus::kOk));
  EXPECT_FALSE(a.update(AngleStatus::kCalibrationMismatch));  // one misfit does not re-raise it
  a.update(AngleStatus::kCalibrationMismatch);
  EXPECT_TRUE(a.update(AngleStatus::kCalibrationMismatch));
  a.reset();
  EXPECT_FALSE(a.raised());
}
