#include "gonio/vision/corner_detect.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "gonio/vision/render.h"

using namespace gonio::vision;

namespace {

CameraIntrinsics camera(bool distorted = true) {
  CameraIntrinsics c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 800;
  c.cx = 320.8;
  c.cy = 238.7;
  if (distorted) c.dist = {-0.28, 0.10, 0.0012, -0.0008, -0.02};
  return c;
}

Target board() { return Target{Target::Type::kCheckerboard, 9, 6, 20.0}; }

// Board centre at distance giving `spacing_px` squares, tilted by tilt_deg about an
// in-plane axis at angle axis_rad, shifted by (dx, dy) mm.
Eigen::Isometry3d pose(double spacing_px, double tilt_deg, double axis_rad, double dx = 0,
                       double dy = 0) {
  const Target t = board();
  const double Z = 800 * t.square_mm / spacing_px;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(tilt_deg * M_PI / 180,
                                  Eigen::Vector3d(std::cos(axis_rad), std::sin(axis_rad), 0)) *
                Eigen::AngleAxisd(0.2 * axis_rad, Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(dx, dy, Z) - T.linear() * Eigen::Vector3d(80, 50, 0);
  return T;
}

RenderOptions blurNoise(double blur, double noise, std::uint64_t seed) {
  RenderOptions o;
  o.blur_sigma_px = blur;
  o.noise_sigma_grey = noise;
  o.seed = seed;
  return o;
}

double nearest(const std::vector<Corner>& c, const Eigen::Vector2d& p) {
  double best = 1e9;
  for (const Corner& k : c) best = std::min(best, (k.uv - p).norm());
  return best;
}

struct Recall {
  int visible = 0, found = 0;
  double ss = 0;
  double fraction() const { return visible ? double(found) / visible : 0; }
  double rms() const { return found ? std::sqrt(ss / found) : 0; }
};

// Visible truth points (optionally only those passing `use`) with a corner within tol_px.
template <typename Pred>
void count(const RenderedFrame& f, const std::vector<Corner>& c, double tol_px, Pred use,
           Recall* r) {
  for (size_t id = 0; id < f.truth_uv.size(); ++id) {
    if (!f.visible[id] || !use(f.truth_uv[id])) continue;
    ++r->visible;
    const double d = nearest(c, f.truth_uv[id]);
    if (d <= tol_px) {
      ++r->found;
      r->ss += d * d;
    }
  }
}

int spurious(const RenderedFrame& f, const std::vector<Corner>& c) {
  int n = 0;
  for (const Corner& k : c) {
    bool near = false;
    for (const auto& t : f.truth_uv) near |= (k.uv - t).norm() < 1.0;
    n += !near;
  }
  return n;
}

std::string dataDir() { return std::string(GONIO_SOURCE_DIR) + "/tests/data/opencv-left/"; }

}  // namespace

// The headline recovery test. Noise 2 grey levels on a 190-level step, smoothed over the
// fit window, gives ~0.02 px per corner (bench/README.md); 0.15 px is > 5 sigma, and
// 0.05 px RMS is the accuracy goal.
TEST(DetectCorners, RecoversVisibleCornersWithDistortionBlurAndNoise) {
  Recall r;
  for (int i = 0; i < 6; ++i) {
    const RenderedFrame f =
        renderTarget(camera(), board(), pose(28, 15 + 7 * i, 1.1 * i), blurNoise(1.0, 2.0, i + 1));
    CornerDetectorOptions o;
    o.min_spacing_px = 10;
    count(
        f, detectCorners(f.image, o), 0.15, [](auto&) { return true; }, &r);
  }
  EXPECT_GE(r.fraction(), 0.95);
  EXPECT_LT(r.rms(), 0.05);
}

TEST(DetectCorners, FindsCornersOfSmallSquaresWithDefaultOptions) {
  Recall r;
  for (int i = 0; i < 3; ++i) {
    const RenderedFrame f =
        renderTarget(camera(), board(), pose(10, 20, 2.0 * i), blurNoise(0.8, 2.0, 10 + i));
    count(
        f, detectCorners(f.image), 0.15, [](auto&) { return true; }, &r);
  }
  EXPECT_GE(r.fraction(), 0.95);
  EXPECT_LT(r.rms(), 0.06);
}

TEST(DetectCorners, FindsCornersOnStronglyForeshortenedBoard) {
  Recall r;
  for (int i = 0; i < 3; ++i) {
    const RenderedFrame f =
        renderTarget(camera(), board(), pose(30, 65, 0.5 + i), blurNoise(1.0, 2.0, 20 + i));
    count(
        f, detectCorners(f.image), 0.15, [](auto&) { return true; }, &r);
  }
  EXPECT_GE(r.fraction(), 0.95);
}

// The side view of issue 6 (finding 7): the camera and board of `bench/side_view.sh`
// (1024x768, f = 1280 px, 8 x 6 board of 30 mm at 650 mm), turned 70-75 deg away, so the
// squares are 59 px one way and 15-19 px the other. Noise-free, so what is left is the
// detector's own error. `along` is the foreshortened direction at each corner, towards
// the far side (where a perspective bias would point).
// The along error is also fitted as m + k s, s = the corner's distance from the board's
// centre towards the far side (px): k is the bias's scale error of the foreshortening.
struct AxisBias {
  int n = 0, visible = 0;
  double sa = 0, sc = 0, ss = 0, s1 = 0, s2 = 0, sas = 0;
  double meanAlong() const { return sa / n; }
  double meanAcross() const { return sc / n; }
  double rms() const { return std::sqrt(ss / n); }
  double scale() const { return (sas - s1 * sa / n) / (s2 - s1 * s1 / n); }
};

RenderedFrame sideViewFrame(double tilt_deg, double roll_rad, Eigen::Isometry3d* T) {
  CameraIntrinsics c;
  c.width = 1024, c.height = 768, c.fx = c.fy = 1280, c.cx = 515.2, c.cy = 388.7;
  const Target t{Target::Type::kCheckerboard, 8, 6, 30.0};
  *T = Eigen::Isometry3d::Identity();
  T->linear() = (Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()) *
                 Eigen::AngleAxisd(tilt_deg * M_PI / 180, Eigen::Vector3d::UnitX()))
                    .toRotationMatrix();
  T->translation() = Eigen::Vector3d(7.3, -4.1, 650) - T->linear() * Eigen::Vector3d(105, 75, 0);
  return renderTarget(c, t, *T, blurNoise(0.9, 0.0, 3));
}

