// Angle and angular rate from a stream of angle measurements: a constant-
// velocity Kalman filter (state [theta, omega]) driven by white angular
// acceleration of spectral density q, measurement variance sigma^2 per
// answer. Frame differencing (Molina Saqui 2020, eq. 4.11) has rate noise
// sqrt(2) sigma fps; this filter trades a little lag for far less noise.
// Pure: the caller passes the times. Radians and seconds inside.
//
// The filter says when its rate is known (converged()): a (re)start puts the
// rate at 0 with a huge variance, and that 0 must never go out as a
// measured standstill. It (re)starts on the first measurement, after reset(),
// after a gap longer than reset_gap_s and on a jump.
#pragma once

#include <Eigen/Core>
#include <string>

namespace gonio::vision {

struct RateFilterOptions {
  // sqrt(q), rad/s^2/sqrt(Hz): lower = less rate noise, more lag on accelerations.
  double accel_noise_rad_s2 = 0.0175;  // 1 deg/s^2/sqrt(Hz) (bench/README.md: goniod)
  double reset_gap_s = 1.0;  // no measurement for longer than this: restart from the next one
  // An innovation beyond both of these is a jump (tare, a bump of the
  // tripod, a re-lock), not motion: the filter restarts from it.
  double gate_sigmas = 8.0;
  double jump_rad = 0.035;  // 2 deg
  // The rate is known (converged()) once this many measurements went in
  // since the (re)start and its 1-sigma is at most max_rate_sigma_rad_s. Two
  // measurements give a rate; the third is the first one checked against a
  // prediction (the jump gate), so a jump between the first two cannot make it.
  // The settled rate sigma grows with accel_noise (about 0.1-0.4 deg/s at
  // 1 deg/s^2, 0.2-0.8 at 2.9, 0.6-1.8 at 10, for 15-500 fps and answer
  // sigmas of 0.002-0.05 deg): raise the threshold with accel_noise.
  int min_updates = 3;
  double max_rate_sigma_rad_s = 0.0175;  // 1 deg/s
  std::string validate() const;
};

class RateFilter {
 public:
  explicit RateFilter(const RateFilterOptions& options = {}) : options_(options) {}

  // A measurement of theta (radians, any branch: unwrapped against the
  // prediction) with 1-sigma `sigma_rad` at time t_s (monotonic seconds).
  void update(double t_s, double theta_rad, double sigma_rad);
  // Estimates at time t_s (predicted forward from the last update).
  double angle(double t_s) const;        // wrapped to (-pi, pi]
  double rate() const { return x_[1]; }  // rad/s; meaningful only when converged()
  double rateSigma() const;              // rad/s, 1-sigma; infinite before the filter has a rate
  // The filter predicts (angle(t) is more than the last measurement): two
  // measurements since the (re)start.
  bool initialised() const { return state_ >= 2; }
  // The rate is known: see RateFilterOptions::min_updates and max_rate_sigma_rad_s.
  bool converged() const;
  int updates() const { return updates_; }    // measurements since the (re)start
  int restarts() const { return restarts_; }  // jumps and gaps that restarted a running filter
  void reset() {
    state_ = 0;
    updates_ = 0;
  }

 private:
  void restart(double t_s, double theta_rad, double variance);

  RateFilterOptions options_;
  int state_ = 0;  // 0: empty, 1: one measurement, 2: running
  int updates_ = 0;
  int restarts_ = 0;
  double t_ = 0;
  Eigen::Vector2d x_ = Eigen::Vector2d::Zero();
  Eigen::Matrix2d P_ = Eigen::Matrix2d::Zero();
};

}  // namespace gonio::vision
