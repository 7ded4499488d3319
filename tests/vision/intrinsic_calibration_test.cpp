#include "gonio/vision/intrinsic_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <set>

#include "gonio/vision/calibration_distance.h"

using namespace gonio::vision;

namespace {

constexpr const char* kNames[] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};

CameraIntrinsics trueCamera() {
  CameraIntrinsics c;
  c.width = 640;
  c.height = 480;
  c.fx = 810;
  c.fy = 805;
  c.cx = 321.5;
  c.cy = 242.5;
  c.dist = {-0.28, 0.11, 0.0012, -0.0008, -0.02};
  return c;
}

Target board() {
  Target t;
  t.cols = 9;
  t.rows = 6;
  t.square_mm = 25;
  return t;
}

Eigen::Matrix3d rot(const Eigen::Vector3d& axis, double deg) {
  return Eigen::AngleAxisd(deg * M_PI / 180, axis.normalized()).matrix();
}

// cam_from_target for a board whose centre sits at `centre_cam` (mm), tilted by
// `tilt_deg` about an in-plane axis at angle `tilt_dir_deg`, then turned in its
// own plane by `spin_deg`.
Eigen::Isometry3d boardPose(const Target& t, const Eigen::Vector3d& centre_cam, double tilt_dir_deg,
                            double tilt_deg, double spin_deg) {
  const double a = tilt_dir_deg * M_PI / 180;
  const Eigen::Matrix3d R =
      rot({std::cos(a), std::sin(a), 0}, tilt_deg) * rot(Eigen::Vector3d::UnitZ(), spin_deg);
  const Eigen::Vector3d centre_target((t.cols - 1) * t.square_mm / 2,
                                      (t.rows - 1) * t.square_mm / 2, 0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = centre_cam - R * centre_target;
  return T;
}

// ~12 varied poses: tilts of 25-40 deg in every direction, centres spread over
// the image, distances 450-650 mm.
std::vector<Eigen::Isometry3d> variedPoses(const Target& t, int n = 12) {
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < n; ++i) {
    const double dir = 360.0 * i / n;
    const double tilt = 25 + 15 * ((i * 7) % n) / double(n);
    const Eigen::Vector3d c(50 * std::cos(2.3 * i), 35 * std::sin(1.7 * i),
                            450 + 200.0 * ((i * 5) % n) / n);
    poses.push_back(boardPose(t, c, dir, tilt, 10 * std::sin(i)));
  }
  return poses;
}

struct Synthetic {
  std::vector<LabeledView> views;
  std::set<std::pair<int, int>> outliers;  // (view, id)
};

Synthetic synthesize(const CameraIntrinsics& cam, const Target& t,
                     const std::vector<Eigen::Isometry3d>& poses, double sigma_px,
                     std::mt19937& rng, double outlier_fraction = 0) {
  std::normal_distribution<double> noise(0, sigma_px);
  std::uniform_real_distribution<double> uni(0, 1);
  Synthetic s;
  for (size_t v = 0; v < poses.size(); ++v) {
    LabeledView view;
    view.name = "synthetic" + std::to_string(v);
    for (int id = 0; id < t.numPoints(); ++id) {
      const Eigen::Vector3d X = poses[v] * t.point(id);
      Eigen::Vector2d uv = project(cam, X) + Eigen::Vector2d(noise(rng), noise(rng));
      if (uni(rng) < outlier_fraction) {
        const double mag = 10 + 20 * uni(rng), ang = 2 * M_PI * uni(rng);
        uv += mag * Eigen::Vector2d(std::cos(ang), std::sin(ang));
        s.outliers.insert({int(v), id});
      }
      view.ids.push_back(id);
      view.uv.push_back(uv);
    }
    s.views.push_back(std::move(view));
  }
  return s;
}

void expectAllInImage(const Synthetic& s, const CameraIntrinsics& c) {
  for (const auto& v : s.views)
    for (const auto& uv : v.uv) {
      ASSERT_GT(uv.x(), 0);
      ASSERT_LT(uv.x(), c.width);
      ASSERT_GT(uv.y(), 0);
      ASSERT_LT(uv.y(), c.height);
    }
}

