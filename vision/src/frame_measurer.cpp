#include "gonio/vision/frame_measurer.h"

namespace gonio::vision {

std::string FrameMeasurerOptions::validate() const {
  if (std::string why = estimator.validate(); !why.empty()) return why;
  return tracker.validate();
}

FrameMeasurer::FrameMeasurer(const AxisCalibration& calibration,
                             const FrameMeasurerOptions& options)
    : est_(calibration, options.estimator), options_(options) {}

// Tracking stage: the labeled corners near their prediction, gated; nothing
// when too few were found (the caller falls back to detection).
std::optional<AngleResult> FrameMeasurer::track(const cv::Mat& gray, double theta0) const {
  const TrackedCorners tc = trackCorners(est_, gray, theta0, options_.tracker);
  if (!tc.usable(options_.tracker)) return std::nullopt;
  return est_.estimateLabeled(tc.uv, tc.ids, theta0);
}

AngleResult FrameMeasurer::detect(const cv::Mat& gray) const {
  std::vector<Eigen::Vector2d> uv;
  for (const Corner& c : detectCorners(gray, options_.tracker.detector)) uv.push_back(c.uv);
  return est_.estimate(uv);
}

FrameMeasurer::Output FrameMeasurer::measure(const cv::Mat& gray, std::optional<double> expected) {
  Output out;
  if (options_.tracking && locked_) {
    std::optional<AngleResult> r = track(gray, expected.value_or(last_theta_));
    if (r && r->ok()) {
      last_theta_ = r->theta_rad;
      out.result = std::move(*r);
      out.tracked = true;
      return out;
    }
    locked_ = false;  // lost, or refused: full detection decides
  }
  out.result = detect(gray);
  if (out.result.ok()) {
    locked_ = true;
    last_theta_ = out.result.theta_rad;
  }
  return out;
}

AngleResult FrameMeasurer::measurePoints(const std::vector<Eigen::Vector2d>& uv) const {
  return est_.estimate(uv);
}

bool MismatchAlarm::update(AngleStatus s) {
  if (s == AngleStatus::kCalibrationMismatch || s == AngleStatus::kResidual) {
    fits_ = 0;
    if (++misfits_ >= frames_) raised_ = true;
  } else if (s == AngleStatus::kOk) {
    misfits_ = 0;
    if (++fits_ >= frames_) raised_ = false;
  }
  return raised_;
}

}  // namespace gonio::vision
