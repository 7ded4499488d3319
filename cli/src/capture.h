// The pieces of `gonio capture` (private to cli/src): what a frame shows of
// the board, what the saved frames have covered so far (image coverage, the
// angle range of an axis sequence, how far the board moved since the last
// saved frame), and the output folder the frames are saved to.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "gonio/io/result.h"
#include "gonio/vision/camera_model.h"
#include "gonio/vision/target.h"

namespace gonio::cli {

// The board in one frame: found (every corner, labeled) or not, with the
// number of corners seen either way.
struct BoardView {
  bool found = false;
  int corners = 0;
  std::string why;  // not found: the detector's reason
  std::vector<int> ids;
  std::vector<Eigen::Vector2d> uv;
};

BoardView detectBoard(const cv::Mat& gray, const vision::Target& target);

// Mean corner displacement (px) from one view of the whole board to another,
// the least over the board's renumberings; nullopt unless both show it.
std::optional<double> boardDisplacementPx(const vision::Target& target, const BoardView& from,
                                          const BoardView& to);

// What the saved views have covered. The rotation of a view is its board
// pose's rotation from the first saved view's (solvePnP with the given
// intrinsics, or without them with a pinhole whose focal length is estimated
// from the views' homographies, Zhang 2000 with the principal point at the
// image centre: an approximation for feedback). Rotations and displacements
// are taken over the board's symmetries (a detector may number the corners
// from either end), so they are those modulo the board's symmetry.
class CaptureCoverage {
 public:
  CaptureCoverage(const vision::Target& target, int width, int height,
                  std::optional<vision::CameraIntrinsics> intrinsics);
  void addSaved(const BoardView& view);
  int saved() const { return static_cast<int>(saved_.size()); }
  // Fraction of the kGridCols x kGridRows cells of the image holding a corner
  // of a saved view.
  double coverage() const;
  // Largest rotation (deg) of a saved view from the first one.
  double angleRangeDeg() const { return range_deg_; }
  // Rotation (deg) of `view` from the first / the last saved view; nullopt
  // when none is saved yet or the pose cannot be found.
  std::optional<double> angleFromFirstDeg(const BoardView& view) const;
  std::optional<double> angleFromLastDeg(const BoardView& view) const;
  // Mean corner displacement (px) of `view` from the last saved view.
  std::optional<double> displacementFromLastPx(const BoardView& view) const;
  bool approximate() const { return !intrinsics_; }

  static constexpr int kGridCols = 16, kGridRows = 12;

 private:
  std::optional<Eigen::Matrix3d> rotation(const BoardView& view) const;
  std::optional<double> angleBetweenDeg(const BoardView& from, const BoardView& to) const;
  vision::CameraIntrinsics camera() const;  // the given intrinsics or the estimate
  void estimateFocal();

  vision::Target target_;
  int width_, height_;
  std::optional<vision::CameraIntrinsics> intrinsics_;
  double focal_px_;
  std::vector<BoardView> saved_;
  std::vector<bool> cells_;
  double range_deg_ = 0;
};

// The folder frames are saved to: c00000.png, c00001.png, ... (names that sort
// in capture order; the first is `calibrate axis`'s reference). A folder that
// holds anything is refused unless `append`, which continues after its last
// frame and refuses files that are not frames of a capture (their names would
// not sort into the sequence). A missing folder is created (its parent must
// exist); removeIfUnused removes it again when the capture saved nothing.
struct CaptureFolder {
  std::string dir;
  int next_index = 0;
  bool created = false;  // by prepareCaptureFolder (removed again if nothing is saved)
};
constexpr int kMaxCaptureFrames = 100000;
io::Result<CaptureFolder> prepareCaptureFolder(const std::string& dir, bool append);
void removeIfUnused(const CaptureFolder& folder);
std::string captureFrameName(int index);
// Saves `gray` as PNG, atomically (never a partial file, never a lost one).
io::Status saveCaptureFrame(const CaptureFolder& folder, int index, const cv::Mat& gray);

}  // namespace gonio::cli