// Largest |estimate - truth| / reported stddev over the 9 intrinsics.
double worstSigma(const IntrinsicCalibrationResult& r, const CameraIntrinsics& truth) {
  const auto e = r.camera.params(), t = truth.params();
  double worst = 0;
  for (int i = 0; i < 9; ++i)
    if (r.stddev[i] > 0) worst = std::max(worst, std::abs(e[i] - t[i]) / r.stddev[i]);
  return worst;
}

bool hasWarningContaining(const IntrinsicCalibrationResult& r, const std::string& word) {
  for (const auto& w : r.warnings)
    if (w.find(word) != std::string::npos) return true;
  return false;
}

}  // namespace

// Noise from 0.1 to 1 px, one calibration each.
class IntrinsicRecovery : public ::testing::TestWithParam<double> {};

TEST_P(IntrinsicRecovery, RecoversCameraWithinReportedSigma) {
  const CameraIntrinsics truth = trueCamera();
  const Target t = board();
  std::mt19937 rng(1);
  const double sigma = GetParam();
  const Synthetic s = synthesize(truth, t, variedPoses(t), sigma, rng);
  expectAllInImage(s, truth);
  const auto r = calibrateIntrinsics(t, s.views, 640, 480);
  ASSERT_TRUE(r.ok) << r.error;
  for (const auto& w : r.warnings) ADD_FAILURE() << "unexpected warning: " << w;
  const auto e = r.camera.params(), tp = truth.params();
  for (int i = 0; i < 9; ++i) {
    EXPECT_GT(r.stddev[i], 0) << kNames[i];
    // 4 sigma: a 1-in-15000 event per parameter if the stddev is right.
    EXPECT_NEAR(e[i], tp[i], 4 * r.stddev[i]) << kNames[i];
  }
  // RMS point distance of 2-D Gaussian noise: sigma sqrt(2), less the fitted dof.
  const double m = 2.0 * 54 * 12, n = 9 + 6 * 12;
  EXPECT_NEAR(r.rms_px, sigma * std::sqrt(2 * (m - n) / m), 0.05 * sigma);
  ASSERT_EQ(r.view_rms_px.size(), s.views.size());
  ASSERT_EQ(r.cam_from_target.size(), s.views.size());
  // Poses move with the intrinsics they correlate with: distance with the
  // focal length, tilt with the principal point. 4 of their sigmas each.
  const auto poses = variedPoses(t);
  const double f_rel = 4 * r.stddev[0] / truth.fx;
  const double tilt_rad = 4 * std::hypot(r.stddev[2], r.stddev[3]) / truth.fx;
  for (size_t v = 0; v < poses.size(); ++v) {
    EXPECT_LT((r.cam_from_target[v].translation() - poses[v].translation()).norm(),
              f_rel * poses[v].translation().norm() + 0.5);
    const Eigen::Matrix3d dR = r.cam_from_target[v].linear().transpose() * poses[v].linear();
    EXPECT_LT(Eigen::AngleAxisd(dR).angle(), tilt_rad + 0.001);
  }
  EXPECT_TRUE(r.downweighted.empty());
}

INSTANTIATE_TEST_SUITE_P(NoiseLevels, IntrinsicRecovery, ::testing::Values(0.1, 0.5, 1.0));

