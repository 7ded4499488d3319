// The stages of `gonio capture` and `gonio cameras` (cli/src/capture.h,
// cli/src/camera_listing.h): the angle and displacement feedback on rendered
// views at known angles, image coverage, and the camera listing with modes.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "camera_listing.h"
#include "capture.h"
#include "cli_util.h"
#include "gonio/base/units.h"
#include "gonio/cli/scenes.h"
#include "gonio/vision/render.h"

namespace gonio::cli {
namespace {

using base::kDeg;

const ScenePreset& dong() {
  static const ScenePreset s = makeScene("dong", nominalTarget()).value();
  return s;
}

cv::Mat renderAt(double angle_deg) {
  vision::RenderOptions ro;
  ro.seed = 7 + static_cast<int>(angle_deg);
  return vision::renderTarget(dong().camera, dong().target,
                              dong().axis.camFromTarget(angle_deg * kDeg), ro)
      .image;
}

BoardView viewAt(double angle_deg) {
  BoardView v = detectBoard(renderAt(angle_deg), dong().target);
  EXPECT_TRUE(v.found) << angle_deg << " deg: " << v.why;
  return v;
}

// The same view with the corners numbered as the grid's symmetry `k` numbers them.
BoardView relabeled(BoardView v, int k) {
  const auto sym = dong().target.symmetries();
  for (int& id : v.ids) id = sym.at(k).map[id];
  return v;
}

TEST(CaptureCoverage, AngleFromTheFirstViewIsTheTurnWithIntrinsics) {
  CaptureCoverage cov(dong().target, 640, 480, dong().camera);
  EXPECT_FALSE(cov.angleFromFirstDeg(viewAt(0)).has_value());  // nothing saved yet
  cov.addSaved(viewAt(0));
  for (double a : {12.0, 25.0, 47.0}) {
    const auto got = cov.angleFromFirstDeg(viewAt(a));
    ASSERT_TRUE(got.has_value()) << a;
    EXPECT_NEAR(*got, a, 0.05) << a;
  }
  EXPECT_FALSE(cov.approximate());
  cov.addSaved(viewAt(25));
  EXPECT_NEAR(cov.angleRangeDeg(), 25, 0.05);
  EXPECT_NEAR(*cov.angleFromLastDeg(viewAt(30)), 5, 0.05);
}

// Without intrinsics the focal length comes from the saved views' homographies.
TEST(CaptureCoverage, WithoutIntrinsicsTheAngleIsClose) {
  CaptureCoverage cov(dong().target, 640, 480, std::nullopt);
  for (double a : {0.0, 10.0, 20.0, 30.0}) cov.addSaved(viewAt(a));
  EXPECT_TRUE(cov.approximate());
  const auto got = cov.angleFromFirstDeg(viewAt(45));
  ASSERT_TRUE(got.has_value());
  EXPECT_NEAR(*got, 45, 1.0);
  EXPECT_NEAR(cov.angleRangeDeg(), 30, 1.0);
}

// A detector may number the corners from the other end: the same view is
// still no turn and no motion.
TEST(CaptureCoverage, RenumberedCornersAreTheSameView) {
  CaptureCoverage cov(dong().target, 640, 480, dong().camera);
  const BoardView v = viewAt(20);
  cov.addSaved(v);
  for (int k = 1; k < static_cast<int>(dong().target.symmetries().size()); ++k) {
    const BoardView r = relabeled(v, k);
    EXPECT_NEAR(*cov.displacementFromLastPx(r), 0, 1e-9) << "symmetry " << k;
    const auto a = cov.angleFromLastDeg(r);
    ASSERT_TRUE(a.has_value()) << "symmetry " << k;
    EXPECT_NEAR(*a, 0, 0.05) << "symmetry " << k;
  }
}

TEST(CaptureCoverage, DisplacementIsTheMeanCornerMotion) {
  CaptureCoverage cov(dong().target, 640, 480, std::nullopt);
  const cv::Mat image = renderAt(20);
  cov.addSaved(detectBoard(image, dong().target));
  cv::Mat shifted;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 7, 0, 1, -3);
  cv::warpAffine(image, shifted, shift, image.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
  const BoardView moved = detectBoard(shifted, dong().target);
  ASSERT_TRUE(moved.found) << moved.why;
  EXPECT_NEAR(*cov.displacementFromLastPx(moved), std::hypot(7.0, 3.0), 0.05);
}

TEST(CaptureCoverage, CoverageGrowsOnlyWithNewPartsOfTheImage) {
  CaptureCoverage cov(dong().target, 640, 480, std::nullopt);
  EXPECT_EQ(cov.coverage(), 0);
  const cv::Mat image = renderAt(20);
  const BoardView v = detectBoard(image, dong().target);
  cov.addSaved(v);
  const double one = cov.coverage();
  EXPECT_GT(one, 0);
  EXPECT_LT(one, 1);
  cov.addSaved(v);
  EXPECT_EQ(cov.coverage(), one);
  cv::Mat shifted;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, -120, 0, 1, 0);
  cv::warpAffine(image, shifted, shift, image.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
  const BoardView left = detectBoard(shifted, dong().target);
  ASSERT_TRUE(left.found) << left.why;
  cov.addSaved(left);
  EXPECT_GT(cov.coverage(), one);
}

TEST(CaptureCoverage, NoBoardSaysHowManyCornersItSaw) {
  const BoardView v = detectBoard(cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)), dong().target);
  EXPECT_FALSE(v.found);
  EXPECT_EQ(v.corners, 0);
  EXPECT_FALSE(v.why.empty());
}

