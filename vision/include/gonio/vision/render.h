// Synthetic scene renderer for tests, benchmarks and `gonio simulate`:
// anti-aliased images of a printed checkerboard through the full camera model
// (distortion included), with blur, noise, exposure and occluders, plus the
// exact projections of every target point. Deterministic for a given seed.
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
  double blur_sigma_px = 0.7;      // Gaussian optical blur
  double noise_sigma_grey = 1.0;   // additive Gaussian noise, grey levels (of 255)
  double exposure = 1.0;           // multiplies the radiance (0.5 dark, 1.5 bright)
  double black_grey = 30;          // print black at exposure 1
  double white_grey = 220;         // print white at exposure 1
  double background_grey = 110;    // wall behind the board
  double margin_squares = 1.0;     // white paper border around the squares
  int supersample = 4;             // per axis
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
