// Rotation angle from unlabeled image points (Dong 2015, sec. 4.C, Algorithm 1):
// possible matches by the circle score (eq. 19), a 361-bin histogram vote,
// one-to-one matching, then Levenberg-Marquardt refinement of theta.
// Every answer says how sure it is; where it is not sure it gives no angle.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "gonio/vision/axis_model.h"

namespace gonio::vision {

enum class AngleStatus {
  kOk,
  kTooFewPoints,  // fewer matched points than min_points
  kAmbiguous,     // two histogram peaks of similar height, far apart
  kResidual,      // residual RMS above max_rms_px (and within what the calibration explains)
  kUncertain,     // sigma_theta above max_sigma_deg
  kIneligible,    // oblique view: d_max > eligibility_ratio * d_min (Dong sec. 5.B.1)
  kNoTarget,      // no image points at all: no board in the frame
  kInconsistent,  // the image points inside the predicted board do not fit it
  // The residuals are far above the corner noise the calibration saw: the
  // calibration no longer fits the images (camera moved, zoomed or rolled).
  kCalibrationMismatch,
};
const char* angleStatusName(AngleStatus s);  // one word: ok, too_few_points, ...

struct AngleEstimatorOptions {
  double tau_m_fraction = 0.1;  // tau_m = fraction * d (Dong: 0.1 d)
  double tau_alpha_deg = 1.0;   // histogram half-width (Dong: 1 deg)
  int min_points = 6;           // matched points needed for an answer
  double max_rms_px = 1.5;      // residual RMS limit after refinement
  double max_sigma_deg = 0.05;  // sigma_theta limit
  // d_max / d_min limit; <= 0 disables. Dong uses 1.5; 6 is where our detector
  // and estimator stop holding 0.005 deg (bench/eligibility.cpp, bench/README.md).
  double eligibility_ratio = 6.0;
  double ambiguity_ratio = 0.7;  // second peak / first peak above this -> ambiguous
  double outlier_px = 3.0;       // matched points farther than this after LM are dropped
  // Of the image points inside the predicted board outline, at least this
  // fraction must be matched (a wrong angle leaves real corners unexplained).
  double min_inside_fraction = 0.8;
  // Moved-camera test: a frame whose residual RMS is above what the
  // calibration's own residual level (AxisCalibration::rms_px, floored at
  // mismatch_floor_px for the detector) explains at false-alarm probability
  // mismatch_p (chi-square over the frame's points) is kCalibrationMismatch.
  double mismatch_floor_px = 0.1;
  double mismatch_p = 1e-6;
  std::string validate() const;
};

struct AngleResult {
  AngleStatus status = AngleStatus::kNoTarget;
  double theta_rad = 0;  // valid only when status == kOk (also set, for diagnostics, otherwise)
  double sigma_rad = 0;  // 1-sigma: hypot(sigma_meas_rad, sigma_cal_rad)
  double sigma_meas_rad = 0;  // from this frame's residuals and the refinement's covariance
  double sigma_cal_rad = 0;   // the calibration's own uncertainty propagated to theta
  int points = 0;             // matched points used in the refinement
  double rms_px = 0;          // residual RMS of those points
  double d_ratio = 0;         // d_max / d_min of the matched grid
  // Matched target id per input point (-1 = unmatched / spurious).
  std::vector<int> match;
  bool ok() const { return status == AngleStatus::kOk; }
};

// What the gate judges: the answer chosen (by Algorithm 1 or by tracking) and
// the hypotheses that compete with it.
struct AngleEvidence {
  AngleResult best;                 // refined answer; status kOk when the refinement worked
  std::vector<AngleResult> rivals;  // other refined hypotheses (other peaks, grid shifts)
  double inside_fraction = 1;       // of the image points inside the predicted board, matched
};

// Precomputes the per-target-point quantities Algorithm 1 needs, so that each
// frame costs only the matching and the refinement. Cheap to copy.
class AngleEstimator {
 public:
  AngleEstimator(const AxisCalibration& calibration, const AngleEstimatorOptions& options = {});

  // Full Algorithm 1 over the whole turn (-180, 180], gated. Dong's tau_m
  // first; where the gate refuses for want of matches, a wider tau_m.
  AngleResult estimate(const std::vector<Eigen::Vector2d>& uv) const;
  // Tracking: ids known from a prediction at theta0. Refines, probes the
  // grid shifts of the labeling, and applies the same gate.
  AngleResult estimateLabeled(const std::vector<Eigen::Vector2d>& uv, const std::vector<int>& ids,
                              double theta0_rad) const;
  // Refinement only, from labeled points; no gate.
  AngleResult refine(const std::vector<Eigen::Vector2d>& uv, const std::vector<int>& ids,
                     double theta0_rad) const;
  // The one gate, every check, most fundamental first: points, ambiguity,
  // consistency, eligibility, calibration fit, residual, sigma. Sets status
  // and d_ratio of e.best (whose match indexes uv) and returns it.
  AngleResult gate(AngleEvidence e, const std::vector<Eigen::Vector2d>& uv) const;
  // The largest residual RMS (per point, px) of `points` matched points that
  // the calibration's corner noise explains (the moved-camera test).
  double fitLimitPx(int points) const;
  // Predicted pixel positions of every target point at theta.
  std::vector<Eigen::Vector2d> predict(double theta_rad) const;

