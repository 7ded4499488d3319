// The test frame's share of an angle's 1-sigma (sigma_meas), from corner noise
// measured on the data rather than assumed. The calibration's share
// (sigma_cal) is the calibration covariance propagated by the AngleEstimator.
#pragma once

namespace gonio::vision {

// Per-coordinate variance (px^2) of the corner noise behind one frame's angle.
// The frame's own residuals give sum_sq / (2 n - 1) (one parameter, theta,
// fitted to n 2-D points); the calibration's fit measured the same detector on
// the same board over many more points (`calib_rms_px`: its per-point 2-D RMS,
// so rms^2 / 2 per coordinate; 0 = unknown). The larger of the two is used:
// a frame cannot claim less noise than the calibration saw (few points may fit
// well by chance), and a frame noisier than the calibration (blur, a moved
// camera) keeps its own level.
double cornerNoiseVariance(double frame_sum_sq_px2, int n_points, double calib_rms_px);

// 1-sigma of theta (rad) from the per-coordinate noise variance and the
// refinement's J^T J (px^2 / rad^2); infinite when J^T J is not positive.
double measurementSigma(double noise_variance_px2, double jtj);

}  // namespace gonio::vision
