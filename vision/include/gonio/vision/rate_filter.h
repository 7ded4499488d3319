// Angle and angular rate from a stream of angle measurements: a constant-
// velocity Kalman filter (state [theta, omega]) driven by white angular
// acceleration of spectral density q, measurement variance sigma^2 per
// answer. Frame differencing (Molina Saqui 2020, eq. 4.11) has rate noise
// sqrt(2) sigma fps; this filter trades a little lag for far less noise.
// Pure: the caller passes the times. Radians and seconds inside.
#pragma once

#include <Eigen/Core>
#include <string>

namespace gonio::vision {

struct RateFilterOptions {
  // sqrt(q), rad/s^2/sqrt(Hz): lower = less rate noise, more lag on accelerations.
  double accel_noise_rad_s2 = 0.0175;  // 1 deg/s^2/sqrt(Hz) (bench/README.md: goniod)
  double reset_gap_s = 1.0;         // no measurement for longer than this: restart from the next one
  // An innovation beyond both of these is a jump (tare, a bump of the
  // tripod, a re-lock), not motion: the filter restarts from it.
  double gate_sigmas = 8.0;
  double jump_rad = 0.035;          // 2 deg
  std::string validate() const;
};

class RateFilter {
 public:
  explicit RateFilter(const RateFilterOptions& options = {}) : options_(options) {}

  // A measurement of theta (radians, any branch: unwrapped against the
  // prediction) with 1-sigma `sigma_rad` at time t_s (monotonic seconds).
  void update(double t_s, double theta_rad, double sigma_rad);
  // Estimates at time t_s (predicted forward from the last update).
  double angle(double t_s) const;  // wrapped to (-pi, pi]
  double rate() const { return x_[1]; }  // rad/s
  double rateSigma() const;               // rad/s
  bool initialised() const { return state_ >= 2; }
  void reset() { state_ = 0; }

 private:
  RateFilterOptions options_;
  int state_ = 0;  // 0: empty, 1: one measurement, 2: running
  double t_ = 0;
  Eigen::Vector2d x_ = Eigen::Vector2d::Zero();
  Eigen::Matrix2d P_ = Eigen::Matrix2d::Zero();
};

}  // namespace gonio::vision
