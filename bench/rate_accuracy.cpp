// Issue 12: the angular rate judged by its total error against the true rate
// (noise and lag together). Simulated angle measurements with known truth
// (holds, ramps, sines of 0.1-2 Hz, steps, reversals) at 20, 60 and 200 fps
// with Gaussian angle noise of the sigma the filter is given; every estimator
// sees the same measurements and is scored against the true rate at the
// publish time (the frame's capture time; the fixed-lag smoother against the
// truth at its stated delay). Pure C++, no images.
//
//   rate_accuracy [--sigma DEG] [--seconds S] [--runs N] [--bandwidth HZ]
//   GRID="bw models step switch jerk_models jerk_min_fps max_sigma;..." rate_accuracy
//     (only vision::RateFilter variants: how the default bank was chosen)
//
// Left out for every estimator alike: the first second of each run and the
// samples within max(0.25 s, 10 frames) after each jump of a step motion
// (what converges after a restart).
#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "gonio/vision/axis_model.h"
#include "gonio/vision/rate_filter.h"

namespace {

constexpr double kDeg = M_PI / 180;

// ---- Motions: angle and rate of the truth, and where it jumps ----

struct Motion {
  std::string name;
  std::function<double(double)> theta, omega;  // rad, rad/s
  double jump_period_s = 0;                    // > 0: jumps at every multiple of this
};

// Ramps at +-rate reversing every half_s with a constant-acceleration
// turnaround of turn_s (a rig cannot reverse instantly).
double reversalRate(double t, double rate, double half_s, double turn_s) {
  const double p = std::fmod(t, 2 * half_s), a = 2 * rate / turn_s;
  if (p < half_s - turn_s) return rate;
  if (p < half_s) return rate - a * (p - (half_s - turn_s));
  if (p < 2 * half_s - turn_s) return -rate;
  return -rate + a * (p - (2 * half_s - turn_s));
}
double reversalAngle(double t, double rate, double half_s, double turn_s) {
  const double p = std::fmod(t, 2 * half_s), a = 2 * rate / turn_s, h = half_s - turn_s;
  if (p < h) return rate * p;
  double th = rate * h;
  if (p < half_s) return th + rate * (p - h) - a * (p - h) * (p - h) / 2;
  th += 0;  // the turnaround from +rate to -rate integrates to 0
  if (p < 2 * half_s - turn_s) return th - rate * (p - half_s);
  const double u = p - (2 * half_s - turn_s);
  return th - rate * h - rate * u + a * u * u / 2;
}

// The same with a rate that turns over half a cosine of turn_s (bounded jerk,
// peak acceleration pi rate / turn_s).
double smoothReversalRate(double t, double rate, double half_s, double turn_s) {
  const double p = std::fmod(t, 2 * half_s), h = half_s - turn_s;
  if (p < h) return rate;
  if (p < half_s) return rate * std::cos(M_PI * (p - h) / turn_s);
  if (p < 2 * half_s - turn_s) return -rate;
  return -rate * std::cos(M_PI * (p - (2 * half_s - turn_s)) / turn_s);
}
double smoothReversalAngle(double t, double rate, double half_s, double turn_s) {
  const double p = std::fmod(t, 2 * half_s), h = half_s - turn_s, k = turn_s / M_PI;
  if (p < h) return rate * p;
  const double top = rate * h;  // the turnaround integrates to 0
  if (p < half_s) return top + rate * k * std::sin((p - h) / k);
  if (p < 2 * half_s - turn_s) return top - rate * (p - half_s);
  return top - rate * h - rate * k * std::sin((p - (2 * half_s - turn_s)) / k);
}

Motion sine(double hz, double amp_deg) {
  const double w = 2 * M_PI * hz, a = amp_deg * kDeg;
  char name[64];
  std::snprintf(name, sizeof name, "sine %.1f Hz %g deg", hz, amp_deg);
  return {name, [=](double t) { return a * std::sin(w * t); },
          [=](double t) { return a * w * std::cos(w * t); }};
}

std::vector<Motion> motions() {
  std::vector<Motion> m;
  m.push_back({"hold", [](double) { return 0.3; }, [](double) { return 0.0; }});
  m.push_back(
      {"ramp 10 deg/s", [](double t) { return 10 * kDeg * t; }, [](double) { return 10 * kDeg; }});
  m.push_back(sine(0.1, 30));
  m.push_back(sine(0.5, 8));
  m.push_back(sine(1.0, 2));
  m.push_back(sine(2.0, 1));
  m.push_back({"steps 5 deg / 2 s", [](double t) { return 5 * kDeg * (int(t / 2) % 2); },
               [](double) { return 0.0; }, 2.0});
  const double r = 10 * kDeg;
  m.push_back({"reversals 10 deg/s", [=](double t) { return reversalAngle(t, r, 2, 0.1); },
               [=](double t) { return reversalRate(t, r, 2, 0.1); }});
  m.push_back({"smooth reversals 10 deg/s",
               [=](double t) { return smoothReversalAngle(t, r, 2, 0.3); },
               [=](double t) { return smoothReversalRate(t, r, 2, 0.3); }});
  return m;
}

// ---- Estimators ----

struct Estimator {
  virtual ~Estimator() = default;
  virtual void update(double t, double z, double sigma) = 0;
  virtual bool valid() const = 0;
  virtual double rate() const = 0;
  virtual double sigma() const = 0;
  virtual double delayS() const { return 0; }  // the estimate is of the rate this long ago
};

// Causal frame differencing: the rate between the last two frames.
struct FrameDiff : Estimator {
  double t0 = NAN, z0 = 0, r = 0, s = INFINITY;
  int n = 0;
  void update(double t, double z, double sg) override {
    if (n > 0) {
      r = gonio::vision::wrapAngle(z - z0) / (t - t0);
      s = std::sqrt(2.0) * sg / (t - t0);
    }
    t0 = t, z0 = z, ++n;
  }
  bool valid() const override { return n >= 2; }
  double rate() const override { return r; }
  double sigma() const override { return s; }
};

// Causal Savitzky-Golay: a polynomial of `order` fitted to the last n frames
// by least squares, its derivative at the newest frame (no delay on
// polynomials up to that order).
struct SavitzkyGolay : Estimator {
  int n, order;
  std::deque<std::pair<double, double>> w;
  double r = 0, s = INFINITY;
  SavitzkyGolay(int n_, int order_) : n(n_), order(order_) {}
  void update(double t, double z, double sg) override {
    w.emplace_back(t, z);
    if (static_cast<int>(w.size()) > n) w.pop_front();
    if (static_cast<int>(w.size()) < n) return;
    Eigen::MatrixXd A(n, order + 1);
    Eigen::VectorXd b(n);
    const double scale = t - w.front().first;
    for (int i = 0; i < n; ++i) {
      const double u = (w[i].first - t) / scale;
      for (int p = 0; p <= order; ++p) A(i, p) = std::pow(u, p);
      b[i] = w.front().second + gonio::vision::wrapAngle(w[i].second - w.front().second);
    }
    // Row 1 of the pseudo-inverse: the derivative's weights.
    const Eigen::MatrixXd pinv = (A.transpose() * A).ldlt().solve(A.transpose());
    const Eigen::VectorXd wts = pinv.row(1).transpose() / scale;
    r = wts.dot(b);
    s = sg * wts.norm();
  }
  bool valid() const override { return static_cast<int>(w.size()) == n; }
  double rate() const override { return r; }
  double sigma() const override { return s; }
};

// The filter before issue 12: constant velocity, white acceleration of
// density q (accel_noise 1 deg/s^2/sqrt(Hz)), restarts on jumps.
struct ConstantVelocity : Estimator {
  double q = std::pow(1.0 * kDeg, 2), t0 = 0;
  int state = 0, updates = 0;
  Eigen::Vector2d x;
  Eigen::Matrix2d P;
  void restart(double t, double z, double R) {
    state = 1, updates = 1, t0 = t;
    x = {z, 0};
    P << R, 0, 0, 1e4;
  }
  void update(double t, double z, double sg) override {
    const double R = sg * sg;
    if (state == 0 || t - t0 > 1) return restart(t, z, R);
    const double dt = t - t0;
    Eigen::Matrix2d F, Q;
    F << 1, dt, 0, 1;
    Q << q * dt * dt * dt / 3, q * dt * dt / 2, q * dt * dt / 2, q * dt;
    const Eigen::Vector2d xp = F * x;
    const Eigen::Matrix2d Pp = F * P * F.transpose() + Q;
    const double y = gonio::vision::wrapAngle(z - xp[0]), S = Pp(0, 0) + R;
    if (state == 2 && y * y > 64 * S && std::abs(y) > 2 * kDeg) return restart(t, z, R);
    const Eigen::Vector2d K = Pp.col(0) / S;
    x = xp + K * y;
    P = Pp - K * Pp.row(0);
    t0 = t, state = 2, ++updates;
  }
  bool valid() const override {
    return state == 2 && updates >= 3 && std::sqrt(P(1, 1)) <= 1 * kDeg;
  }
  double rate() const override { return x[1]; }
  double sigma() const override { return std::sqrt(P(1, 1)); }
};

// vision::RateFilter with the given options (the IMM bank; models = 1 is a
// single constant-acceleration filter).
struct Imm : Estimator {
  gonio::vision::RateFilter f;
  explicit Imm(const gonio::vision::RateFilterOptions& o) : f(o) {}
  void update(double t, double z, double sg) override { f.update(t, z, sg); }
  bool valid() const override { return f.converged(); }
  double rate() const override { return f.rate(); }
  double sigma() const override { return f.rateSigma(); }
};

// A constant-acceleration filter whose jerk noise adapts to the innovations:
// its scale follows the normalised innovation squared (NIS) over ~tau, so a
// manoeuvre raises it and a hold lowers it, between the bandwidths lo and hi.
struct AdaptiveCa : Estimator {
  double lo_w, hi_w, tau = 0.1, t0 = 0, nis = 1, scale = 1;
  int state = 0, updates = 0;
  Eigen::Vector3d x;
  Eigen::Matrix3d P;
  AdaptiveCa(double lo_hz, double hi_hz) : lo_w(2 * M_PI * lo_hz), hi_w(2 * M_PI * hi_hz) {}
  void restart(double t, double z, double R) {
    state = 1, updates = 1, t0 = t, nis = 1, scale = 1;
    x = {z, 0, 0};
    P = Eigen::Vector3d(R, 1e2, 1e4).asDiagonal();
  }
  void update(double t, double z, double sg) override {
    const double R = sg * sg;
    if (state == 0 || t - t0 > 1) return restart(t, z, R);
    const double dt = t - t0;
    Eigen::Matrix3d F;
    F << 1, dt, dt * dt / 2, 0, 1, dt, 0, 0, 1;
    const double w = std::clamp(lo_w * std::pow(scale, 1.0 / 6), lo_w, hi_w);
    const double q = R * dt * std::pow(w, 6), d2 = dt * dt, d3 = d2 * dt;
    Eigen::Matrix3d Q;
    Q << d3 * d2 / 20, d2 * d2 / 8, d3 / 6, d2 * d2 / 8, d3 / 3, d2 / 2, d3 / 6, d2 / 2, dt;
    const Eigen::Vector3d xp = F * x;
    const Eigen::Matrix3d Pp = F * P * F.transpose() + q * Q;
    const double y = z - xp[0], S = Pp(0, 0) + R;
    if (state == 2 && y * y > 64 * S && std::abs(y) > 2 * kDeg) return restart(t, z, R);
    const Eigen::Vector3d K = Pp.col(0) / S;
    x = xp + K * y;
    const Eigen::Matrix3d IKH = Eigen::Matrix3d::Identity() - K * Eigen::RowVector3d(1, 0, 0);
    P = IKH * Pp * IKH.transpose() + R * K * K.transpose();
    const double g = std::min(1.0, dt / tau);
    nis += g * (std::min(y * y / S, 25.0) - nis);
    // Jerk noise up while innovations are too large, down while too small.
    // At most a factor e^0.5 per frame: a bigger step overshoots.
    scale = std::clamp(scale * std::exp(std::clamp(g * (nis - 1), -0.5, 0.5)), 1.0,
                       std::pow(hi_w / lo_w, 6));
    t0 = t, state = 2, ++updates;
  }
  bool valid() const override {
    return state == 2 && updates >= 3 && std::sqrt(P(1, 1)) <= 1 * kDeg;
  }
  double rate() const override { return x[1]; }
  double sigma() const override { return std::sqrt(P(1, 1)); }
};

// Fixed-lag smoother: a constant-acceleration filter at bandwidth hz and a
// Rauch-Tung-Striebel pass over the last `lag` frames; the rate lag frames ago.
struct FixedLag : Estimator {
  struct Step {
    Eigen::Vector3d x, xp;
    Eigen::Matrix3d P, Pp, F;
  };
  double w, t0 = 0, dt_seen = 0, r = 0, s = INFINITY;
  int lag, state = 0;
  std::deque<Step> hist;
  FixedLag(double hz, int lag_) : w(2 * M_PI * hz), lag(lag_) {}
  void update(double t, double z, double sg) override {
    const double R = sg * sg;
    if (state == 0) {
      hist.clear();
      Step s0;
      s0.x = {z, 0, 0};
      s0.P = Eigen::Vector3d(R, 1e2, 1e4).asDiagonal();
      s0.xp = s0.x, s0.Pp = s0.P, s0.F.setIdentity();
      hist.push_back(s0);
      state = 1, t0 = t;
      return;
    }
    const double dt = t - t0;
    dt_seen = dt;
    Step st;
    st.F << 1, dt, dt * dt / 2, 0, 1, dt, 0, 0, 1;
    const double q = R * dt * std::pow(w, 6), d2 = dt * dt, d3 = d2 * dt;
    Eigen::Matrix3d Q;
    Q << d3 * d2 / 20, d2 * d2 / 8, d3 / 6, d2 * d2 / 8, d3 / 3, d2 / 2, d3 / 6, d2 / 2, dt;
    st.xp = st.F * hist.back().x;
    st.Pp = st.F * hist.back().P * st.F.transpose() + q * Q;
    const double y = z - st.xp[0], S = st.Pp(0, 0) + R;
    if (hist.size() > 3 && y * y > 64 * S && std::abs(y) > 2 * kDeg) {
      state = 0;
      return update(t, z, sg);
    }
    const Eigen::Vector3d K = st.Pp.col(0) / S;
    st.x = st.xp + K * y;
    const Eigen::Matrix3d IKH = Eigen::Matrix3d::Identity() - K * Eigen::RowVector3d(1, 0, 0);
    st.P = IKH * st.Pp * IKH.transpose() + R * K * K.transpose();
    hist.push_back(st);
    if (static_cast<int>(hist.size()) > lag + 1) hist.pop_front();
    smooth();
    t0 = t, state = 2;
  }
  void smooth() {
    Eigen::Vector3d xs = hist.back().x;
    Eigen::Matrix3d Ps = hist.back().P;
    for (int k = static_cast<int>(hist.size()) - 2; k >= 0; --k) {
      const Step& a = hist[k];
      const Step& b = hist[k + 1];
      const Eigen::Matrix3d C = a.P * b.F.transpose() * b.Pp.inverse();
      xs = a.x + C * (xs - b.xp);
      Ps = a.P + C * (Ps - b.Pp) * C.transpose();
    }
    r = xs[1], s = std::sqrt(std::max(0.0, Ps(1, 1)));
  }
  bool valid() const override { return static_cast<int>(hist.size()) == lag + 1 && s <= kDeg; }
  double rate() const override { return r; }
  double sigma() const override { return s; }
  double delayS() const override { return lag * dt_seen; }
};

// ---- Scoring ----

struct Score {
  double se = 0, max = 0, sz = 0;
  long n = 0, invalid = 0;
  double rms() const { return n ? std::sqrt(se / n) : NAN; }
  double honesty() const { return n ? std::sqrt(sz / n) : NAN; }
};

struct Options {
  double sigma_deg = 0.003, seconds = 20, bandwidth_hz = 24;
  int runs = 3;
};

using Factory = std::function<std::unique_ptr<Estimator>(double fps)>;

bool excluded(const Motion& m, double t, double fps) {
  if (t < 1.0) return true;
  if (m.jump_period_s <= 0) return false;
  const double since = std::fmod(t, m.jump_period_s);
  return since < std::max(0.25, 10 / fps) - 1e-9;
}

// One estimator on one motion at one frame rate over all runs. When
// `delay_out` is given, the shift that best aligns the estimate with the
// truth (the delay it adds) goes there.
Score score(const Factory& make, const Motion& m, double fps, const Options& o,
            double* delay_out = nullptr) {
  Score sc;
  const double sigma = o.sigma_deg * kDeg;
  std::vector<double> ts, est;
  for (int run = 0; run < o.runs; ++run) {
    std::mt19937_64 rng(1000 * run + static_cast<unsigned>(fps));
    std::normal_distribution<double> noise(0, sigma);
    auto e = make(fps);
    const int frames = static_cast<int>(o.seconds * fps);
    for (int k = 0; k < frames; ++k) {
      const double t = k / fps + 0.0001 * run;
      e->update(t, m.theta(t) + noise(rng), sigma);
      if (excluded(m, t, fps)) continue;
      if (!e->valid()) {
        ++sc.invalid;
        continue;
      }
      const double err = e->rate() - m.omega(t - e->delayS());
      sc.se += err * err, sc.max = std::max(sc.max, std::abs(err));
      sc.sz += std::pow(err / e->sigma(), 2), ++sc.n;
      if (delay_out) ts.push_back(t - e->delayS()), est.push_back(e->rate());
    }
  }
  if (delay_out) {
    double best = INFINITY;
    for (double d = -0.02; d <= 0.2; d += 0.0001) {
      double s = 0;
      for (size_t i = 0; i < ts.size(); ++i) s += std::pow(est[i] - m.omega(ts[i] - d), 2);
      if (s < best) best = s, *delay_out = d;
    }
  }
  return sc;
}

// The Savitzky-Golay window (quadratic) with the lowest worst ratio to frame
// differencing over all motions at this frame rate: the best this family can do.
int bestSgWindow(const std::vector<Motion>& ms, double fps, const Options& o,
                 const std::vector<double>& fd_rms) {
  int best_n = 3;
  double best = INFINITY;
  const int top = std::min(40, std::max(4, static_cast<int>(0.25 * fps)));
  for (int n = 4; n <= top; n += (n < 12 ? 1 : 4)) {
    double worst = 0;
    for (size_t i = 0; i < ms.size(); ++i) {
      const Factory f = [n](double) { return std::make_unique<SavitzkyGolay>(n, 2); };
      worst = std::max(worst, score(f, ms[i], fps, o).rms() / fd_rms[i]);
    }
    if (worst < best) best = worst, best_n = n;
  }
  return best_n;
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

struct Candidate {
  std::string name;
  Factory make;
  int lag_frames = 0;  // a smoother's stated delay (scored against the truth that long ago)
};

std::vector<Candidate> candidates(const Options& o, int sg_n) {
  std::vector<Candidate> c;
  c.push_back({"frame differencing", [](double) { return std::make_unique<FrameDiff>(); }});
  c.push_back({"Savitzky-Golay q" + std::to_string(sg_n),
               [sg_n](double) { return std::make_unique<SavitzkyGolay>(sg_n, 2); }});
  c.push_back({"CV Kalman (before)", [](double) { return std::make_unique<ConstantVelocity>(); }});
  if (std::getenv("GRID")) {
    // GRID="bw models step switch jerk_models jerk_min_fps max_sigma;...": IMM variants only.
    c.clear();
    std::string g = std::getenv("GRID");
    size_t pos = 0;
    while (pos < g.size()) {
      size_t e = g.find(';', pos);
      if (e == std::string::npos) e = g.size();
      gonio::vision::RateFilterOptions ro;
      double max_sigma_deg = 5;
      std::sscanf(g.substr(pos, e - pos).c_str(), "%lf %d %lf %lf %d %lf %lf", &ro.bandwidth_hz,
                  &ro.models, &ro.model_step, &ro.switch_rate_hz, &ro.jerk_models, &ro.jerk_min_fps,
                  &max_sigma_deg);
      ro.max_rate_sigma_rad_s = max_sigma_deg * kDeg;
      c.push_back({g.substr(pos, e - pos), [ro](double) { return std::make_unique<Imm>(ro); }});
      pos = e + 1;
    }
    return c;
  }
  for (double hz : {4.0, 16.0}) {
    gonio::vision::RateFilterOptions ro;
    ro.bandwidth_hz = hz, ro.models = 1, ro.jerk_models = 0;
    c.push_back({"CA Kalman " + std::to_string(int(hz)) + " Hz",
                 [ro](double) { return std::make_unique<Imm>(ro); }});
  }
  gonio::vision::RateFilterOptions cj;
  cj.bandwidth_hz = 6, cj.models = 1, cj.jerk_models = 1, cj.jerk_min_fps = 0;
  c.push_back({"constant-jerk Kalman 6 Hz", [cj](double) { return std::make_unique<Imm>(cj); }});
  c.push_back(
      {"adaptive CA 0.5-16 Hz", [](double) { return std::make_unique<AdaptiveCa>(0.5, 16.0); }});
  gonio::vision::RateFilterOptions ca;
  ca.bandwidth_hz = 16, ca.models = 6, ca.jerk_models = 0;
  c.push_back({"IMM CA 16-0.5 Hz", [ca](double) { return std::make_unique<Imm>(ca); }});
  gonio::vision::RateFilterOptions ro;
  ro.bandwidth_hz = o.bandwidth_hz;
  c.push_back({"IMM " + fmt(o.bandwidth_hz) + "-" + fmt(o.bandwidth_hz / 64) +
                   " Hz, CJ from 40 fps (default)",
               [ro](double) { return std::make_unique<Imm>(ro); }});
  c.push_back({"fixed-lag smoother, 3 frames, CA 8 Hz",
               [](double) { return std::make_unique<FixedLag>(8.0, 3); }, 3});
  return c;
}

void printFps(const std::vector<Motion>& ms, double fps, const Options& o) {
  std::vector<double> fd_rms;
  for (const Motion& m : ms) {
    fd_rms.push_back(score([](double) { return std::make_unique<FrameDiff>(); }, m, fps, o).rms());
  }
  const int sg_n = bestSgWindow(ms, fps, o, fd_rms);
  std::printf("\n### %g fps, angle sigma %g deg\n\n", fps, o.sigma_deg);
  std::printf("| estimator | delay (ms) |");
  for (const Motion& m : ms) std::printf(" %s |", m.name.c_str());
  std::printf(" worst ratio | RMS(err/sigma): range over motions (all) |\n|---|---|");
  for (size_t i = 0; i < ms.size(); ++i) std::printf("---|");
  std::printf("---|---|\n");
  const Motion delay_motion = sine(1.0, 2);
  for (const Candidate& c : candidates(o, sg_n)) {
    double delay = 0;
    score(c.make, delay_motion, fps, o, &delay);
    std::printf("| %s | %.1f |", c.name.c_str(), (delay + c.lag_frames / fps) * 1e3);
    double worst = 0, hmin = INFINITY, hmax = 0, sz = 0;
    long n = 0;
    for (size_t i = 0; i < ms.size(); ++i) {
      const Score s = score(c.make, ms[i], fps, o);
      worst = std::max(worst, s.rms() / fd_rms[i]);
      hmin = std::min(hmin, s.honesty()), hmax = std::max(hmax, s.honesty());
      sz += s.sz, n += s.n;
      std::printf(" %.3f / %.2f (%.2f)%s |", s.rms() / kDeg, s.max / kDeg, s.rms() / fd_rms[i],
                  s.invalid ? "*" : "");
    }
    std::printf(" %.2f | %.2f-%.2f (%.2f) |\n", worst, hmin, hmax, std::sqrt(sz / n));
  }
}

// What the bank costs the measure thread per answer.
void printUpdateCost(const Options& o) {
  gonio::vision::RateFilterOptions ro;
  ro.bandwidth_hz = o.bandwidth_hz;
  gonio::vision::RateFilter f(ro);
  const int n = 200000;
  double sink = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < n; ++k) {
    f.update(k / 200.0, 0.1 * std::sin(k / 200.0), 5e-5);
    sink += f.rate();
  }
  const auto t1 = std::chrono::steady_clock::now();
  std::printf("\nvision::RateFilter::update: %.2f us per call (%d calls%s)\n",
              std::chrono::duration<double, std::micro>(t1 - t0).count() / n, n,
              sink != 0 ? "" : ", no rate");
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    const double v = std::atof(argv[i + 1]);
    if (a == "--sigma")
      o.sigma_deg = v;
    else if (a == "--seconds")
      o.seconds = v;
    else if (a == "--runs")
      o.runs = static_cast<int>(v);
    else if (a == "--bandwidth")
      o.bandwidth_hz = v;
    else {
      std::fprintf(stderr, "rate_accuracy: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  std::printf(
      "cells: total RMS / max rate error (deg/s) (RMS / frame differencing's RMS);"
      " * = some samples invalid outside the left-out windows\n");
  const std::vector<Motion> ms = motions();
  for (double fps : {20.0, 60.0, 200.0}) printFps(ms, fps, o);
  printUpdateCost(o);
  return 0;
}
