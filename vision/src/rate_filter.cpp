#include "gonio/vision/rate_filter.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "gonio/vision/axis_model.h"

namespace gonio::vision {
namespace {

constexpr double kRateVariance0 = 1e2;     // (rad/s)^2: unknown at a (re)start
constexpr double kDerivativeGrowth = 1e2;  // and each further derivative 100 times more
constexpr double kNoiseSmoothing = 0.05;
constexpr int kMaxModels = 8;  // per measurement: sigma and dt vary a little

double factorial(int k) { return k <= 1 ? 1.0 : k * factorial(k - 1); }

// n states [theta, omega, alpha, ...]: a polynomial of degree n-1 over dt.
RateMatrix transition(int n, double dt) {
  RateMatrix F = RateMatrix::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = i; j < n; ++j) F(i, j) = std::pow(dt, j - i) / factorial(j - i);
  }
  return F;
}

// White noise of density q on the n-th derivative over dt (exact discretisation).
RateMatrix processNoise(int n, double q, double dt) {
  RateMatrix Q(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int p = 2 * n - 1 - i - j;
      Q(i, j) = q * std::pow(dt, p) / (factorial(n - 1 - i) * factorial(n - 1 - j) * p);
    }
  }
  return Q;
}

// A model of `order` states among the filter's n: the higher derivatives
// stay 0 (its transition and noise are 0 there).
void dynamics(int n, int order, double q, double dt, RateMatrix* F, RateMatrix* Q) {
  *F = RateMatrix::Zero(n, n);
  *Q = RateMatrix::Zero(n, n);
  F->topLeftCorner(order, order) = transition(order, dt);
  Q->topLeftCorner(order, order) = processNoise(order, q, dt);
}

// a - b with the angle component on the circle.
RateVector difference(const RateVector& a, const RateVector& b) {
  RateVector d = a - b;
  d[0] = wrapAngle(d[0]);
  return d;
}

}  // namespace

std::string RateFilterOptions::validate() const {
  if (!(bandwidth_hz > 0)) return "bandwidth_hz must be positive";
  if (models < 1 || models > kMaxModels) return "models must be 1 to 8";
  if (jerk_models < 0 || jerk_models > models) return "jerk_models must be 0 to models";
  if (!(jerk_min_fps >= 0)) return "jerk_min_fps must be 0 or more";
  if (!(model_step > 1)) return "model_step must be above 1";
  if (!(switch_rate_hz > 0)) return "switch_rate_hz must be positive";
  if (!(reset_gap_s > 0)) return "reset_gap must be positive";
  if (!(gate_sigmas > 1)) return "gate_sigmas must be above 1";
  if (!(jump_rad > 0)) return "jump must be positive";
  if (min_updates < 3) return "min_updates must be at least 3 (a rate and an acceleration)";
  if (!(max_rate_sigma_rad_s > 0)) return "max_rate_sigma must be positive";
  return {};
}

RateFilter::RateFilter(const RateFilterOptions& options) : options_(options) {
  n_ = options_.jerk_models > 0 ? 4 : 3;
  x_ = RateVector::Zero(n_);
  P_ = RateMatrix::Zero(n_, n_);
  bank_.resize(static_cast<size_t>(std::clamp(options_.models, 1, kMaxModels)));
  double f = options_.bandwidth_hz;
  for (Model& m : bank_) {
    m.omega = 2 * M_PI * f;
    f /= options_.model_step;
  }
}

// Constant-jerk models only where answers come fast enough to pay for them.
void RateFilter::chooseOrders(double dt) {
  const bool jerk = dt * options_.jerk_min_fps <= 1;
  for (size_t i = 0; i < bank_.size(); ++i) {
    bank_[i].order = jerk && static_cast<int>(i) < options_.jerk_models ? 4 : 3;
  }
}

void RateFilter::restart(double t, double z, double R) {
  if (state_ == 2) ++restarts_;
  state_ = 1;
  updates_ = 1;
  t_ = t;
  noise_density_ = 0;  // set from the first interval
  const int n = n_;
  x_ = RateVector::Zero(n);
  x_[0] = z;
  RateVector p0(n);
  p0[0] = R;
  for (int i = 1; i < n; ++i) p0[i] = kRateVariance0 * std::pow(kDerivativeGrowth, i - 1);
  P_ = p0.asDiagonal();
  for (Model& m : bank_) {
    m.x = x_;
    m.P = P_;
    m.mu = 1.0 / static_cast<double>(bank_.size());
  }
}

// IMM interaction: each model starts from a blend of all, weighted by how
// likely the motion switched into it over dt.
void RateFilter::mix(double dt) {
  const size_t n = bank_.size();
  if (n == 1) return;
  const double stay = std::exp(-options_.switch_rate_hz * dt);
  const double move = (1 - stay) / static_cast<double>(n - 1);
  std::array<RateVector, kMaxModels> xs;
  std::array<RateMatrix, kMaxModels> Ps;
  std::array<double, kMaxModels> c{};
  for (size_t j = 0; j < n; ++j) {
    for (size_t i = 0; i < n; ++i) c[j] += (i == j ? stay : move) * bank_[i].mu;
    xs[j] = bank_[j].x;
    RateVector dx = RateVector::Zero(n_);
    for (size_t i = 0; i < n; ++i) {
      dx += (i == j ? stay : move) * bank_[i].mu / c[j] * difference(bank_[i].x, xs[j]);
    }
    xs[j] += dx;
    Ps[j] = RateMatrix::Zero(n_, n_);
    for (size_t i = 0; i < n; ++i) {
      const RateVector d = difference(bank_[i].x, xs[j]);
      Ps[j] += (i == j ? stay : move) * bank_[i].mu / c[j] * (bank_[i].P + d * d.transpose());
    }
  }
  for (size_t j = 0; j < n; ++j) {
    bank_[j].x = xs[j];
    bank_[j].P = Ps[j];
    bank_[j].mu = c[j];
  }
}

