// Synthetic scene renderer for tests, benchmarks and `gonio simulate`:
// anti-aliased images of a printed checkerboard through the full camera model
// (distortion included), with blur, noise, exposure and occluders, plus the
// exact projections of every target point. Deterministic for a given seed.
//
// Board: inner corner (col, row) at (col, row) * square_mm in the target frame;
// the (cols+1) x (rows+1) squares span x in [-square, cols*square], y in
// [-square, rows*square]; the square whose top-left corner is (-square, -square)
// is black, colours alternate. White paper extends margin_squares beyond that.
// The printed side faces -z_t: it is seen when the camera centre lies at z_t < 0
// (OpenCV's usual pose: board in front, z_t pointing away from the camera).
// Seen from behind, the board is a plain panel of back_grey and no point is visible.
// Pixel convention: pixel (x, y) covers [x-0.5, x+0.5] x [y-0.5, y+0.5] (OpenCV).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "gonio/vision/camera_model.h"
#include "gonio/vision/target.h"

namespace gonio::vision {

// An opaque shape drawn over the scene, in pixel coordinates.
struct Occluder {
  std::vector<Eigen::Vector2d> polygon_px;  // convex or not, >= 3 vertices
  double grey = 60;                         // 0..255 before exposure/noise
};

struct RenderOptions {
  double blur_sigma_px = 0.7;           // Gaussian optical blur
  double noise_sigma_grey = 1.0;        // additive Gaussian noise, grey levels (of 255)
  double exposure = 1.0;                // multiplies the radiance (0.5 dark, 1.5 bright)
  double black_grey = 30;               // print black at exposure 1
  double white_grey = 220;              // print white at exposure 1
  double background_grey = 110;         // wall behind the board (mean)
  double background_texture_grey = 12;  // amplitude of the wall's smooth blotches; 0 = flat
  double back_grey = 95;                // the board's back side, seen when it faces away
  double margin_squares = 1.0;          // white paper border around the squares
  int supersample = 4;                  // per axis
  std::vector<Occluder> occluders;
  std::uint64_t seed = 1;
};

struct RenderedFrame {
  cv::Mat image;  // CV_8UC1, camera.width x camera.height
  // Exact projection of every target point (index = id); `visible[id]` is false
  // where the point falls outside the image or under an occluder.
  std::vector<Eigen::Vector2d> truth_uv;
  std::vector<bool> visible;
};

RenderedFrame renderTarget(const CameraIntrinsics& camera, const Target& target,
                           const Eigen::Isometry3d& cam_from_target,
                           const RenderOptions& options = {});

// A random occluder covering roughly `fraction` of the board's image area,
// placed over part of the board (a hand, a clamp, a cable).
Occluder randomOccluder(const std::vector<Eigen::Vector2d>& board_uv, double fraction,
                        std::uint64_t seed);

}  // namespace gonio::vision
