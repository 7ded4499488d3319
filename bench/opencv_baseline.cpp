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

struct Options {
  fs::path dir;
  std::string label;
  int flags = cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY;
};

// The command line; false (after a message) on a bad one.
bool parseArgs(int argc, char** argv, Options* opt) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: opencv_baseline SIM_DIR [--label NAME] [--sb-flags accurate|plain]\n");
    return false;
  }
  opt->dir = argv[1];
  opt->label = opt->dir.filename().string();
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string name = argv[i], val = argv[i + 1];
    if (name == "--label") {
      opt->label = val;
    } else if (name == "--sb-flags" && (val == "accurate" || val == "plain")) {
      if (val == "plain") opt->flags = 0;
    } else {
      std::fprintf(stderr, "opencv_baseline: unknown option or value: %s %s\n", name.c_str(),
                   val.c_str());
      return false;
    }
  }
  return true;
}

// The board of target.yaml: its corners in the board frame (mm), row by row.
struct Board {
  std::vector<cv::Point3f> obj;
  cv::Size pattern;
};

Board loadBoard(const fs::path& dir) {
  const YAML::Node t = YAML::LoadFile((dir / "target.yaml").string());
  const int cols = t["cols"].as<int>(), rows = t["rows"].as<int>();
  const double sq = t["square_mm"].as<double>();
  Board b;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) b.obj.emplace_back(c * sq, r * sq, 0);
  b.pattern = cv::Size(cols, rows);
  return b;
}

// The camera, the reference pose and the mean rotation axis of the calibration frames.
struct Calibration {
  cv::Mat K, D;
  Eigen::Matrix3d R0;
  Eigen::Vector3d axis;
};

// The rotation from the reference to the board seen with corners `c`, numbered
// as SB gave them or reversed.
Eigen::AngleAxisd relative(const Board& b, const Calibration& cal, std::vector<cv::Point2f> c,
                           bool reversed) {
  if (reversed) std::reverse(c.begin(), c.end());
  cv::Mat rvec, tvec;
  cv::solvePnP(b.obj, c, cal.K, cal.D, rvec, tvec);
  return Eigen::AngleAxisd(toEigen(rvec) * cal.R0.transpose());
}

// calibrateCamera on the calibration frames, then the mean axis; false (after
// a message) when the reference or too few frames were found.
bool calibrate(const Options& opt, const Board& b, Calibration* cal) {
  std::vector<std::vector<cv::Point3f>> objs;
  std::vector<std::vector<cv::Point2f>> imgs;
  cv::Size size;
  bool ref_found = false;
  const auto calib = images(opt.dir / "calib");
  for (size_t i = 0; i < calib.size(); ++i) {
    const cv::Mat g = cv::imread(calib[i].string(), cv::IMREAD_GRAYSCALE);
    size = g.size();
    std::vector<cv::Point2f> c;
    if (!cv::findChessboardCornersSB(g, b.pattern, c, opt.flags)) continue;
    if (i == 0) ref_found = true;
    objs.push_back(b.obj);
    imgs.push_back(c);
  }
  if (!ref_found || objs.size() < 3) {
    std::fprintf(stderr, "opencv_baseline: %s: reference or too few calibration frames found\n",
                 opt.dir.c_str());
    return false;
  }
  std::vector<cv::Mat> rvecs, tvecs;
  cv::calibrateCamera(objs, imgs, size, cal->K, cal->D, rvecs, tvecs);
  // SB may number the corners from the other end when the board has turned:
  // for each calibration frame take the numbering whose rotation from the
  // reference is the smaller (the calibration range is under 180 deg).
  cal->R0 = toEigen(rvecs[0]);
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  for (size_t i = 1; i < imgs.size(); ++i) {
    Eigen::AngleAxisd aa = relative(b, *cal, imgs[i], false);
    const Eigen::AngleAxisd bb = relative(b, *cal, imgs[i], true);
    if (bb.angle() < aa.angle()) aa = bb;
    Eigen::Vector3d a = aa.axis() * std::sin(aa.angle());
    if (axis.norm() > 0 && a.dot(axis) < 0) a = -a;
    axis += a;
  }
  axis.normalize();
  cal->axis = axis;
  return true;
}

// truth.csv: frame name -> (true angle in deg, occluded).
std::map<std::string, std::pair<double, bool>> readTruth(const fs::path& dir) {
  std::map<std::string, std::pair<double, bool>> truth;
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
  return truth;
}

