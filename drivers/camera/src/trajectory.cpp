#include "gonio/camera/trajectory.h"

#include <cmath>
#include <sstream>

namespace gonio::camera {

namespace {

// t reduced to [0, period): fmod is exact, so huge epoch times lose nothing here.
double phase(double t_s, double period_s) {
  double r = std::fmod(t_s, period_s);
  if (r < 0) r += period_s;
  return r;
}

bool finite(double v) { return std::isfinite(v); }

}  // namespace

double Trajectory::periodS() const {
  if (kind == "sine") return 1.0 / frequency_hz;
  if (kind == "steps") return hold_s * static_cast<double>(step_angles_deg.size());
  if (kind == "ramp") return 2.0 * (std::abs(to_deg - from_deg) / rate_deg_s + hold_s);
  return 0.0;
}

double Trajectory::angleDeg(double t_s) const {
  if (kind == "sine") {
    return offset_deg +
           amplitude_deg * std::sin(2.0 * M_PI * phase(t_s, 1.0 / frequency_hz) * frequency_hz);
  }
  if (kind == "steps") {
    const double p = phase(t_s, periodS());
    std::size_t i = static_cast<std::size_t>(std::floor(p / hold_s));
    if (i >= step_angles_deg.size()) i = step_angles_deg.size() - 1;  // p rounding at the end
    return step_angles_deg[i];
  }
  if (kind == "ramp") {
    const double ramp_s = std::abs(to_deg - from_deg) / rate_deg_s;
    const double dir = to_deg > from_deg ? 1.0 : -1.0;
    const double p = phase(t_s, periodS());
    if (p < ramp_s) return from_deg + dir * rate_deg_s * p;
    if (p < ramp_s + hold_s) return to_deg;
    if (p < 2 * ramp_s + hold_s) return to_deg - dir * rate_deg_s * (p - ramp_s - hold_s);
    return from_deg;
  }
  return 0.0;
}

std::string Trajectory::validate() const {
  std::ostringstream w;
  if (kind == "sine") {
    if (!finite(amplitude_deg) || !finite(offset_deg))
      w << "sine amplitude_deg and offset_deg must be numbers; ";
    if (!(frequency_hz > 0) || !finite(frequency_hz))
      w << "sine frequency_hz must be above 0 (got " << frequency_hz << "); ";
  } else if (kind == "steps") {
    if (step_angles_deg.empty()) w << "steps needs at least one angle in step_angles_deg; ";
    for (double a : step_angles_deg)
      if (!finite(a)) w << "step_angles_deg holds a value that is not a number; ";
    if (!(hold_s > 0) || !finite(hold_s))
      w << "steps hold_s must be above 0 s (got " << hold_s << "); ";
  } else if (kind == "ramp") {
    if (!finite(from_deg) || !finite(to_deg)) w << "ramp from_deg and to_deg must be numbers; ";
    if (from_deg == to_deg) w << "ramp from_deg and to_deg are equal (" << from_deg << "); ";
    if (!(rate_deg_s > 0) || !finite(rate_deg_s))
      w << "ramp rate_deg_s must be above 0 (got " << rate_deg_s << "); ";
    if (!(hold_s >= 0) || !finite(hold_s))
      w << "ramp hold_s must be 0 s or more (got " << hold_s << "); ";
  } else {
    w << "trajectory kind '" << kind << "' is not one of sine, steps, ramp; ";
  }
  std::string s = w.str();
  if (s.size() >= 2) s.resize(s.size() - 2);
  return s;
}

}  // namespace gonio::camera
