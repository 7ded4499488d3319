// The pieces of `gonio capture` (capture.h).
#include "capture.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>

#include "gonio/base/units.h"
#include "gonio/io/atomic_file.h"
#include "gonio/vision/axis_model.h"
#include "gonio/vision/corner_detect.h"

namespace gonio::cli {

namespace {

namespace fs = std::filesystem;
using base::kRadToDeg;

// The board's points by id (NaN where the view has none).
std::vector<Eigen::Vector2d> byId(const BoardView& v, int n) {
  const double nan = std::nan("");
  std::vector<Eigen::Vector2d> uv(n, Eigen::Vector2d(nan, nan));
  for (size_t k = 0; k < v.ids.size(); ++k)
    if (v.ids[k] >= 0 && v.ids[k] < n) uv[v.ids[k]] = v.uv[k];
  return uv;
}

// Rotations of the board frame that map the grid onto itself: the relabelings
// a detector may give (mirrored numberings are the board turned over, a
// rotation by 180 deg about an in-plane axis, since every point has z = 0).
std::vector<Eigen::Matrix3d> boardSymmetryRotations(const vision::Target& t) {
  std::vector<Eigen::Matrix3d> out;
  const int quarter_steps = t.cols == t.rows ? 1 : 2;
  const Eigen::Matrix3d flip = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).matrix();
  for (int k = 0; k < 4; k += quarter_steps) {
    const Eigen::Matrix3d rz = vision::Rz(k * M_PI / 2);
    out.push_back(rz);
    out.push_back(rz * flip);
  }
  return out;
}

double rotationAngleDeg(const Eigen::Matrix3d& R) {
  const double c = std::clamp((R.trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * kRadToDeg;
}

// 1/f^2 from one board-to-image homography (image centred on the principal
// point), least squares over its two constraints h1'Wh2 = 0 and
// h1'Wh1 = h2'Wh2 with W = diag(1/f^2, 1/f^2, 1): accumulates sum(a*b), sum(a*a).
void addFocalConstraints(const cv::Mat& H, double* ab, double* aa) {
  cv::Mat h;
  cv::normalize(H, h);
  auto e = [&](int r, int c) { return h.at<double>(r, c); };
  const double a1 = e(0, 0) * e(0, 1) + e(1, 0) * e(1, 1), b1 = e(2, 0) * e(2, 1);
  const double a2 = e(0, 0) * e(0, 0) + e(1, 0) * e(1, 0) - e(0, 1) * e(0, 1) - e(1, 1) * e(1, 1);
  const double b2 = e(2, 0) * e(2, 0) - e(2, 1) * e(2, 1);
  *ab += a1 * b1 + a2 * b2;
  *aa += a1 * a1 + a2 * a2;
}

}  // namespace

BoardView detectBoard(const cv::Mat& gray, const vision::Target& target) {
  BoardView v;
  auto board = vision::detectBoardLabeled(gray, target, &v.why);
  if (board) {
    v.found = true;
    v.corners = static_cast<int>(board->uv.size());
    v.ids = std::move(board->ids);
    v.uv = std::move(board->uv);
    return v;
  }
  // How many corners are in view helps aim the camera (part of the board out
  // of the image, too far, too blurred).
  v.corners = static_cast<int>(vision::detectCorners(gray).size());
  return v;
}

CaptureCoverage::CaptureCoverage(const vision::Target& target, int width, int height,
                                 std::optional<vision::CameraIntrinsics> intrinsics)
    : target_(target),
      width_(width),
      height_(height),
      intrinsics_(std::move(intrinsics)),
      focal_px_(std::max(width, height)),
      cells_(kGridCols * kGridRows, false) {}

void CaptureCoverage::addSaved(const BoardView& view) {
  if (!view.found) return;
  for (const auto& p : view.uv) {
    const int cx = std::clamp(static_cast<int>(p.x() * kGridCols / width_), 0, kGridCols - 1);
    const int cy = std::clamp(static_cast<int>(p.y() * kGridRows / height_), 0, kGridRows - 1);
    cells_[cy * kGridCols + cx] = true;
  }
  saved_.push_back(view);
  if (!intrinsics_) estimateFocal();
  if (auto a = angleFromFirstDeg(view)) range_deg_ = std::max(range_deg_, *a);
}

double CaptureCoverage::coverage() const {
  return static_cast<double>(std::count(cells_.begin(), cells_.end(), true)) / cells_.size();
}

void CaptureCoverage::estimateFocal() {
  double ab = 0, aa = 0;
  for (const BoardView& v : saved_) {
    std::vector<cv::Point2d> board, image;
    for (size_t k = 0; k < v.ids.size(); ++k) {
      const Eigen::Vector3d X = target_.point(v.ids[k]);
      board.emplace_back(X.x(), X.y());
      image.emplace_back(v.uv[k].x() - width_ / 2.0, v.uv[k].y() - height_ / 2.0);
    }
    const cv::Mat H = cv::findHomography(board, image);
    if (!H.empty()) addFocalConstraints(H, &ab, &aa);
  }
  // W = 1/f^2 must be positive; views nearly facing the camera say nothing
  // (then the default, the image's larger side, stays).
  const double w = aa > 0 ? -ab / aa : 0;
  const double side = std::max(width_, height_);
  if (w > 0 && std::isfinite(w)) focal_px_ = std::clamp(1 / std::sqrt(w), 0.2 * side, 20.0 * side);
}

vision::CameraIntrinsics CaptureCoverage::camera() const {
  if (intrinsics_) return *intrinsics_;
  vision::CameraIntrinsics c;
  c.width = width_;
  c.height = height_;
  c.fx = c.fy = focal_px_;
  c.cx = width_ / 2.0;
  c.cy = height_ / 2.0;
  return c;
}

std::optional<Eigen::Matrix3d> CaptureCoverage::rotation(const BoardView& view) const {
  if (!view.found || view.ids.size() < 4) return std::nullopt;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (size_t k = 0; k < view.ids.size(); ++k) {
    const Eigen::Vector3d X = target_.point(view.ids[k]);
    object.emplace_back(X.x(), X.y(), X.z());
    image.emplace_back(view.uv[k].x(), view.uv[k].y());
  }
  const vision::CameraIntrinsics c = camera();
  const cv::Mat K = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  const cv::Mat dist =
      (cv::Mat_<double>(1, 5) << c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4]);
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(object, image, K, dist, rvec, tvec, false, cv::SOLVEPNP_IPPE))
    return std::nullopt;
  return vision::rotationFromRvec({rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)});
}

