#include "gonio/vision/angle_sigma.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace gonio::vision {

double cornerNoiseVariance(double frame_sum_sq_px2, int n_points, double calib_rms_px) {
  const double dof = std::max(1, 2 * n_points - 1);
  const double frame = frame_sum_sq_px2 / dof;
  const double calib = calib_rms_px > 0 ? 0.5 * calib_rms_px * calib_rms_px : 0.0;
  return std::max(frame, calib);
}

double measurementSigma(double noise_variance_px2, double jtj) {
  if (!(jtj > 0)) return std::numeric_limits<double>::infinity();
  return std::sqrt(noise_variance_px2 / jtj);
}

}  // namespace gonio::vision