void addAxisBias(const RenderedFrame& f, const Eigen::Isometry3d& T,
                 const std::vector<Eigen::Vector2d>& det, AxisBias* b) {
  const Target t{Target::Type::kCheckerboard, 8, 6, 30.0};
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& p : f.truth_uv) centre += p / f.truth_uv.size();
  for (int id = 0; id < t.numPoints(); ++id) {
    if (!f.visible[id]) continue;
    ++b->visible;
    const int c = id % t.cols, r = id / t.cols;
    const int r0 = std::max(0, r - 1) * t.cols + c, r1 = std::min(t.rows - 1, r + 1) * t.cols + c;
    Eigen::Vector2d a = (f.truth_uv[r1] - f.truth_uv[r0]).normalized();
    if ((T * t.point(r1)).z() < (T * t.point(r0)).z()) a = -a;
    const Eigen::Vector2d across(-a.y(), a.x());
    for (const auto& p : det) {
      const Eigen::Vector2d e = p - f.truth_uv[id];
      if (e.norm() > 1.0) continue;
      const double along = e.dot(a), s = (f.truth_uv[id] - centre).dot(a);
      ++b->n;
      b->sa += along, b->sc += e.dot(across), b->ss += e.squaredNorm();
      b->s1 += s, b->s2 += s * s, b->sas += along * s;
      break;
    }
  }
}