// A jump the bank cannot explain (checked against its combined prediction):
// the rate across it would be nonsense, so the filter starts again.
bool RateFilter::isJump(double dt, double z, double R) const {
  if (state_ != 2) return false;
  const Model& fast = bank_.front();
  RateMatrix F, Q;
  dynamics(n_, fast.order, noise_density_ * std::pow(fast.omega, 2 * fast.order), dt, &F, &Q);
  const RateVector xp = F * x_;
  const double S = (F * P_ * F.transpose() + Q)(0, 0) + R;
  const double y = wrapAngle(z - xp[0]);
  return y * y > options_.gate_sigmas * options_.gate_sigmas * S && std::abs(y) > options_.jump_rad;
}

void RateFilter::updateModel(Model* m, double dt, double z, double R) const {
  const int n = n_;
  RateMatrix F, Q;
  dynamics(n, m->order, noise_density_ * std::pow(m->omega, 2 * m->order), dt, &F, &Q);
  const RateVector xp = F * m->x;
  const RateMatrix Pp = F * m->P * F.transpose() + Q;
  // Innovation on the circle: the measurement's branch nearest the prediction.
  const double y = wrapAngle(z - xp[0]);
  const double S = Pp(0, 0) + R;
  const RateVector K = Pp.col(0) / S;
  m->x = xp + K * y;
  m->x[0] = wrapAngle(m->x[0]);
  // Joseph form: the variances span many decades after a (re)start.
  RateMatrix IKH = -K * Eigen::Matrix<double, 1, Eigen::Dynamic, Eigen::RowMajor, 1, 5>::Unit(n, 0);
  IKH.diagonal().array() += 1;
  m->P = IKH * Pp * IKH.transpose() + R * K * K.transpose();
  m->log_likelihood = -0.5 * (y * y / S + std::log(2 * M_PI * S));
}

void RateFilter::updateProbabilities() {
  double best = -std::numeric_limits<double>::infinity();
  for (const Model& m : bank_) best = std::max(best, m.log_likelihood);
  double sum = 0;
  for (Model& m : bank_) {
    m.mu *= std::exp(m.log_likelihood - best);
    sum += m.mu;
  }
  for (Model& m : bank_) m.mu = std::max(m.mu / sum, 1e-12);  // no model is ever ruled out
}

void RateFilter::combine() {
  const RateVector ref = bank_.front().x;
  RateVector dx = RateVector::Zero(n_);
  for (const Model& m : bank_) dx += m.mu * difference(m.x, ref);
  x_ = ref + dx;
  x_[0] = wrapAngle(x_[0]);
  P_ = RateMatrix::Zero(n_, n_);
  for (const Model& m : bank_) {
    const RateVector d = difference(m.x, x_);
    P_ += m.mu * (m.P + d * d.transpose());
  }
}

void RateFilter::update(double t, double z, double sigma) {
  const double R = std::max(sigma * sigma, 1e-14);
  if (state_ == 0 || t - t_ > options_.reset_gap_s) {
    restart(t, z, R);
    return;
  }
  const double dt = std::max(t - t_, 1e-6);
  noise_density_ =
      noise_density_ == 0 ? R * dt : noise_density_ + kNoiseSmoothing * (R * dt - noise_density_);
  if (isJump(dt, z, R)) {
    restart(t, z, R);
    return;
  }
  if (state_ == 1) chooseOrders(dt);
  mix(dt);
  for (Model& m : bank_) updateModel(&m, dt, z, R);
  updateProbabilities();
  combine();
  t_ = t;
  state_ = 2;
  if (updates_ < std::numeric_limits<int>::max()) ++updates_;
}

double RateFilter::angle(double t) const {
  const double dt = t - t_;
  double theta = 0;  // the polynomial of the state, Horner's way
  for (int i = static_cast<int>(x_.size()) - 1; i >= 0; --i) theta = x_[i] + theta * dt / (i + 1);
  return wrapAngle(theta);
}

double RateFilter::rateSigma() const {
  if (state_ < 2) return std::numeric_limits<double>::infinity();
  return std::sqrt(std::max(0.0, P_(1, 1)));
}

bool RateFilter::converged() const {
  return state_ == 2 && updates_ >= options_.min_updates &&
         rateSigma() <= options_.max_rate_sigma_rad_s;
}

std::vector<double> RateFilter::modelProbabilities() const {
  std::vector<double> p;
  for (const Model& m : bank_) p.push_back(m.mu);
  return p;
}

}  // namespace gonio::vision