// Signed angle of a relative rotation about the calibration axis (deg).
double signedAngle(const Eigen::AngleAxisd& r, const Eigen::Vector3d& axis) {
  const Eigen::Matrix3d R = r.toRotationMatrix();
  const Eigen::Vector3d v(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  return std::atan2(0.5 * v.dot(axis), 0.5 * (R.trace() - 1)) * 180 / M_PI;
}

// How far a relative rotation is from a pure rotation about the
// calibration axis (deg): the rotation left after removing its twist.
// (Not the angle between the axes: that is undefined for a rotation
// near 0, where the right numbering would then lose to the reversed one,
// 180 deg off.)
double offAxis(const Eigen::AngleAxisd& r, const Eigen::Vector3d& axis) {
  const Eigen::AngleAxisd twist(signedAngle(r, axis) * M_PI / 180, axis);
  return Eigen::AngleAxisd(r.toRotationMatrix() * twist.toRotationMatrix().transpose()).angle() *
         180 / M_PI;
}

// Signed angle about the calibration axis of one test frame, for both
// numberings SB may have used. Where both rotate about the calibration axis (a
// board in the plane of rotation: the numbering is ambiguous from one image)
// the one nearer the truth `tr` is taken, which favours the baseline.
double testAngle(const Board& b, const Calibration& cal, const std::vector<cv::Point2f>& c,
                 double tr) {
  const Eigen::AngleAxisd aa = relative(b, cal, c, false), bb = relative(b, cal, c, true);
  const double oa = offAxis(aa, cal.axis), ob = offAxis(bb, cal.axis);
  if (oa < 1 && ob < 1) {
    const double a1 = signedAngle(aa, cal.axis), a2 = signedAngle(bb, cal.axis);
    const double e1 = std::min(std::abs(std::remainder(a1 - tr, 360.0)),
                               std::abs(std::remainder(-a1 - tr, 360.0)));
    const double e2 = std::min(std::abs(std::remainder(a2 - tr, 360.0)),
                               std::abs(std::remainder(-a2 - tr, 360.0)));
    return e1 <= e2 ? a1 : a2;
  }
  return signedAngle(oa <= ob ? aa : bb, cal.axis);
}

struct Acc {
  int total = 0, answered = 0;
  double max_err = 0, sum2 = 0;
};

// The test stage, timed: per class (unoccluded, occluded) the frames and the
// (angle, truth) pairs of those SB found.
struct TestRun {
  Acc acc[2];
  std::vector<std::pair<double, double>> pairs[2];
  int frames = 0;
  double ms = 0;
};

TestRun measureTests(const Options& opt, const Board& b, const Calibration& cal) {
  const auto truth = readTruth(opt.dir);
  TestRun run;
  const auto test_start = std::chrono::steady_clock::now();
  for (const auto& p : images(opt.dir / "test")) {
    const auto it = truth.find(p.stem().string());
    if (it == truth.end()) continue;
    const bool occ = it->second.second;
    ++run.acc[occ].total;
    ++run.frames;
    const cv::Mat g = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
    std::vector<cv::Point2f> c;
    if (!cv::findChessboardCornersSB(g, b.pattern, c, opt.flags)) continue;
    run.pairs[occ].emplace_back(testAngle(b, cal, c, it->second.first), it->second.first);
  }
  run.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - test_start)
               .count();
  return run;
}

// The errors against the truth, with the axis sign that fits the truth
// better (the sign is arbitrary here).
void score(TestRun* run) {
  double best_sign = 1, best = 1e300;
  for (double s : {1.0, -1.0}) {
    double e = 0;
    for (int o = 0; o < 2; ++o)
      for (auto [a, tr] : run->pairs[o]) e += std::abs(std::remainder(s * a - tr, 360.0));
    if (e < best) best = e, best_sign = s;
  }
  for (int o = 0; o < 2; ++o)
    for (auto [a, tr] : run->pairs[o]) {
      double e = std::abs(std::remainder(best_sign * a - tr, 360.0));
      Acc& acc = run->acc[o];
      ++acc.answered;
      acc.max_err = std::max(acc.max_err, e);
      acc.sum2 += e * e;
    }
}

void printRows(const std::string& label, const TestRun& run) {
  for (int o = 0; o < 2; ++o) {
    const Acc& a = run.acc[o];
    std::printf("%s opencv %s %d %d %.1f%% %.4f %.4f\n", label.c_str(),
                o ? "occluded" : "unoccluded", a.total, a.answered,
                a.total ? 100.0 * a.answered / a.total : 0.0, a.max_err,
                a.answered ? std::sqrt(a.sum2 / a.answered) : 0.0);
  }
  std::printf("%s opencv wall_ms_per_frame %d %.2f %d\n", label.c_str(), run.frames,
              run.frames ? run.ms / run.frames : 0.0, cv::getNumThreads());
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  if (!parseArgs(argc, argv, &opt)) return 2;
  const Board board = loadBoard(opt.dir);
  Calibration cal;
  if (!calibrate(opt, board, &cal)) return 1;
  TestRun run = measureTests(opt, board, cal);
  score(&run);
  printRows(opt.label, run);
  return 0;
}
