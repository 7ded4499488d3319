// Checkerboard corner detection.
//  - detectBoardLabeled: the whole board, labeled (calibration images).
//  - detectCorners: unlabeled sub-pixel X-corners (measurement images); works
//    with part of the board occluded or outside the image; may return
//    spurious points. No ids: Dong 2015 Algorithm 1 does the matching.
//  - refineCorners: sub-pixel refinement at predicted positions (tracking).
// All three share one sub-pixel method: the stationary point of the Gaussian-
// smoothed image, found by iterated weighted quadratic fits over a window
// re-centred (bilinear resampling) on the estimate. A checkerboard corner is
// point-symmetric for any angle between its edges, so smoothing, the pixel
// footprint and the bilinear resampling error (all even about the corner) leave
// the fixed point on the true corner; only edge curvature (lens distortion,
// perspective) over the window biases it.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "gonio/vision/target.h"

namespace gonio::vision {

struct LabeledBoard {
  std::vector<int> ids;             // target point ids, all of them when found
  std::vector<Eigen::Vector2d> uv;  // pixels
};

// `gray` is CV_8UC1. On failure returns nullopt and says why in `why`.
std::optional<LabeledBoard> detectBoardLabeled(const cv::Mat& gray, const Target& target,
                                               std::string* why = nullptr);

struct CornerDetectorOptions {
  // Smallest expected corner spacing in the image. Set it as large as the views allow:
  // it sizes the validation rings, and on cluttered real scenes (opencv-left photos)
  // 6 px lets ~100 X-like clutter points per frame through, 10 px ~8 (true corners: same).
  double min_spacing_px = 6;
  double min_contrast = 12;  // grey levels between dark and bright squares
  int max_corners = 2000;    // bound on the output
  // Additions (defaults measured in bench/corner_accuracy.cpp):
  double smoothing_sigma_px = 1.2;  // Gaussian pre-smoothing for response and refinement
  // Largest saddle-fit window half-size h (window (2h+1)^2 px). Each corner gets
  // h = 0.2 x the distance to its nearest neighbouring corner (detected or predicted),
  // at least 0.45 x min_spacing_px, at most this; larger windows average more noise.
  int refine_half_window_px = 5;
  std::string validate() const;  // empty when valid, otherwise what is wrong
};

struct Corner {
  Eigen::Vector2d uv;   // pixels, sub-pixel
  double strength = 0;  // detector response (larger = clearer corner)
};

std::vector<Corner> detectCorners(const cv::Mat& gray, const CornerDetectorOptions& options = {});

// Refines each predicted position within +-radius_px; `ok[k]` false where no
// corner was found there. Output has the same size as `predicted_uv`.
// `ok` may be null. Uses CornerDetectorOptions{} for contrast and smoothing.
std::vector<Eigen::Vector2d> refineCorners(const cv::Mat& gray,
                                           const std::vector<Eigen::Vector2d>& predicted_uv,
                                           double radius_px, std::vector<bool>* ok);
// The same with explicit options.
std::vector<Eigen::Vector2d> refineCorners(const cv::Mat& gray,
                                           const std::vector<Eigen::Vector2d>& predicted_uv,
                                           double radius_px, std::vector<bool>* ok,
                                           const CornerDetectorOptions& options);

}  // namespace gonio::vision