// Bounds. What turns into an angle error is a bias that changes along the foreshortening:
// it scales the board's apparent extent there by (1 + k), and the side view reads its angle
// from that foreshortening, cos theta' = (1 + k) cos theta, so dtheta = -k cot theta. |k| <
// 5e-5 is 0.005 deg at theta = 30 deg, 4x below the side view's 0.02 deg goal. A common
// shift (m) is absorbed by the pose; its bound, 0.003 px, is 4x the largest mean bias of
// bench/corner_accuracy --oblique (0.0008 px); the 0.066-0.078 px residuals would
// need ~0.05 px.
TEST(DetectCorners, NoBiasAlongOrAcrossTheForeshorteningOfASideView) {
  AxisBias detected, refined, labeled;
  for (int i = 0; i < 4; ++i) {
    Eigen::Isometry3d T;
    const double tilt = i % 2 ? 75 : -70;
    const RenderedFrame f = sideViewFrame(tilt, 0.6 * i - 0.9, &T);
    std::vector<Eigen::Vector2d> uv;
    for (const Corner& k : detectCorners(f.image)) uv.push_back(k.uv);
    addAxisBias(f, T, uv, &detected);
    std::vector<Eigen::Vector2d> pred;
    for (const auto& p : f.truth_uv) pred.push_back(p + Eigen::Vector2d(0.6, -0.4));
    std::vector<bool> ok;
    const std::vector<Eigen::Vector2d> r = refineCorners(f.image, pred, 3.0, &ok);
    uv.clear();
    for (size_t k = 0; k < r.size(); ++k)
      if (ok[k]) uv.push_back(r[k]);
    addAxisBias(f, T, uv, &refined);
    const Target t{Target::Type::kCheckerboard, 8, 6, 30.0};
    if (std::abs(tilt) <= 70)  // SB (which labels the board) rarely finds it beyond ~70 deg
      if (const auto b = detectBoardLabeled(f.image, t)) addAxisBias(f, T, b->uv, &labeled);
  }
  for (const auto& [name, b] :
       {std::pair{"detectCorners", &detected}, std::pair{"refineCorners", &refined},
        std::pair{"detectBoardLabeled", &labeled}}) {
    ASSERT_GE(b->n, 0.95 * b->visible) << name;
    ASSERT_GT(b->n, 40) << name;
    EXPECT_LT(std::abs(b->meanAlong()), 0.003) << name;
    EXPECT_LT(std::abs(b->meanAcross()), 0.003) << name;
    EXPECT_LT(std::abs(b->scale()), 5e-5) << name;
    EXPECT_LT(b->rms(), 0.012) << name;
  }
}

// Corners right at an occluder's edge are half hidden and cannot be found; the test asks
// for those at least 3 px inside the unoccluded region.
TEST(DetectCorners, FindsCornersOnFortyPercentOccludedBoard) {
  const CameraIntrinsics c = camera();
  const Eigen::Isometry3d T = pose(28, 20, 0.7);
  std::vector<Eigen::Vector2d> uv;
  for (int id = 0; id < board().numPoints(); ++id) uv.push_back(project(c, T * board().point(id)));
  RenderOptions o = blurNoise(1.0, 2.0, 5);
  o.occluders = {randomOccluder(uv, 0.4, 3)};
  const RenderedFrame f = renderTarget(c, board(), T, o);
  std::vector<cv::Point2f> poly;
  for (const auto& p : o.occluders[0].polygon_px) poly.emplace_back(p.x(), p.y());
  int hidden = 0;
  for (bool v : f.visible) hidden += !v;
  ASSERT_GE(hidden, 10);  // the occluder does hide part of the board
  Recall r;
  CornerDetectorOptions d;
  d.min_spacing_px = 10;
  const std::vector<Corner> corners = detectCorners(f.image, d);
  count(
      f, corners, 0.15,
      [&](const Eigen::Vector2d& p) {
        return cv::pointPolygonTest(poly, cv::Point2f(p.x(), p.y()), true) < -3.0;
      },
      &r);
  EXPECT_GT(r.visible, 20);
  EXPECT_GE(r.fraction(), 0.95);
  EXPECT_LE(spurious(f, corners), 3);  // the occluder's own vertices can look like corners
}

// Corners within the ring radius (~4 px) of the image border cannot be validated.
TEST(DetectCorners, FindsCornersOnBoardPartlyOutsideTheImage) {
  const RenderedFrame f =
      renderTarget(camera(), board(), pose(28, 20, 0.3, 200, 60), blurNoise(1.0, 2.0, 6));
  int vis = 0;
  for (bool v : f.visible) vis += v;
  ASSERT_LT(vis, 54);
  ASSERT_GT(vis, 15);
  Recall r;
  CornerDetectorOptions d;
  d.min_spacing_px = 10;
  count(
      f, detectCorners(f.image, d), 0.15,
      [](const Eigen::Vector2d& p) {
        return p.x() >= 6 && p.y() >= 6 && p.x() <= 633 && p.y() <= 473;
      },
      &r);
  EXPECT_GE(r.fraction(), 0.95);
}

