// Angle trajectories for the synthetic camera: the angle is a pure function of
// the time since the trajectory's origin, so tests (and the daemon's end-to-end
// test, with time_origin "epoch") can compute the truth of any frame from its
// timestamp. Every kind is periodic; periodS() is its period.
#pragma once

#include <string>
#include <vector>

namespace gonio::camera {

struct Trajectory {
  // "sine":  offset + amplitude * sin(2 pi frequency t)
  // "steps": step_angles_deg[i] held for hold_s each, i = 0, 1, ..., cycling
  // "ramp":  from_deg -> to_deg at rate_deg_s, hold_s there, back to from_deg
  //          at the same rate, hold_s there, repeat (a trapezoid wave)
  std::string kind = "sine";
  double amplitude_deg = 20.0;
  double frequency_hz = 0.2;
  double offset_deg = 0.0;
  std::vector<double> step_angles_deg = {0.0, 10.0, -10.0};
  double hold_s = 1.0;  // steps: time at each angle (> 0); ramp: dwell at each end (>= 0)
  double from_deg = -20.0;
  double to_deg = 20.0;
  double rate_deg_s = 10.0;

  // The angle (deg) at t_s seconds after the origin; t_s may be negative.
  double angleDeg(double t_s) const;
  // One period (s) of the (periodic) trajectory.
  double periodS() const;
  // Empty when valid, otherwise what is wrong, in words.
  std::string validate() const;
};

}  // namespace gonio::camera
