#include "gonio/vision/target.h"

#include <cmath>

namespace gonio::vision {

std::vector<Eigen::Vector3d> Target::points() const {
  std::vector<Eigen::Vector3d> p;
  p.reserve(numPoints());
  for (int i = 0; i < numPoints(); ++i) p.push_back(point(i));
  return p;
}

std::vector<Target::Relabeling> Target::symmetries() const {
  std::vector<Relabeling> out;
  auto add = [&](const char* name, bool proper, auto&& f) {
    Relabeling r;
    r.name = name;
    r.proper = proper;
    r.map.resize(numPoints());
    for (int row = 0; row < rows; ++row)
      for (int col = 0; col < cols; ++col) {
        auto [c2, r2] = f(col, row);
        r.map[row * cols + col] = r2 * cols + c2;
      }
    out.push_back(std::move(r));
  };
  const int C = cols - 1, R = rows - 1;
  add("identity", true, [](int c, int r) { return std::pair{c, r}; });
  add("rotated 180 deg", true, [&](int c, int r) { return std::pair{C - c, R - r}; });
  add("mirrored in x", false, [&](int c, int r) { return std::pair{C - c, r}; });
  add("mirrored in y", false, [&](int c, int r) { return std::pair{c, R - r}; });
  if (cols == rows) {
    add("rotated 90 deg", true, [&](int c, int r) { return std::pair{R - r, c}; });
    add("rotated 270 deg", true, [&](int c, int r) { return std::pair{r, C - c}; });
    add("transposed", false, [&](int c, int r) { return std::pair{r, c}; });
    add("anti-transposed", false, [&](int c, int r) { return std::pair{R - r, C - c}; });
  }
  return out;
}

std::string Target::validate() const {
  if (cols < 2 || rows < 2)
    return "a checkerboard needs at least 2 x 2 inner corners (cols, rows), got " +
           std::to_string(cols) + " x " + std::to_string(rows);
  if (cols > 200 || rows > 200) return "cols and rows must be at most 200";
  if (!(square_mm > 0) || !std::isfinite(square_mm))
    return "square_mm must be a positive number of millimetres";
  return {};
}

}  // namespace gonio::vision
