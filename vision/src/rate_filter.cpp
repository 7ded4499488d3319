#include "gonio/vision/rate_filter.h"

#include <cmath>
#include <limits>

#include "gonio/vision/axis_model.h"

namespace gonio::vision {

std::string RateFilterOptions::validate() const {
  if (!(accel_noise_rad_s2 > 0)) return "accel_noise must be positive";
  if (!(reset_gap_s > 0)) return "reset_gap must be positive";
  if (!(gate_sigmas > 1)) return "gate_sigmas must be above 1";
  if (!(jump_rad > 0)) return "jump must be positive";
  if (min_updates < 2) return "min_updates must be at least 2 (one measurement gives no rate)";
  if (!(max_rate_sigma_rad_s > 0)) return "max_rate_sigma must be positive";
  return {};
}

void RateFilter::restart(double t, double z, double R) {
  if (state_ == 2) ++restarts_;
  state_ = 1;
  updates_ = 1;
  t_ = t;
  x_ = {z, 0};
  P_ << R, 0, 0, 1e4;  // rate unknown
}

void RateFilter::update(double t, double z, double sigma) {
  const double R = std::max(sigma * sigma, 1e-14);
  if (state_ == 0 || t - t_ > options_.reset_gap_s) {
    restart(t, z, R);
    return;
  }
  const double dt = std::max(t - t_, 1e-6);
  const double q = options_.accel_noise_rad_s2 * options_.accel_noise_rad_s2;
  Eigen::Matrix2d F;
  F << 1, dt, 0, 1;
  Eigen::Matrix2d Q;
  Q << q * dt * dt * dt / 3, q * dt * dt / 2, q * dt * dt / 2, q * dt;
  const Eigen::Vector2d xp = F * x_;
  const Eigen::Matrix2d Pp = F * P_ * F.transpose() + Q;
  // Innovation on the circle: the measurement's branch nearest the prediction.
  const double y = wrapAngle(z - xp[0]);
  const double S = Pp(0, 0) + R;
  // A jump the constant-velocity model cannot explain: the rate across it
  // would be nonsense, so the filter starts again (and the rate is unknown).
  if (state_ == 2 && y * y > options_.gate_sigmas * options_.gate_sigmas * S &&
      std::abs(y) > options_.jump_rad) {
    restart(t, z, R);
    return;
  }
  const Eigen::Vector2d K = Pp.col(0) / S;
  x_ = xp + K * y;
  x_[0] = wrapAngle(x_[0]);
  P_ = Pp - K * Pp.row(0);
  t_ = t;
  state_ = 2;
  if (updates_ < std::numeric_limits<int>::max()) ++updates_;
}

double RateFilter::angle(double t) const { return wrapAngle(x_[0] + x_[1] * (t - t_)); }

double RateFilter::rateSigma() const {
  if (state_ < 2) return std::numeric_limits<double>::infinity();
  return std::sqrt(std::max(0.0, P_(1, 1)));
}

bool RateFilter::converged() const {
  return state_ == 2 && updates_ >= options_.min_updates &&
         rateSigma() <= options_.max_rate_sigma_rad_s;
}

}  // namespace gonio::vision