camera::CameraInfo cameraWithModes() {
  camera::CameraInfo c;
  c.backend = "v4l2";
  c.device = "/dev/video3";
  c.model = "Acme \"Cam\" \\ 2";
  c.address = "usb-0000:00:14.0-1";
  c.modes = {{"GREY", 640, 480, 1, 120}, {"YUYV", 320, 240, 30, 30}, {"MJPG", 0, 0, 0, 0}};
  return c;
}

TEST(CameraListing, TextShowsEveryModeOrThatNoneWasReported) {
  BackendListing l{"v4l2", true, true, "", {cameraWithModes()}};
  const std::string t = listingText(l);
  EXPECT_CONTAINS(t, "v4l2: 1 camera(s)\n  /dev/video3\n");
  EXPECT_CONTAINS(t, "    mode    GREY 640x480 1-120 fps\n");
  EXPECT_CONTAINS(t, "    mode    YUYV 320x240 30 fps\n");
  EXPECT_CONTAINS(t, "    mode    MJPG\n");
  EXPECT_EQ(t.find("serial"), std::string::npos);  // not known: not shown
  l.cameras[0].modes.clear();
  EXPECT_CONTAINS(listingText(l), "modes   (not reported)");
  EXPECT_EQ(listingText({"libcamera", false, false, "", {}}), "libcamera: not built\n");
  EXPECT_EQ(listingText({"aravis", true, false, "refused", {}}),
            "aravis: cannot list cameras: refused\n");
}

TEST(CameraListing, JsonIsEscapedAndCarriesTheModes) {
  const std::string j = listingJson({{"v4l2", true, true, "", {cameraWithModes()}}});
  EXPECT_CONTAINS(j, "\"model\": \"Acme \\\"Cam\\\" \\\\ 2\"");
  EXPECT_CONTAINS(j,
                  "{\"pixel_format\": \"GREY\", \"width\": 640, \"height\": 480, \"min_fps\": 1, "
                  "\"max_fps\": 120}");
  EXPECT_EQ(j.front(), '{');
  EXPECT_EQ(j.substr(j.size() - 3), "]}\n");
}

}  // namespace
}  // namespace gonio::cli
