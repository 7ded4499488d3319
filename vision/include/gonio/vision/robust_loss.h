// Robust M-estimators for the bundle adjustments (Li 2014, sec. 4.3:
// Cauchy eqs. 4.29-4.32, Welsch eqs. 4.33-4.37), scale c in pixels.
#pragma once

#include <ceres/loss_function.h>

#include <memory>
#include <optional>
#include <string>

namespace gonio::vision {

enum class RobustLossType { kNone, kHuber, kCauchy, kWelsch };

struct RobustLossOptions {
  RobustLossType type = RobustLossType::kNone;
  double scale_px = 1.0;  // c: residuals (in pixels) around c start to be down-weighted
  // Empty when valid, otherwise what is wrong, in words (scale must be > 0 and
  // finite unless type is kNone).
  std::string validate() const;
};

// "none", "huber", "cauchy", "welsch" (case-sensitive). nullopt if unknown.
std::optional<RobustLossType> parseRobustLossType(const std::string& name);
const char* robustLossName(RobustLossType type);

// A new Ceres loss for the residual norm of one 2-D observation, or nullptr
// for kNone (plain least squares) and for options that fail validate().
// Ceres takes ownership when added to a problem.
// Convention (Ceres): s = |r|^2, block cost 1/2 rho(s), rho'(0) = 1.
//   huber:  rho = s (s <= c^2), 2 c sqrt(s) - c^2 beyond
//   cauchy: rho = c^2 log(1 + s / c^2)            (Li 2014 eq. 4.28)
//   welsch: rho = c^2 (1 - exp(-s / c^2))         (Li 2014 eq. 4.33)
ceres::LossFunction* makeLossFunction(const RobustLossOptions& options);

// Weight w(r) = rho'(r^2) the loss gives an observation with residual norm r_px
// (1 for an inlier, < 1 when down-weighted); used to report down-weighted observations.
// At r = c: huber 1, cauchy 0.5, welsch exp(-1) = 0.37.
double robustWeight(const RobustLossOptions& options, double r_px);

}  // namespace gonio::vision
