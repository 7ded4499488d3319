// The OpenCV-only pipeline a user could assemble (as in Molina Saqui 2020):
// findChessboardCornersSB on every image, calibrateCamera on the calibration
// frames, solvePnP on each test frame, and the angle of the relative rotation
// R_i R_0^T from the reference (first calibration frame) about the mean axis
// of the calibration frames. Reads the folders `gonio simulate` writes and
// prints one row in the same form as `gonio report`, then the wall time per
// test frame of the test stage (decode, findChessboardCornersSB, solvePnP: the
// pipeline `gonio measure` replaces; OpenCV with its default threads):
//   LABEL opencv wall_ms_per_frame FRAMES MS THREADS
//   build/bin/opencv_baseline SIM_DIR [--label NAME] [--sb-flags accurate|plain]
// --sb-flags: SB with EXHAUSTIVE | ACCURACY (accurate, the default: the
// accuracy table), or with no flags (plain: SB's fastest call, for timing).
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

std::vector<fs::path> images(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".png" || e.path().extension() == ".jpg") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

Eigen::Matrix3d toEigen(const cv::Mat& rvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d M;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) M(r, c) = R.at<double>(r, c);
  return M;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: opencv_baseline SIM_DIR [--label NAME] [--sb-flags accurate|plain]\n");
    return 2;
  }
  const fs::path dir = argv[1];
  std::string label = dir.filename().string();
  int flags = cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string opt = argv[i], val = argv[i + 1];
    if (opt == "--label") {
      label = val;
    } else if (opt == "--sb-flags" && (val == "accurate" || val == "plain")) {
      if (val == "plain") flags = 0;
    } else {
      std::fprintf(stderr, "opencv_baseline: unknown option or value: %s %s\n", opt.c_str(),
                   val.c_str());
      return 2;
    }
  }
  const YAML::Node t = YAML::LoadFile((dir / "target.yaml").string());
  const int cols = t["cols"].as<int>(), rows = t["rows"].as<int>();
  const double sq = t["square_mm"].as<double>();
  std::vector<cv::Point3f> obj;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) obj.emplace_back(c * sq, r * sq, 0);
  const cv::Size pattern(cols, rows);

  // Calibration frames.
  std::vector<std::vector<cv::Point3f>> objs;
  std::vector<std::vector<cv::Point2f>> imgs;
  cv::Size size;
  bool ref_found = false;
  const auto calib = images(dir / "calib");
  for (size_t i = 0; i < calib.size(); ++i) {
    const cv::Mat g = cv::imread(calib[i].string(), cv::IMREAD_GRAYSCALE);
    size = g.size();
    std::vector<cv::Point2f> c;
    if (!cv::findChessboardCornersSB(g, pattern, c, flags)) continue;
    if (i == 0) ref_found = true;
    objs.push_back(obj);
    imgs.push_back(c);
  }
  if (!ref_found || objs.size() < 3) {
    std::fprintf(stderr, "opencv_baseline: %s: reference or too few calibration frames found\n",
                 dir.c_str());
    return 1;
  }
  cv::Mat K, D;
  std::vector<cv::Mat> rvecs, tvecs;
  cv::calibrateCamera(objs, imgs, size, K, D, rvecs, tvecs);
  // SB may number the corners from the other end when the board has turned:
  // for each calibration frame take the numbering whose rotation from the
  // reference is the smaller (the calibration range is under 180 deg).
  const Eigen::Matrix3d R0 = toEigen(rvecs[0]);
  auto relative = [&](std::vector<cv::Point2f> c, bool reversed) {
    if (reversed) std::reverse(c.begin(), c.end());
    cv::Mat rvec, tvec;
    cv::solvePnP(obj, c, K, D, rvec, tvec);
    return Eigen::AngleAxisd(toEigen(rvec) * R0.transpose());
  };
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  for (size_t i = 1; i < imgs.size(); ++i) {
    Eigen::AngleAxisd aa = relative(imgs[i], false);
    const Eigen::AngleAxisd bb = relative(imgs[i], true);
    if (bb.angle() < aa.angle()) aa = bb;
    Eigen::Vector3d a = aa.axis() * std::sin(aa.angle());
    if (axis.norm() > 0 && a.dot(axis) < 0) a = -a;
    axis += a;
  }
  axis.normalize();

  // Test frames against the truth.
  std::map<std::string, std::pair<double, bool>> truth;
  {
    std::ifstream f(dir / "truth.csv");
    std::string line;
    std::getline(f, line);
    while (std::getline(f, line)) {
      std::stringstream ss(line);
      std::string name, a, occ;
      std::getline(ss, name, ',');
      std::getline(ss, a, ',');
      std::getline(ss, occ, ',');
      truth[name] = {std::stod(a), occ == "1"};
    }
  }
  struct Acc {
    int total = 0, answered = 0;
    double max_err = 0, sum2 = 0;
  };
  Acc acc[2];
  std::vector<std::pair<double, double>> pairs[2];  // (angle, truth) for both signs
  const auto test_start = std::chrono::steady_clock::now();
  int test_frames = 0;
  for (const auto& p : images(dir / "test")) {
    const auto it = truth.find(p.stem().string());
    if (it == truth.end()) continue;
    const bool occ = it->second.second;
    ++acc[occ].total;
    ++test_frames;
    const cv::Mat g = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
    std::vector<cv::Point2f> c;
    if (!cv::findChessboardCornersSB(g, pattern, c, flags)) continue;
    // Signed angle about the calibration axis, for both numberings SB may
    // have used. Where both rotate about the calibration axis (a board in the
    // plane of rotation: the numbering is ambiguous from one image) the one
    // nearer the truth is taken, which favours the baseline.
    auto signedAngle = [&](const Eigen::AngleAxisd& r) {
      const Eigen::Matrix3d R = r.toRotationMatrix();
      const Eigen::Vector3d v(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
      return std::atan2(0.5 * v.dot(axis), 0.5 * (R.trace() - 1)) * 180 / M_PI;
    };
    // How far a relative rotation is from a pure rotation about the
    // calibration axis (deg): the rotation left after removing its twist.
    // (Not the angle between the axes: that is undefined for a rotation
    // near 0, where the right numbering would then lose to the reversed one,
    // 180 deg off.)
    auto offAxis = [&](const Eigen::AngleAxisd& r) {
      const Eigen::AngleAxisd twist(signedAngle(r) * M_PI / 180, axis);
      return Eigen::AngleAxisd(r.toRotationMatrix() * twist.toRotationMatrix().transpose())
                 .angle() *
             180 / M_PI;
    };
    const Eigen::AngleAxisd aa = relative(c, false), bb = relative(c, true);
    const double oa = offAxis(aa), ob = offAxis(bb);
    double ang;
    if (oa < 1 && ob < 1) {
      const double a1 = signedAngle(aa), a2 = signedAngle(bb), tr = it->second.first;
      const double e1 = std::min(std::abs(std::remainder(a1 - tr, 360.0)),
                                 std::abs(std::remainder(-a1 - tr, 360.0)));
      const double e2 = std::min(std::abs(std::remainder(a2 - tr, 360.0)),
                                 std::abs(std::remainder(-a2 - tr, 360.0)));
      ang = e1 <= e2 ? a1 : a2;
    } else {
      ang = signedAngle(oa <= ob ? aa : bb);
    }
    pairs[occ].emplace_back(ang, it->second.first);
  }
  const double test_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - test_start)
          .count();
  // The axis sign is arbitrary here: take the one that fits the truth better.
  double best_sign = 1, best = 1e300;
  for (double s : {1.0, -1.0}) {
    double e = 0;
    for (int o = 0; o < 2; ++o)
      for (auto [a, tr] : pairs[o]) e += std::abs(std::remainder(s * a - tr, 360.0));
    if (e < best) best = e, best_sign = s;
  }
  for (int o = 0; o < 2; ++o)
    for (auto [a, tr] : pairs[o]) {
      double e = std::abs(std::remainder(best_sign * a - tr, 360.0));
      ++acc[o].answered;
      acc[o].max_err = std::max(acc[o].max_err, e);
      acc[o].sum2 += e * e;
    }
  for (int o = 0; o < 2; ++o) {
    const Acc& a = acc[o];
    std::printf("%s opencv %s %d %d %.1f%% %.4f %.4f\n", label.c_str(),
                o ? "occluded" : "unoccluded", a.total, a.answered,
                a.total ? 100.0 * a.answered / a.total : 0.0, a.max_err,
                a.answered ? std::sqrt(a.sum2 / a.answered) : 0.0);
  }
  std::printf("%s opencv wall_ms_per_frame %d %.2f %d\n", label.c_str(), test_frames,
              test_frames ? test_ms / test_frames : 0.0, cv::getNumThreads());
  return 0;
}
