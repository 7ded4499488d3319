// Planar calibration target (Dong 2015, sec. 4.A: all target points lie in z_t = 0).
//
// Checkerboard: `cols` x `rows` inner corners, pitch `square_mm`; point id =
// row * cols + col at (col * square_mm, row * square_mm, 0) in the target frame.
// The type field leaves room for a ChArUco board (ids from the markers) later:
// code that needs only point positions uses `point(id)` / `numPoints()`.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace gonio::vision {

struct Target {
  enum class Type { kCheckerboard };

  Type type = Type::kCheckerboard;
  int cols = 0;            // inner corners along x
  int rows = 0;            // inner corners along y
  double square_mm = 0.0;  // grid pitch d

  int numPoints() const { return cols * rows; }
  Eigen::Vector3d point(int id) const {
    return {(id % cols) * square_mm, (id / cols) * square_mm, 0.0};
  }
  std::vector<Eigen::Vector3d> points() const;
  // The smallest distance between two target points (Dong's d in tau_m = 0.1 d).
  double minSpacing() const { return square_mm; }

  // Relabelings of the point ids that map the grid onto itself (in-plane
  // rotations by 180 deg, and 90/270 deg for square grids, plus mirrored
  // numberings). A checkerboard detector can return any of them when the board
  // turns by more than 90 deg between frames. Each entry maps detector id ->
  // id under that relabeling; entry 0 is the identity. `proper[i]` is false
  // for mirrored numberings.
  struct Relabeling {
    std::vector<int> map;
    bool proper = true;
    const char* name = "";
  };
  std::vector<Relabeling> symmetries() const;

  // Returns an empty string when valid, otherwise what is wrong, in words.
  std::string validate() const;
};

}  // namespace gonio::vision
