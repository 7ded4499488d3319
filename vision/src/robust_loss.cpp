#include "gonio/vision/robust_loss.h"

#include <cmath>

namespace gonio::vision {
namespace {

// Welsch loss in Ceres' convention: s = |r|^2 is the squared residual norm,
// the cost of a residual block is 1/2 rho(s), and rho(s) ~ s for small s.
//   rho(s)   = c^2 (1 - exp(-s / c^2))
//   rho'(s)  = exp(-s / c^2)            (the weight, Li 2014 eq. 4.35)
//   rho''(s) = -exp(-s / c^2) / c^2
// Li 2014 eq. 4.33 writes c^2/2 (1 - exp(-s/c^2)), which is the block cost
// 1/2 rho(s) above; its eq. 4.37 (-2/c^2 exp(.)) carries an extra factor 2 from
// differentiating with respect to r rather than s. We follow Ceres' convention,
// so rho'' here is d rho' / d s. rho'' < 0 (re-descending): Ceres' corrector
// then falls back to scaling by sqrt(rho'), which is what we want.
class WelschLoss final : public ceres::LossFunction {
 public:
  explicit WelschLoss(double c) : c2_(c * c), inv_c2_(1.0 / (c * c)) {}
  void Evaluate(double s, double rho[3]) const override {
    const double e = std::exp(-s * inv_c2_);
    rho[0] = c2_ * (1.0 - e);
    rho[1] = e;
    rho[2] = -e * inv_c2_;
  }

 private:
  const double c2_;
  const double inv_c2_;
};

bool validScale(double c) { return std::isfinite(c) && c > 0; }

}  // namespace

std::string RobustLossOptions::validate() const {
  if (type == RobustLossType::kNone) return {};
  if (!validScale(scale_px))
    return std::string("the ") + robustLossName(type) +
           " loss needs a positive scale in pixels (loss scale_px), got " +
           std::to_string(scale_px);
  return {};
}

std::optional<RobustLossType> parseRobustLossType(const std::string& name) {
  if (name == "none") return RobustLossType::kNone;
  if (name == "huber") return RobustLossType::kHuber;
  if (name == "cauchy") return RobustLossType::kCauchy;
  if (name == "welsch") return RobustLossType::kWelsch;
  return std::nullopt;
}

const char* robustLossName(RobustLossType type) {
  switch (type) {
    case RobustLossType::kNone:
      return "none";
    case RobustLossType::kHuber:
      return "huber";
    case RobustLossType::kCauchy:
      return "cauchy";
    case RobustLossType::kWelsch:
      return "welsch";
  }
  return "unknown";
}

ceres::LossFunction* makeLossFunction(const RobustLossOptions& options) {
  if (options.type == RobustLossType::kNone || !validScale(options.scale_px)) return nullptr;
  const double c = options.scale_px;
  switch (options.type) {
    // Ceres: rho(s) = s for s <= c^2, 2 c sqrt(s) - c^2 beyond.
    case RobustLossType::kHuber:
      return new ceres::HuberLoss(c);
    // Ceres: rho(s) = c^2 log(1 + s / c^2); Li 2014 eq. 4.28 (its eqs. 4.29-4.32
    // carry a 1/ln(10) from a base-10 log that eq. 4.28 does not have; the
    // natural log keeps rho'(0) = 1, i.e. inliers weigh as in least squares).
    case RobustLossType::kCauchy:
      return new ceres::CauchyLoss(c);
    case RobustLossType::kWelsch:
      return new WelschLoss(c);
    case RobustLossType::kNone:
      break;
  }
  return nullptr;
}

double robustWeight(const RobustLossOptions& options, double r_px) {
  if (options.type == RobustLossType::kNone || !validScale(options.scale_px)) return 1.0;
  const double c = options.scale_px;
  const double s = r_px * r_px;
  switch (options.type) {
    case RobustLossType::kHuber:
      return std::abs(r_px) <= c ? 1.0 : c / std::abs(r_px);
    case RobustLossType::kCauchy:
      return 1.0 / (1.0 + s / (c * c));
    case RobustLossType::kWelsch:
      return std::exp(-s / (c * c));
    case RobustLossType::kNone:
      break;
  }
  return 1.0;
}

}  // namespace gonio::vision