TEST(IntrinsicCalibration, ReportedStddevMatchesEmpiricalSpread) {
  const CameraIntrinsics truth = trueCamera();
  const Target t = board();
  const auto poses = variedPoses(t, 10);
  std::mt19937 rng(2);
  const int trials = 60;
  std::array<double, 9> sum{}, sum_sq{}, reported{};
  for (int k = 0; k < trials; ++k) {
    const Synthetic s = synthesize(truth, t, poses, 0.3, rng);
    const auto r = calibrateIntrinsics(t, s.views, 640, 480);
    ASSERT_TRUE(r.ok) << r.error;
    const auto e = r.camera.params();
    for (int i = 0; i < 9; ++i) {
      sum[i] += e[i];
      sum_sq[i] += e[i] * e[i];
      reported[i] += r.stddev[i] / trials;
    }
  }
  // The empirical stddev of 60 trials is itself uncertain by 1/sqrt(2*59) ~ 9 %,
  // so a 30 % band is > 3 of its sigmas.
  for (int i = 0; i < 9; ++i) {
    const double mean = sum[i] / trials;
    const double empirical = std::sqrt((sum_sq[i] - trials * mean * mean) / (trials - 1));
    std::printf("  %s reported/empirical stddev %.3f\n", kNames[i], reported[i] / empirical);
    EXPECT_NEAR(reported[i] / empirical, 1.0, 0.3)
        << kNames[i] << ": reported " << reported[i] << " empirical " << empirical;
  }
}

// The M-estimator covariance (Huber's sandwich in Gauss-Newton form) must
// also hold for a robust fit of data with gross outliers.
TEST(IntrinsicCalibration, RobustStddevMatchesEmpiricalSpreadWithOutliers) {
  const CameraIntrinsics truth = trueCamera();
  const Target t = board();
  const auto poses = variedPoses(t, 10);
  std::mt19937 rng(12);
  const int trials = 60;
  for (auto type : {RobustLossType::kCauchy, RobustLossType::kWelsch}) {
    IntrinsicCalibrationOptions o;
    o.loss = {type, 1.0};
    std::array<double, 9> sum{}, sum_sq{}, reported{};
    for (int k = 0; k < trials; ++k) {
      const Synthetic s = synthesize(truth, t, poses, 0.3, rng, 0.05);
      const auto r = calibrateIntrinsics(t, s.views, 640, 480, o);
      ASSERT_TRUE(r.ok) << r.error;
      const auto e = r.camera.params();
      for (int i = 0; i < 9; ++i) {
        sum[i] += e[i];
        sum_sq[i] += e[i] * e[i];
        reported[i] += r.stddev[i] / trials;
      }
    }
    for (int i = 0; i < 9; ++i) {
      const double mean = sum[i] / trials;
      const double empirical = std::sqrt((sum_sq[i] - trials * mean * mean) / (trials - 1));
      std::printf("  %s %s reported/empirical stddev %.3f\n", robustLossName(type), kNames[i],
                  reported[i] / empirical);
      EXPECT_NEAR(reported[i] / empirical, 1.0, 0.3)
          << robustLossName(type) << " " << kNames[i] << ": reported " << reported[i]
          << " empirical " << empirical;
      // And no bias beyond what 60 trials resolve (4 standard errors of the mean).
      EXPECT_NEAR(mean, truth.params()[i], 4 * empirical / std::sqrt(trials))
          << robustLossName(type) << " " << kNames[i];
    }
  }
}

