// Angle units. Code computes in radians; degrees appear only at the edges (config,
// files, reports) and in tests, written as `30 * kDeg` and `theta * kRadToDeg`.
#pragma once

#include <numbers>

namespace gonio::base {

// One degree in radians (the same double as M_PI / 180.0).
inline constexpr double kDeg = std::numbers::pi / 180.0;
// Degrees in one radian (the same double as 180.0 / M_PI).
inline constexpr double kRadToDeg = 180.0 / std::numbers::pi;

}  // namespace gonio::base
