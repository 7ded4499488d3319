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
};

// "none", "huber", "cauchy", "welsch" (case-sensitive). nullopt if unknown.
std::optional<RobustLossType> parseRobustLossType(const std::string& name);
const char* robustLossName(RobustLossType type);

// A new Ceres loss for the residual norm of one 2-D observation, or nullptr
// for kNone (plain least squares). Ceres takes ownership when added to a problem.
ceres::LossFunction* makeLossFunction(const RobustLossOptions& options);

// Weight w(r) = rho'(r^2) the loss gives an observation with residual norm r_px
// (1 for an inlier, < 1 when down-weighted); used to report down-weighted observations.
double robustWeight(const RobustLossOptions& options, double r_px);

}  // namespace gonio::vision
