// Angle and angular rate from a stream of angle measurements, judged by the
// rate's total error against the true rate (noise and lag together, issue 12).
// An interacting-multiple-model (IMM) bank of Kalman filters, one per
// bandwidth, from bandwidth_hz down in steps of model_step (24, 12, 6, 3,
// 1.5, 0.75, 0.375 Hz by default): constant-acceleration models (state
// [theta, omega, alpha], white jerk) and, from 40 fps on, constant-jerk
// ones for the three fastest. On a hold the slow models win (little noise);
// on a fast sine or a reversal the fast ones (little lag). None of the
// models lags on a constant acceleration, so the rate is not delayed the way
// a constant-velocity filter's or frame differencing's is (bench/README.md,
// "Issue 12").
//
// Each model's process noise is set from its bandwidth and the measurement
// noise (q = sigma^2 dt (2 pi f)^(2n) for n states: the steady-state filter's
// poles lie on a circle of radius 2 pi f), so the bandwidths mean the same at
// any frame rate and answer sigma. The rate's 1-sigma is the bank's combined
// covariance (the models' spread included).
// Pure: the caller passes the times. Radians and seconds inside.
//
// The filter says when its rate is known (converged()): a (re)start puts the
// rate at 0 with a huge variance, and that 0 must never go out as a
// measured standstill. It (re)starts on the first measurement, after reset(),
// after a gap longer than reset_gap_s and on a jump.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace gonio::vision {

// At most 5 states (4 are used): fixed-capacity Eigen types, no heap
// allocation per update.
using RateVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 5, 1>;
using RateMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 5, 5>;

struct RateFilterOptions {
  // The fastest model's bandwidth: the rate follows motion up to about this
  // frequency without lag. Higher = less lag on fast motion (sines of a few
  // Hz, reversals), more rate noise; the bank's slower models keep holds and
  // slow motion quiet whatever this is (bench/README.md, "Issue 12").
  double bandwidth_hz = 24.0;
  int models = 7;               // bank size (24, 12, ... 0.375 Hz); 1 = a single Kalman filter
  double model_step = 2.0;      // each further model's bandwidth is this factor lower
  double switch_rate_hz = 0.3;  // how often the motion is expected to change character
  // From jerk_min_fps answers per second on, the jerk_models fastest models
  // are constant-jerk (white snap: less lag on fast smooth motion); below it
  // their extra noise costs more than they gain (bench). The first interval
  // after a (re)start decides.
  int jerk_models = 3;
  double jerk_min_fps = 40;
  double reset_gap_s = 1.0;  // no measurement for longer than this: restart from the next one
  // An innovation beyond both of these is a jump (tare, a bump of the
  // tripod, a re-lock), not motion: the filter restarts from it.
  double gate_sigmas = 8.0;
  double jump_rad = 0.035;  // 2 deg
  // The rate is known (converged()) once this many measurements went in
  // since the (re)start and its 1-sigma is at most max_rate_sigma_rad_s.
  // Three measurements give a rate and an acceleration and the third is the
  // first one checked against a prediction (the jump gate), so a jump
  // between the first two cannot make it.
  int min_updates = 3;
  // The fast models' rate sigma after a start or on fast motion seen at
  // 20 fps and answer sigmas near 0.01 deg reaches 2-4 deg/s: it is
  // published with the rate, so this only stops the first, wild estimates.
  double max_rate_sigma_rad_s = 0.0873;  // 5 deg/s
  std::string validate() const;
};

class RateFilter {
 public:
  explicit RateFilter(const RateFilterOptions& options = {});

  // A measurement of theta (radians, any branch: unwrapped against the
  // prediction) with 1-sigma `sigma_rad` at time t_s (monotonic seconds).
  void update(double t_s, double theta_rad, double sigma_rad);
  // Estimates at time t_s (predicted forward from the last update).
  double angle(double t_s) const;  // wrapped to (-pi, pi]
  double rate() const {
    return x_[1];
  }                          // rad/s at the last update; meaningful only when converged()
  double rateSigma() const;  // rad/s, 1-sigma; infinite before the filter has a rate
  // The filter predicts (angle(t) is more than the last measurement): two
  // measurements since the (re)start.
  bool initialised() const { return state_ >= 2; }
  // The rate is known: see RateFilterOptions::min_updates and max_rate_sigma_rad_s.
  bool converged() const;
  int updates() const { return updates_; }    // measurements since the (re)start
  int restarts() const { return restarts_; }  // jumps and gaps that restarted a running filter
  // The probability of each model (fastest first): which motion the bank sees.
  std::vector<double> modelProbabilities() const;
  void reset() {
    state_ = 0;
    updates_ = 0;
  }

 private:
  struct Model {
    double omega = 0;  // bandwidth, rad/s
    int order = 3;     // states this model moves (3 or 4; the others stay 0)
    double mu = 0;     // model probability
    RateVector x;
    RateMatrix P;
    double log_likelihood = 0;
  };
  void restart(double t_s, double theta_rad, double variance);
  void chooseOrders(double dt);
  void mix(double dt);
  bool isJump(double dt, double z, double R) const;
  void updateModel(Model* m, double dt, double z, double R) const;
  void updateProbabilities();
  void combine();

  RateFilterOptions options_;
  std::vector<Model> bank_;
  int n_ = 3;      // states of the filter: 4 when any model can be constant-jerk
  int state_ = 0;  // 0: empty, 1: one measurement, 2: running
  int updates_ = 0;
  int restarts_ = 0;
  double t_ = 0;
  double noise_density_ = 0;  // sigma^2 dt (rad^2 s), smoothed: sets each model's jerk noise
  RateVector x_;              // the bank's combined estimate
  RateMatrix P_;
};

}  // namespace gonio::vision