TEST(IntrinsicCalibration, RedescendingLossesRejectGrossOutliers) {
  const CameraIntrinsics truth = trueCamera();
  const Target t = board();
  std::mt19937 rng(3);
  const Synthetic s = synthesize(truth, t, variedPoses(t), 0.3, rng, 0.05);
  ASSERT_GT(s.outliers.size(), 20u);
  const Synthetic clean_ref = [&] {
    std::mt19937 rng2(3);
    return synthesize(truth, t, variedPoses(t), 0.3, rng2);
  }();
  // Reference precision: least squares on outlier-free data of the same poses.
  const auto ref = calibrateIntrinsics(t, clean_ref.views, 640, 480);
  ASSERT_TRUE(ref.ok);

  const auto ls = calibrateIntrinsics(t, s.views, 640, 480);
  ASSERT_TRUE(ls.ok) << ls.error;
  // Least squares is pulled off: some parameter is > 6 of its clean sigmas
  // away, well outside the 4-sigma band the robust fits must meet.
  double ls_worst = 0;
  for (int i = 0; i < 9; ++i)
    ls_worst =
        std::max(ls_worst, std::abs(ls.camera.params()[i] - truth.params()[i]) / ref.stddev[i]);
  EXPECT_GT(ls_worst, 6) << "outliers should spoil least squares";

  for (auto type : {RobustLossType::kCauchy, RobustLossType::kWelsch}) {
    IntrinsicCalibrationOptions o;
    o.loss = {type, 1.0};  // c ~ 3 sigma of the inlier noise
    const auto r = calibrateIntrinsics(t, s.views, 640, 480, o);
    ASSERT_TRUE(r.ok) << r.error;
    for (int i = 0; i < 9; ++i)
      EXPECT_NEAR(r.camera.params()[i], truth.params()[i], 4 * ref.stddev[i])
          << robustLossName(type) << " " << kNames[i];
    std::printf("%s: worst |error| / reported sigma %.2f, LS %.2f (clean-LS sigmas)\n",
                robustLossName(type), worstSigma(r, truth), ls_worst);
    EXPECT_LT(worstSigma(r, truth), 4.5) << robustLossName(type);
    std::set<std::pair<int, int>> flagged;
    for (const auto& d : r.downweighted) {
      flagged.insert({d.view, d.id});
      EXPECT_LT(d.weight, 0.5);
      EXPECT_GT(d.residual_px, 0.8);  // weight 0.5 at 0.83 c (Welsch), c (Cauchy)
    }
    for (const auto& o : s.outliers)
      EXPECT_TRUE(flagged.count(o))
          << robustLossName(type) << " missed outlier view " << o.first << " id " << o.second;
    // Inliers (sigma 0.3 px) exceed the weight-0.5 radius (0.83 c for Welsch,
    // c for Cauchy) only rarely.
    EXPECT_LE(flagged.size(), s.outliers.size() + 10) << robustLossName(type);
  }
}

TEST(IntrinsicCalibration, FixedParametersStayAtZero) {
  CameraIntrinsics truth = trueCamera();
  truth.dist[4] = 0;
  truth.dist[2] = truth.dist[3] = 0;
  const Target t = board();
  std::mt19937 rng(4);
  const Synthetic s = synthesize(truth, t, variedPoses(t), 0.3, rng);
  IntrinsicCalibrationOptions o;
  o.fix_k3 = true;
  o.fix_tangential = true;
  const auto r = calibrateIntrinsics(t, s.views, 640, 480, o);
  ASSERT_TRUE(r.ok) << r.error;
  for (int i : {6, 7, 8}) {
    EXPECT_EQ(r.camera.params()[i], 0.0) << kNames[i];
    EXPECT_EQ(r.stddev[i], 0.0) << kNames[i];
  }
  EXPECT_LT(worstSigma(r, truth), 4);

  o.fix_distortion = true;
  const auto nd = calibrateIntrinsics(t, s.views, 640, 480, o);
  ASSERT_TRUE(nd.ok) << nd.error;
  EXPECT_FALSE(nd.camera.hasDistortion());
  EXPECT_GT(nd.rms_px, 1.5 * r.rms_px) << "a pinhole cannot fit k1 = -0.28";
}

TEST(IntrinsicCalibration, ParallelViewsWarn) {
  const CameraIntrinsics truth = trueCamera();
  const Target t = board();
  std::vector<Eigen::Isometry3d> fronto, spun;
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector3d c(40 * std::cos(i), 30 * std::sin(i), 500 + 10 * i);
    fronto.push_back(boardPose(t, c, 0, 0, 0));                   // identical orientation
    spun.push_back(boardPose(t, {0, 0, 550}, 30, 20, 36.0 * i));  // in-plane turns only
  }
  for (const auto* poses : {&fronto, &spun}) {
    std::mt19937 rng(5);
    const Synthetic s = synthesize(truth, t, *poses, 0.3, rng);
    const auto r = calibrateIntrinsics(t, s.views, 640, 480);
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_TRUE(hasWarningContaining(r, "determine")) << "expected a rank/conditioning warning";
    EXPECT_TRUE(hasWarningContaining(r, "fx is poorly determined"));
    // With fronto-parallel views the focal length runs off (to ~9000 px, the
    // board to 6 m) and the estimated tilts become noise, so the orientation
    // check only catches the tilted-and-spun set.
    if (poses == &spun) {
      EXPECT_TRUE(hasWarningContaining(r, "same orientation"));
    }
    std::string all;
    for (const auto& w : r.warnings) all += "\n  " + w;
    std::cout << "warnings:" << all << "\n";
  }
}