TEST(DetectCorners, FewSpuriousPointsOnTexturedBackground) {
  int total = 0;
  for (int i = 0; i < 4; ++i) {
    RenderOptions o = blurNoise(0.8, 3.0, 30 + i);
    o.background_texture_grey = 30;  // stronger than the default
    const RenderedFrame f = renderTarget(camera(), board(), pose(15, 20, i), o);
    total += spurious(f, detectCorners(f.image));
  }
  EXPECT_LE(total, 2);  // over four frames
}

TEST(DetectCorners, NothingOnEdgesLJunctionsAndBlobs) {
  cv::Mat img(240, 320, CV_8U, cv::Scalar(200));
  cv::rectangle(img, cv::Rect(40, 40, 80, 60), cv::Scalar(40), cv::FILLED);   // edges, L corners
  cv::rectangle(img, cv::Rect(160, 40, 60, 60), cv::Scalar(40), cv::FILLED);  // T junction ...
  cv::rectangle(img, cv::Rect(190, 100, 60, 40), cv::Scalar(120),
                cv::FILLED);                                             // ... with a grey one
  cv::circle(img, cv::Point(100, 180), 12, cv::Scalar(30), cv::FILLED);  // blob
  cv::line(img, cv::Point(150, 150), cv::Point(300, 220), cv::Scalar(20), 2);  // line
  cv::GaussianBlur(img, img, cv::Size(5, 5), 1.0);
  EXPECT_TRUE(detectCorners(img).empty());
}

TEST(DetectCorners, RespectsMaxCornersAndKeepsTheStrongest) {
  const RenderedFrame f = renderTarget(camera(), board(), pose(28, 10, 0), blurNoise(1, 1, 1));
  CornerDetectorOptions o;
  o.max_corners = 10;
  const std::vector<Corner> c = detectCorners(f.image, o);
  ASSERT_EQ(c.size(), 10u);
  for (size_t k = 1; k < c.size(); ++k) EXPECT_GE(c[k - 1].strength, c[k].strength);
}

TEST(DetectCorners, EmptyOrWrongTypeImageGivesNoCorners) {
  EXPECT_TRUE(detectCorners(cv::Mat()).empty());
  EXPECT_TRUE(detectCorners(cv::Mat(100, 100, CV_32F, cv::Scalar(0))).empty());
}

TEST(CornerDetectorOptions, ValidateExplainsWhatIsWrong) {
  EXPECT_EQ(CornerDetectorOptions{}.validate(), "");
  CornerDetectorOptions o;
  o.min_contrast = 0;
  EXPECT_NE(o.validate().find("min_contrast"), std::string::npos);
  o = {};
  o.refine_half_window_px = 9;
  EXPECT_NE(o.validate().find("refine_half_window_px"), std::string::npos);
}

TEST(RefineCorners, ConvergesFromPredictionsUpToTwoPixelsOff) {
  const RenderedFrame f =
      renderTarget(camera(), board(), pose(28, 30, 1.0), blurNoise(1.0, 2.0, 7));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1.4, 1.4);  // |offset| <= 2 px
  std::vector<Eigen::Vector2d> pred;
  for (const auto& p : f.truth_uv) pred.push_back(p + Eigen::Vector2d(U(rng), U(rng)));
  std::vector<bool> ok;
  const std::vector<Eigen::Vector2d> uv = refineCorners(f.image, pred, 3.0, &ok);
  ASSERT_EQ(uv.size(), pred.size());
  double ss = 0;
  for (size_t id = 0; id < uv.size(); ++id) {
    ASSERT_TRUE(ok[id]) << id;
    const double e = (uv[id] - f.truth_uv[id]).norm();
    EXPECT_LT(e, 0.15) << id;
    ss += e * e;
  }
  EXPECT_LT(std::sqrt(ss / uv.size()), 0.05);
}

TEST(RefineCorners, FlagsPredictionsWithNoCornerNearby) {
  const CameraIntrinsics c = camera();
  const Eigen::Isometry3d T = pose(28, 10, 0);
  const RenderedFrame f = renderTarget(c, board(), T, blurNoise(1.0, 2.0, 8));
  // Square centres, the paper margin and the wall: nothing within 3 px.
  const std::vector<Eigen::Vector2d> pred = {project(c, T * Eigen::Vector3d(10, 10, 0)),
                                             project(c, T * Eigen::Vector3d(-30, 50, 0)),
                                             Eigen::Vector2d(30, 30), Eigen::Vector2d(-50, 20)};
  std::vector<bool> ok;
  const std::vector<Eigen::Vector2d> uv = refineCorners(f.image, pred, 3.0, &ok);
  for (size_t k = 0; k < pred.size(); ++k) {
    EXPECT_FALSE(ok[k]) << k;
    EXPECT_EQ(uv[k], pred[k]) << k;  // unchanged where not found
  }
}