  // d(u, v)/d(theta) of target point `id` at theta (the refinement's Jacobian).
  Eigen::Vector2d jacobian(double theta_rad, int id) const;

  const AxisCalibration& calibration() const { return calib_; }
  const AngleEstimatorOptions& options() const { return options_; }

 private:
  // For tests only (tests/vision/angle_estimator_stages_test.cpp): reaches the
  // private stages of Algorithm 1 below so each can be tested on its own.
  friend class AngleEstimatorStages;
  // A possible match of Algorithm 1: image point j may be target point i, at
  // circle score score_mm (Dong eq. 19), implying the angle theta (eq. 20).
  struct Candidate {
    int point;   // image point j
    int target;  // target point i
    double score_mm;
    double theta;
  };
  // Residual uv - projection of target point `id` under R = R_cw Rz(theta),
  // and (if J) its derivative d(projection)/d(theta); dR = R_cw Rz'(theta).
  Eigen::Vector2d residual(const Eigen::Matrix3d& R, const Eigen::Matrix3d& dR, int id,
                           const Eigen::Vector2d& uv, Eigen::Vector2d* J) const;

  // Algorithm 1's stages (algorithm1.cpp), one rung of the tau_m ladder.
  AngleEvidence search(const std::vector<Eigen::Vector2d>& uv,
                       const std::vector<Eigen::Vector3d>& rays, double tau_m,
                       std::vector<double>* peak_angles) const;
  std::vector<Eigen::Vector3d> viewingRays(const std::vector<Eigen::Vector2d>& uv) const;
  std::vector<Candidate> circleCandidates(const std::vector<Eigen::Vector2d>& uv,
                                          const std::vector<Eigen::Vector3d>& rays,
                                          double tau_m) const;
  std::vector<int> histogramPeaks(const std::vector<Candidate>& cand) const;
  AngleResult hypothesisAtPeak(const std::vector<Candidate>& cand,
                               const std::vector<Eigen::Vector2d>& uv, double theta_peak) const;
  std::vector<AngleResult> gridShifts(const AngleResult& best,
                                      const std::vector<Eigen::Vector2d>& uv, bool rematch,
                                      double max_misfit_px) const;
  // The four grid shifts (+1, -1 column, +1, -1 row): the turn about the axis
  // that best maps the board onto itself shifted, and what is left of the
  // shift after it (px at the board's distance). Properties of the
  // calibration: where the misfit is large, no shifted labeling can fit.
  void precomputeGridShifts();
  std::array<int, 4> shift_steps_{};
  std::array<double, 4> shift_turn_rad_{}, shift_misfit_px_{};

  AxisCalibration calib_;
  AngleEstimatorOptions options_;
  Eigen::Matrix3d R_cw_;
  std::vector<Eigen::Vector3d> P_w0_;  // target points in world at theta = 0
  std::vector<double> radius_;         // their distance from the axis
  double mismatch_z_ = 0;              // normal quantile of 1 - mismatch_p
  // Calibration-propagated sigma of theta on a grid over the turn (empty if
  // the calibration carries no covariance).
  std::vector<double> sigma_cal_grid_;
  double sigmaCal(double theta) const;
  double gridRatio(const AngleResult& r, const std::vector<Eigen::Vector2d>& uv) const;
  AngleResult rematchAt(const std::vector<Eigen::Vector2d>& uv, double theta) const;
  double insideFraction(const AngleResult& r, const std::vector<Eigen::Vector2d>& uv) const;
};

// Each image point to its nearest predicted corner (`pred`, target id order,
// `cols` per row) within the local grid spacing / spacing_divisor, one-to-one:
// of two points near one corner the nearer keeps it. Ids per point, -1 none.
std::vector<int> matchToPrediction(const std::vector<Eigen::Vector2d>& uv,
                                   const std::vector<Eigen::Vector2d>& pred, int cols,
                                   double spacing_divisor);

// The moved-camera probe (moved_camera.cpp): the corners `uv` matched to the
// board predicted at theta0, then fitted with the angle and a similarity of
// the image (shift, roll, zoom). kCalibrationMismatch where the similarity
// explains them at the calibration's noise and the angle alone does not (a
// camera moved too far for any angle to fit within outlier_px); otherwise
// kTooFewPoints.
AngleResult probeMovedCamera(const AngleEstimator& estimator,
                             const std::vector<Eigen::Vector2d>& uv, double theta0_rad);

}  // namespace gonio::vision