TEST(IntrinsicCalibration, RankDeficientJacobianGivesInfiniteStddev) {
  // A pinhole seeing the board fronto-parallel in every view cannot tell the
  // focal length from the distance: (f, t) -> (a f, a t) changes no pixel.
  CameraIntrinsics truth = trueCamera();
  truth.dist = {};
  const Target t = board();
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 6; ++i)
    poses.push_back(
        boardPose(t, {40 * std::cos(i), 30 * std::sin(i), 500.0 + 10 * i}, 0, 0, 20.0 * i));
  std::mt19937 rng(9);
  const Synthetic s = synthesize(truth, t, poses, 0.0, rng);
  IntrinsicCalibrationOptions o;
  o.fix_distortion = true;
  const auto r = calibrateIntrinsics(t, s.views, 640, 480, o);
  ASSERT_TRUE(r.ok) << r.error;
  for (const auto& w : r.warnings) std::printf("  warning: %s\n", w.c_str());
  EXPECT_TRUE(hasWarningContaining(r, "rank-deficient"));
  EXPECT_TRUE(std::isinf(r.stddev[0]));
  EXPECT_TRUE(std::isinf(r.stddev[1]));
  EXPECT_LT(r.rms_px, 1e-6);
}

TEST(IntrinsicCalibration, FewViewsWarn) {
  const CameraIntrinsics truth = trueCamera();
  const Target t = board();
  std::mt19937 rng(6);
  auto poses = variedPoses(t);
  poses.resize(3);
  const Synthetic s = synthesize(truth, t, poses, 0.3, rng);
  const auto r = calibrateIntrinsics(t, s.views, 640, 480);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_TRUE(hasWarningContaining(r, "only 3 views"));
}

TEST(IntrinsicCalibration, BadInputIsAnError) {
  const CameraIntrinsics truth = trueCamera();
  const Target t = board();
  std::mt19937 rng(7);
  const Synthetic good = synthesize(truth, t, variedPoses(t, 4), 0.3, rng);
  ASSERT_TRUE(calibrateIntrinsics(t, good.views, 640, 480).ok);

  auto expectError = [&](std::vector<LabeledView> views, const std::string& word,
                         IntrinsicCalibrationOptions o = {}, int w = 640, Target tt = board()) {
    const auto r = calibrateIntrinsics(tt, views, w, 480, o);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find(word), std::string::npos) << "error: " << r.error;
  };
  expectError({good.views.begin(), good.views.begin() + 2}, "at least 3 views");
  auto v = good.views;
  v[1].ids.resize(5);
  v[1].uv.resize(5);
  expectError(v, "at least 6");
  v = good.views;
  v[2].ids[3] = t.numPoints();
  expectError(v, "outside the target");
  v = good.views;
  v[2].ids[3] = -1;
  expectError(v, "outside the target");
  v = good.views;
  v[2].ids[4] = v[2].ids[5];
  expectError(v, "twice");
  v = good.views;
  v[0].uv[7].x() = std::nan("");
  expectError(v, "finite");
  v = good.views;
  v[0].uv[7].y() = HUGE_VAL;
  expectError(v, "finite");
  v = good.views;
  v[3].uv.pop_back();
  expectError(v, "image points");
  // A view whose points lie on one line of the board gives no pose: an error
  // that names the view, or (if PnP returns something) a rank warning.
  v = good.views;
  v[1].ids.resize(9);
  v[1].uv.resize(9);
  {
    const auto r = calibrateIntrinsics(t, v, 640, 480);
    if (r.ok) {
      EXPECT_TRUE(hasWarningContaining(r, "determine"));
    } else {
      EXPECT_NE(r.error.find("view 1"), std::string::npos) << r.error;
    }
    std::printf("collinear view: ok=%d error='%s' warnings=%zu\n", r.ok, r.error.c_str(),
                r.warnings.size());
  }
  IntrinsicCalibrationOptions o;
  o.loss = {RobustLossType::kWelsch, -1};
  expectError(good.views, "scale", o);
  o = {};
  o.max_iterations = 0;
  expectError(good.views, "max_iterations", o);
  expectError(good.views, "image size", {}, 0);
  Target bad = board();
  bad.square_mm = 0;
  expectError(good.views, "target", {}, 640, bad);
}