TEST(RefineCorners, AgreesWithDetectCorners) {
  const RenderedFrame f = renderTarget(camera(), board(), pose(28, 25, 2.0), blurNoise(1, 2, 9));
  const std::vector<Corner> c = detectCorners(f.image);
  ASSERT_GT(c.size(), 40u);
  std::vector<Eigen::Vector2d> pred;
  for (const Corner& k : c) pred.push_back(k.uv + Eigen::Vector2d(0.6, -0.4));
  std::vector<bool> ok;
  const std::vector<Eigen::Vector2d> uv = refineCorners(f.image, pred, 2.0, &ok);
  for (size_t k = 0; k < c.size(); ++k) {
    ASSERT_TRUE(ok[k]);
    EXPECT_LT((uv[k] - c[k].uv).norm(), 0.005) << k;  // one fixed point
  }
}

TEST(DetectBoardLabeled, MatchesTruthOnRenderedImage) {
  const RenderedFrame f = renderTarget(camera(), board(), pose(28, 30, 0.4), blurNoise(1, 2, 11));
  std::string why;
  const auto b = detectBoardLabeled(f.image, board(), &why);
  ASSERT_TRUE(b) << why;
  ASSERT_EQ(b->ids.size(), 54u);
  // The detector's numbering may be any symmetry of the grid; take the one that fits.
  double best = 1e9;
  for (const auto& s : board().symmetries()) {
    double ss = 0;
    for (size_t k = 0; k < b->ids.size(); ++k)
      ss += (b->uv[k] - f.truth_uv[s.map[b->ids[k]]]).squaredNorm();
    best = std::min(best, std::sqrt(ss / b->ids.size()));
  }
  EXPECT_LT(best, 0.05);
}

// OpenCV's sample photos (9 x 6 inner corners, 640 x 480). SB finds the board in 11-13
// of the 13, depending on the version; ours must find it wherever SB does, label every
// corner once, and place it on the same saddle as the unlabeled detector.
TEST(DetectBoardLabeled, FindsAllCornersOnRealPhotos) {
  const char* names[] = {"01", "02", "03", "04", "05", "06", "07",
                         "08", "09", "11", "12", "13", "14"};
  int found = 0, missing_files = 0;
  const Target t{Target::Type::kCheckerboard, 9, 6, 25.0};
  for (const char* n : names) {
    const cv::Mat gray = cv::imread(dataDir() + "left" + n + ".jpg", cv::IMREAD_GRAYSCALE);
    if (gray.empty()) {
      ++missing_files;
      continue;
    }
    std::string why;
    const auto b = detectBoardLabeled(gray, t, &why);
    if (!b) continue;
    ++found;
    ASSERT_EQ(b->ids.size(), 54u) << n;
    std::vector<int> ids = b->ids;
    std::sort(ids.begin(), ids.end());
    for (int k = 0; k < 54; ++k) EXPECT_EQ(ids[k], k) << n;
    CornerDetectorOptions o;
    o.min_spacing_px = 20;  // the photos' squares are >= 25 px
    const std::vector<Corner> c = detectCorners(gray, o);
    int same = 0;
    for (const auto& p : b->uv) same += nearest(c, p) < 0.01;
    EXPECT_GE(same, 52) << n;
  }
  ASSERT_EQ(missing_files, 0) << "photos missing in " << dataDir();
  EXPECT_GE(found, 11);
}

TEST(DetectBoardLabeled, FailsWithClearMessageWithoutBoard) {
  Eigen::Isometry3d T = pose(28, 0, 0);
  T.translation().z() = -500;  // board behind the camera: wall only
  RenderOptions o = blurNoise(1, 2, 12);
  o.background_texture_grey = 25;
  const RenderedFrame f = renderTarget(camera(), board(), T, o);
  std::string why;
  EXPECT_FALSE(detectBoardLabeled(f.image, board(), &why));
  EXPECT_EQ(why, "no checkerboard of 9 x 6 inner corners found");
  EXPECT_FALSE(detectBoardLabeled(cv::Mat(), board(), &why));
  EXPECT_FALSE(why.empty());
}