std::optional<double> CaptureCoverage::angleBetweenDeg(const BoardView& from,
                                                       const BoardView& to) const {
  const auto r0 = rotation(from), r = rotation(to);
  if (!r0 || !r) return std::nullopt;
  double best = 180;
  for (const Eigen::Matrix3d& s : boardSymmetryRotations(target_))
    best = std::min(best, rotationAngleDeg(*r * s * r0->transpose()));
  return best;
}

std::optional<double> CaptureCoverage::angleFromFirstDeg(const BoardView& view) const {
  if (saved_.empty()) return std::nullopt;
  return angleBetweenDeg(saved_.front(), view);
}

std::optional<double> CaptureCoverage::angleFromLastDeg(const BoardView& view) const {
  if (saved_.empty()) return std::nullopt;
  return angleBetweenDeg(saved_.back(), view);
}

std::optional<double> boardDisplacementPx(const vision::Target& target, const BoardView& from,
                                          const BoardView& to) {
  if (!from.found || !to.found) return std::nullopt;
  const int n = target.numPoints();
  const auto a = byId(from, n), b = byId(to, n);
  std::optional<double> best;
  for (const auto& r : target.symmetries()) {
    double sum = 0;
    int count = 0;
    for (int id = 0; id < n; ++id) {
      const Eigen::Vector2d d = b[id] - a[r.map[id]];
      if (d.allFinite()) {
        sum += d.norm();
        ++count;
      }
    }
    if (count > 0 && (!best || sum / count < *best)) best = sum / count;
  }
  return best;
}

std::optional<double> CaptureCoverage::displacementFromLastPx(const BoardView& view) const {
  if (saved_.empty()) return std::nullopt;
  return boardDisplacementPx(target_, saved_.back(), view);
}

// --- the output folder -------------------------------------------------------

std::string captureFrameName(int index) {
  char b[32];
  std::snprintf(b, sizeof b, "c%05d.png", index);
  return b;
}

io::Result<CaptureFolder> prepareCaptureFolder(const std::string& dir, bool append) {
  std::error_code ec;
  CaptureFolder f{dir, 0};
  if (!fs::exists(dir, ec)) {
    if (!fs::create_directory(dir, ec))
      return io::Error{dir + ": cannot create the folder: " + ec.message()};
    f.created = true;
  } else if (!fs::is_directory(dir, ec)) {
    return io::Error{dir + ": not a folder"};
  }
  if (::access(dir.c_str(), W_OK) != 0) return io::Error{dir + ": folder is not writable"};
  static const std::regex kFrame("c([0-9]{5})\\.png");
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    std::smatch m;
    if (!append)
      return io::Error{dir + ": folder is not empty (holds " + name +
                       "); give an empty or new folder, or --append to add to a capture"};
    if (!std::regex_match(name, m, kFrame))
      return io::Error{dir + ": --append: " + name +
                       " is not a frame of a capture (cNNNNN.png); the frames would not sort "
                       "into one sequence"};
    f.next_index = std::max(f.next_index, std::stoi(m[1].str()) + 1);
  }
  if (ec) return io::Error{dir + ": cannot list: " + ec.message()};
  return f;
}

void removeIfUnused(const CaptureFolder& folder) {
  std::error_code ec;
  if (folder.created && fs::is_empty(folder.dir, ec)) fs::remove(folder.dir, ec);
}

io::Status saveCaptureFrame(const CaptureFolder& folder, int index, const cv::Mat& gray) {
  const std::string path = (fs::path(folder.dir) / captureFrameName(index)).string();
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", gray, png)) return io::Error{path + ": cannot encode the frame as PNG"};
  return io::writeFileAtomically(path, std::string(png.begin(), png.end()));
}

}  // namespace gonio::cli