namespace {

// The real views with their corners as our views and as OpenCV's point lists.
struct RealViews {
  std::vector<LabeledView> views;
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img;
};

// OpenCV's left01..left14: the corners cv::findChessboardCornersSB finds.
void detectRealViews(const Target& t, RealViews* rv) {
  const std::filesystem::path dir = std::string(GONIO_SOURCE_DIR) + "/tests/data/opencv-left";
  ASSERT_TRUE(std::filesystem::exists(dir)) << "no real images at " << dir;
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().filename().string().rfind("left", 0) == 0 && e.path().extension() == ".jpg")
      files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    const cv::Mat im = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(im.empty()) << f;
    ASSERT_EQ(im.cols, 640);
    std::vector<cv::Point2f> corners;
    if (!cv::findChessboardCornersSB(im, cv::Size(9, 6), corners)) continue;
    LabeledView v;
    v.name = f.filename().string();
    std::vector<cv::Point3f> o;
    for (int k = 0; k < int(corners.size()); ++k) {
      v.ids.push_back(k);
      v.uv.emplace_back(corners[k].x, corners[k].y);
      const Eigen::Vector3d X = t.point(k);
      o.emplace_back(float(X.x()), float(X.y()), 0.f);
    }
    rv->views.push_back(v);
    rv->obj.push_back(o);
    rv->img.push_back(corners);
  }
}

// cv::calibrateCamera's answer: RMS, the 9 parameters in our order (fx fy cx
// cy k1 k2 p1 p2 k3), their stddevs and the per-view RMS.
struct OpenCVCalibration {
  double rms = 0;
  double params[9] = {};
  cv::Mat std_intr, per_view;
};

OpenCVCalibration calibrateWithOpenCV(const RealViews& rv) {
  OpenCVCalibration c;
  cv::Mat K, D, std_extr;
  std::vector<cv::Mat> rvecs, tvecs;
  c.rms = cv::calibrateCamera(rv.obj, rv.img, cv::Size(640, 480), K, D, rvecs, tvecs, c.std_intr,
                              std_extr, c.per_view);
  const double p[9] = {K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2),
                       K.at<double>(1, 2), D.at<double>(0),    D.at<double>(1),
                       D.at<double>(2),    D.at<double>(3),    D.at<double>(4)};
  std::copy(p, p + 9, c.params);
  return c;
}

// Our least-squares calibration `r` against OpenCV's on the same points:
// RMS, focal length and principal point with their stddevs, per-view RMS.
void expectAgreesWithOpenCV(const IntrinsicCalibrationResult& r, const OpenCVCalibration& ref,
                            const std::vector<LabeledView>& views) {
  std::printf("%zu views. OpenCV rms %.4f px, gonio rms %.4f px (%d iterations)\n", views.size(),
              ref.rms, r.rms_px, r.iterations);
  const int cv_std_index[9] = {0, 1, 2, 3, 4, 5, 6, 7, 8};  // fx fy cx cy k1 k2 p1 p2 k3
  for (int i = 0; i < 9; ++i)
    std::printf("  %s  opencv %12.6f +/- %10.6f   gonio %12.6f +/- %10.6f\n", kNames[i],
                ref.params[i], ref.std_intr.at<double>(cv_std_index[i]), r.camera.params()[i],
                r.stddev[i]);
  for (const auto& w : r.warnings) std::printf("  warning: %s\n", w.c_str());
  EXPECT_NEAR(r.rms_px, ref.rms, 0.01 * ref.rms);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(r.camera.params()[i], ref.params[i], ref.std_intr.at<double>(i)) << kNames[i];
    // Same Jacobian, different residual variance: OpenCV divides sum |r|^2 by
    // (points - parameters), we by (2 points - parameters), the number of
    // scalar residuals less the parameters; so OpenCV's stddev is larger by
    // sqrt((2N - n) / (N - n)) ~ 1.46 here.
    const double N = 54.0 * views.size(), n = 9 + 6.0 * views.size();
    EXPECT_NEAR(r.stddev[i] / ref.std_intr.at<double>(i), std::sqrt((N - n) / (2 * N - n)), 0.01)
        << kNames[i];
  }
  for (size_t v = 0; v < views.size(); ++v) {
    const double cv_view = ref.per_view.at<double>(int(v));
    EXPECT_NEAR(r.view_rms_px[v], cv_view, 0.05 + 0.1 * cv_view) << views[v].name;
  }
}

// Robust losses on real corners (RMS 0.25 px): at c = 1 px only a few
// corners are down-weighted (> 0.83 px for Welsch) and the focal length and
// principal point stay within one least-squares sigma. D-bar moves more: it
// includes the image corners, where no board point was seen and the
// distortion polynomial extrapolates.
void expectRobustLossesNearLeastSquares(const Target& t, const std::vector<LabeledView>& views,
                                        const IntrinsicCalibrationResult& r) {
  for (auto type : {RobustLossType::kHuber, RobustLossType::kCauchy, RobustLossType::kWelsch}) {
    IntrinsicCalibrationOptions o;
    o.loss = {type, 1.0};
    const auto rr = calibrateIntrinsics(t, views, 640, 480, o);
    ASSERT_TRUE(rr.ok) << rr.error;
    const auto dr = calibrationDistance(rr.camera, r.camera);
    std::printf(
        "%-6s c=1: rms %.4f px, fx %.3f fy %.3f cx %.3f cy %.3f k1 %.4f, "
        "%zu down-weighted, D-bar to least squares %.4f px\n",
        robustLossName(type), rr.rms_px, rr.camera.fx, rr.camera.fy, rr.camera.cx, rr.camera.cy,
        rr.camera.dist[0], rr.downweighted.size(), dr.max_px);
    for (const auto& dw : rr.downweighted)
      std::printf("    %s id %d: %.2f px, weight %.2f\n", views[dw.view].name.c_str(), dw.id,
                  dw.residual_px, dw.weight);
    EXPECT_LT(rr.downweighted.size(), size_t(0.03 * 54 * views.size()));
    for (int i = 0; i < 4; ++i)
      EXPECT_NEAR(rr.camera.params()[i], r.camera.params()[i], r.stddev[i]) << kNames[i];
  }
}

}  // namespace

// Real images: OpenCV's left01..left14 (640x480, 9x6 inner corners). Corners
// come from cv::findChessboardCornersSB; our calibration must agree with
// cv::calibrateCamera on the same points.
TEST(IntrinsicCalibration, MatchesOpenCVOnRealImages) {
  Target t;
  t.cols = 9;
  t.rows = 6;
  t.square_mm = 25;
  RealViews rv;
  ASSERT_NO_FATAL_FAILURE(detectRealViews(t, &rv));
  ASSERT_GE(rv.views.size(), 10u);
  const OpenCVCalibration ocv_cal = calibrateWithOpenCV(rv);
  const auto r = calibrateIntrinsics(t, rv.views, 640, 480);
  ASSERT_TRUE(r.ok) << r.error;
  expectAgreesWithOpenCV(r, ocv_cal, rv.views);

  // The two calibrations as camera models: D-bar far below the residual RMS.
  const CameraIntrinsics ocv = CameraIntrinsics::fromParams(ocv_cal.params, 640, 480);
  const auto d = calibrationDistance(r.camera, ocv);
  ASSERT_TRUE(d.ok) << d.error;
  std::printf("D-bar(gonio, OpenCV) = %.5f px (mean %.5f)\n", d.max_px, d.mean_px);
  EXPECT_LT(d.max_px, 0.01);
  expectRobustLossesNearLeastSquares(t, rv.views, r);
}
