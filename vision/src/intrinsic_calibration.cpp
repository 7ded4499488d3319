#include "gonio/vision/intrinsic_calibration.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <opencv2/calib3d.hpp>
#include <set>

#include "gonio/vision/covariance.h"
#include "intrinsic_calibration_stages.h"

namespace gonio::vision {
namespace {

constexpr const char* kParamNames[CameraIntrinsics::kNumParams] = {"fx", "fy", "cx", "cy", "k1",
                                                                   "k2", "p1", "p2", "k3"};

std::string fmt(const char* f, double a) {
  char buf[96];
  std::snprintf(buf, sizeof buf, f, a);
  return buf;
}

bool sane(const CameraIntrinsics& c, int w, int h) {
  const auto p = c.params();
  for (double x : p)
    if (!std::isfinite(x)) return false;
  const double size = std::max(w, h);
  return c.fx > 0.05 * size && c.fy > 0.05 * size && c.fx < 1000 * size && c.fy < 1000 * size;
}

Eigen::Vector2d residualOf(const double* intr, const std::array<double, 6>& pose,
                           const Eigen::Vector3d& X_target, const Eigen::Vector2d& uv) {
  double X_cam[3];
  ceres::AngleAxisRotatePoint(pose.data(), X_target.data(), X_cam);
  for (int i = 0; i < 3; ++i) X_cam[i] += pose[3 + i];
  double pred[2];
  projectCameraPoint(intr, X_cam, pred);
  return {pred[0] - uv.x(), pred[1] - uv.y()};
}

}  // namespace

std::string IntrinsicCalibrationOptions::validate() const {
  if (std::string e = loss.validate(); !e.empty()) return e;
  if (max_iterations < 1 || max_iterations > 100000)
    return "max_iterations must be between 1 and 100000, got " + std::to_string(max_iterations);
  return {};
}

namespace intrinsic_stages {

// Indices of the intrinsics the options keep constant (at 0).
std::vector<int> fixedIntrinsics(const IntrinsicCalibrationOptions& o) {
  std::set<int> s;
  if (o.fix_distortion) s.insert({4, 5, 6, 7, 8});
  if (o.fix_tangential) s.insert({6, 7});
  if (o.fix_k3) s.insert(8);
  return {s.begin(), s.end()};
}

std::string checkInput(const Target& target, const std::vector<LabeledView>& views, int width,
                       int height) {
  if (std::string e = target.validate(); !e.empty()) return "target: " + e;
  if (width <= 0 || height <= 0)
    return "the image size must be positive, got " + std::to_string(width) + " x " +
           std::to_string(height);
  if (views.size() < 3)
    return "intrinsic calibration needs at least 3 views of the target (10 or more, tilted in "
           "different directions, are recommended), got " +
           std::to_string(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    const LabeledView& view = views[v];
    const std::string label =
        "view " + std::to_string(v) + (view.name.empty() ? "" : " (" + view.name + ")");
    if (view.ids.size() != view.uv.size())
      return label + ": " + std::to_string(view.ids.size()) + " ids but " +
             std::to_string(view.uv.size()) + " image points";
    if (view.ids.size() < 6)
      return label + " has " + std::to_string(view.ids.size()) +
             " points; each view needs at least 6 (drop it or detect more corners)";
    std::set<int> seen;
    for (size_t k = 0; k < view.ids.size(); ++k) {
      const int id = view.ids[k];
      if (id < 0 || id >= target.numPoints())
        return label + ": point id " + std::to_string(id) + " is outside the target's 0.." +
               std::to_string(target.numPoints() - 1);
      if (!seen.insert(id).second)
        return label + ": point id " + std::to_string(id) + " appears twice";
      if (!view.uv[k].allFinite())
        return label + ": image point of id " + std::to_string(id) + " is not a finite number";
    }
  }
  return {};
}

namespace {

// Planar PnP (IPPE) of one view with camera K, no distortion; false when it
// fails or puts the target behind the camera.
bool planarPose(const std::vector<cv::Point3f>& obj, const std::vector<cv::Point2f>& img,
                const cv::Mat& K, PoseParams* pose) {
  cv::Mat rvec, tvec;
  try {
    if (!cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE))
      return false;
  } catch (const cv::Exception&) {
    return false;
  }
  for (int i = 0; i < 3; ++i) {
    (*pose)[i] = rvec.at<double>(i);
    (*pose)[3 + i] = tvec.at<double>(i);
  }
  for (double x : *pose)
    if (!std::isfinite(x)) return false;
  return (*pose)[5] > 0;
}

// The M-estimator covariance at the solution of `problem` (whose free
// parameters are the n_free tangent columns).
CovarianceEstimate intrinsicCovariance(const RobustLossOptions& loss_options, size_t n_points,
                                       int n_free,
                                       std::array<double, CameraIntrinsics::kNumParams>* intr,
                                       std::vector<PoseParams>* poses, ceres::Problem* problem) {
  const std::unique_ptr<ceres::LossFunction> loss(makeLossFunction(loss_options));
  ceres::Problem::EvaluateOptions eval;
  eval.apply_loss_function = false;
  eval.parameter_blocks.push_back(intr->data());
  for (auto& p : *poses) eval.parameter_blocks.push_back(p.data());
  std::vector<double> r;
  ceres::CRSMatrix J;
  problem->Evaluate(eval, nullptr, &r, nullptr, &J);
  const MEstimatorNormal normal = mEstimatorNormal(r, J, loss.get(), n_points, n_free);
  // sigma2 H^-1, infinite along any direction the views do not determine.
  return covarianceFromNormalMatrix(normal.H, normal.sigma2);
}

}  // namespace

// Start: Zhang's closed form for the camera matrix (cv::initCameraMatrix2D:
// the image of the absolute conic from the views' homographies, principal
// point at the image centre, no distortion), then each view's pose by planar
// PnP (IPPE) with that camera. OpenCV's own refinement is deliberately not
// used: the bundle adjustment below does the refinement, with the robust loss,
// and the comparison with cv::calibrateCamera in the tests stays independent.
// When the closed form fails (parallel views make it degenerate) a pinhole
// with a ~53 deg field of view is used instead and `generic` is set.
Start closedFormStart(const Target& target, const std::vector<LabeledView>& views, int w, int h) {
  std::vector<std::vector<cv::Point3f>> obj(views.size());
  std::vector<std::vector<cv::Point2f>> img(views.size());
  for (size_t v = 0; v < views.size(); ++v)
    for (size_t k = 0; k < views[v].ids.size(); ++k) {
      const Eigen::Vector3d X = target.point(views[v].ids[k]);
      obj[v].emplace_back(float(X.x()), float(X.y()), float(X.z()));
      img[v].emplace_back(float(views[v].uv[k].x()), float(views[v].uv[k].y()));
    }
  Start out;
  CameraIntrinsics c;
  c.width = w;
  c.height = h;
  out.generic = true;
  try {
    const cv::Mat K = cv::initCameraMatrix2D(obj, img, cv::Size(w, h), 1.0);
    c.fx = K.at<double>(0, 0);
    c.fy = K.at<double>(1, 1);
    c.cx = K.at<double>(0, 2);
    c.cy = K.at<double>(1, 2);
    out.generic = !sane(c, w, h);
  } catch (const cv::Exception&) {
  }
  if (out.generic) {
    c.fx = c.fy = std::max(w, h);
    c.cx = 0.5 * (w - 1);
    c.cy = 0.5 * (h - 1);
  }
  const cv::Mat K = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  out.poses.resize(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    out.failed_view = v;
    if (!planarPose(obj[v], img[v], K, &out.poses[v])) return out;
  }
  out.camera = c;
  out.ok = true;
  return out;
}

std::vector<Eigen::Isometry3d> camFromTarget(const std::vector<PoseParams>& poses) {
  std::vector<Eigen::Isometry3d> out(poses.size());
  for (size_t v = 0; v < poses.size(); ++v) {
    const Eigen::Vector3d aa(poses[v][0], poses[v][1], poses[v][2]);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    if (aa.norm() > 0) T.linear() = Eigen::AngleAxisd(aa.norm(), aa.normalized()).matrix();
    T.translation() = Eigen::Vector3d(poses[v][3], poses[v][4], poses[v][5]);
    out[v] = T;
  }
  return out;
}

// RMS as OpenCV's calibrateCamera reports it: sqrt(sum |r|^2 / number of points).
Residuals reprojectionResiduals(const Target& target, const std::vector<LabeledView>& views,
                                const RobustLossOptions& loss, const double* intr,
                                const std::vector<PoseParams>& poses) {
  Residuals out;
  double sum_sq = 0;
  out.view_rms_px.resize(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    double view_sq = 0;
    for (size_t k = 0; k < views[v].ids.size(); ++k) {
      const int id = views[v].ids[k];
      const double r = residualOf(intr, poses[v], target.point(id), views[v].uv[k]).norm();
      const double w = robustWeight(loss, r);
      view_sq += r * r;
      if (w < 0.5) out.downweighted.push_back({int(v), id, r, w});
    }
    sum_sq += view_sq;
    out.points += views[v].ids.size();
    out.view_rms_px[v] = std::sqrt(view_sq / views[v].ids.size());
  }
  out.rms_px = std::sqrt(sum_sq / out.points);
  return out;
}

// In the Gauss-Newton form of Li 2014 eq. 4.16 averaged over residual
// directions (r r^T -> s/2 I):
//   A   = sum_i a_i J_i^T J_i,  a_i = max(0, rho'(s_i) + rho''(s_i) s_i)
//   Cov = kappa A^-1,  kappa = [sum_i rho'_i^2 s_i / (m - n)] / [sum_i a_i / N]
// with N observations, m = 2N residuals, n free parameters. For least squares
// (rho' = 1, rho'' = 0) this is the textbook sigma^2 (J^T J)^-1 with
// sigma^2 = sum |r|^2 / (m - n); outliers that a re-descending loss ignores
// (rho' ~ 0) drop out of both A and kappa.
MEstimatorNormal mEstimatorNormal(const std::vector<double>& residuals, const ceres::CRSMatrix& J,
                                  const ceres::LossFunction* loss, size_t n_points, int n_free) {
  MEstimatorNormal out;
  out.H = Eigen::MatrixXd::Zero(n_free, n_free);
  double sum_a = 0, sum_psi2 = 0;
  // Rows 2i, 2i+1 belong to observation i, in the order they were added.
  for (int obs = 0; 2 * obs + 1 < J.num_rows; ++obs) {
    const double sq =
        residuals[2 * obs] * residuals[2 * obs] + residuals[2 * obs + 1] * residuals[2 * obs + 1];
    double rho[3] = {sq, 1.0, 0.0};
    if (loss) loss->Evaluate(sq, rho);
    const double a = std::max(0.0, rho[1] + rho[2] * sq);
    sum_a += a;
    sum_psi2 += rho[1] * rho[1] * sq;
    for (int row = 2 * obs; row <= 2 * obs + 1; ++row)
      for (int i = J.rows[row]; i < J.rows[row + 1]; ++i)
        for (int j = J.rows[row]; j < J.rows[row + 1]; ++j)
          out.H(J.cols[i], J.cols[j]) += a * J.values[i] * J.values[j];
  }
  const double m_minus_n = 2.0 * double(n_points) - n_free;
  out.sigma2 =
      (m_minus_n > 0 && sum_a > 0) ? (sum_psi2 / m_minus_n) / (sum_a / double(n_points)) : 0.0;
  return out;
}

double maxNormalAngleDeg(const std::vector<Eigen::Isometry3d>& cam_from_target) {
  double max_normal_angle_deg = 0;
  for (size_t a = 0; a < cam_from_target.size(); ++a)
    for (size_t b = a + 1; b < cam_from_target.size(); ++b) {
      const Eigen::Vector3d na = cam_from_target[a].linear().col(2);
      const Eigen::Vector3d nb = cam_from_target[b].linear().col(2);
      max_normal_angle_deg = std::max(max_normal_angle_deg,
                                      std::acos(std::clamp(na.dot(nb), -1.0, 1.0)) * 180.0 / M_PI);
    }
  return max_normal_angle_deg;
}

void appendWarnings(const WarningInput& in, IntrinsicCalibrationResult* result) {
  const CovarianceEstimate& ce = *in.ce;
  const double kIllConditioned = 1e-7;
  auto involved = [&]() {
    std::string names;
    for (size_t t = 0; t < in.free_index.size(); ++t)
      if (std::abs(ce.weakest_direction[t]) > kInvolvedComponent)
        names += (names.empty() ? "" : ", ") + std::string(kParamNames[in.free_index[t]]);
    return names.empty() ? std::string("the view poses") : names;
  };
  if (ce.null_dims > 0) {
    result->warnings.push_back(
        "the views do not determine " + involved() + " (the Jacobian is rank-deficient by " +
        std::to_string(ce.null_dims) +
        "): tilt the target in different directions between views; their stddev is reported "
        "as infinite");
  } else if (ce.reciprocal_condition < kIllConditioned) {
    result->warnings.push_back("the views barely determine " + involved() +
                               " (ill-conditioned Jacobian, reciprocal condition " +
                               fmt("%.1e", ce.reciprocal_condition) +
                               "): tilt the target more and in different directions");
  }
  // Parallel target planes (Zhang 2000, sec. 3.3: a degenerate configuration).
  if (in.max_normal_angle_deg < 5.0)
    result->warnings.push_back(
        "the target plane has nearly the same orientation in every view (largest tilt "
        "between two views " +
        fmt("%.1f", in.max_normal_angle_deg) +
        " deg); focal length and distance cannot be told apart: tilt the target by 20-45 deg "
        "in different directions");
  if (in.views < 5)
    result->warnings.push_back("only " + std::to_string(in.views) +
                               " views; 10 or more with varied tilts give a reliable "
                               "calibration");
  for (int i = 0; i < 2; ++i) {
    const double f = i == 0 ? result->camera.fx : result->camera.fy;
    const double sd = result->stddev[i];
    if (std::isfinite(sd) && sd > 0.01 * std::abs(f))
      result->warnings.push_back(std::string(kParamNames[i]) + " is poorly determined: +/- " +
                                 fmt("%.1f", sd) + " px (" + fmt("%.1f", 100 * sd / std::abs(f)) +
                                 " %, 1 sigma)");
  }
  if (result->downweighted.size() > in.points / 10)
    result->warnings.push_back(
        std::to_string(result->downweighted.size()) + " of " + std::to_string(in.points) +
        " points were down-weighted as outliers: check the corner detection or raise the loss "
        "scale");
}

}  // namespace intrinsic_stages

// The stages in order; each failure keeps what the earlier stages reported.
IntrinsicCalibrationResult calibrateIntrinsics(const Target& target,
                                               const std::vector<LabeledView>& views,
                                               int image_width, int image_height,
                                               const IntrinsicCalibrationOptions& options) {
  using namespace intrinsic_stages;
  IntrinsicCalibrationResult result;
  if (std::string e = options.validate(); !e.empty()) {
    result.error = "calibration options: " + e;
    return result;
  }
  if (std::string e = checkInput(target, views, image_width, image_height); !e.empty()) {
    result.error = e;
    return result;
  }

  Start start = closedFormStart(target, views, image_width, image_height);
  if (!start.ok) {
    const size_t f = start.failed_view;
    result.error = "could not find a starting pose for view " + std::to_string(f) +
                   (views[f].name.empty() ? "" : " (" + views[f].name + ")") +
                   ": are its points in a line, or its ids inconsistent with the target?";
    return result;
  }
  if (start.generic)
    result.warnings.push_back(
        "Zhang's closed form failed on these views (typically because the target is seen "
        "from nearly the same direction in all of them); started from a generic guess");
  const std::vector<int> fixed = fixedIntrinsics(options);
  std::array<double, CameraIntrinsics::kNumParams> intr = start.camera.params();
  for (int i : fixed) intr[i] = 0.0;
  std::vector<PoseParams>& poses = start.poses;

  // Bundle adjustment (Li 2014, sec. 4.3 with the selected M-estimator).
  const Adjustment adj = adjustBundle(target, views, options, fixed, &intr, &poses);
  if (!adj.error.empty()) {
    result.error = adj.error;
    return result;
  }
  result.iterations = adj.iterations;
  if (!adj.converged)
    result.warnings.push_back("the bundle adjustment stopped after " +
                              std::to_string(options.max_iterations) +
                              " iterations without converging (raise max_iterations)");
  result.camera = CameraIntrinsics::fromParams(intr.data(), image_width, image_height);
  result.cam_from_target = camFromTarget(poses);

  Residuals res = reprojectionResiduals(target, views, options.loss, intr.data(), poses);
  result.rms_px = res.rms_px;
  result.view_rms_px = std::move(res.view_rms_px);
  result.downweighted = std::move(res.downweighted);

  // Covariance over the free parameters (fixed intrinsics drop out of the
  // tangent space), infinite along any direction the views do not determine.
  WarningInput warn;
  for (int i = 0; i < CameraIntrinsics::kNumParams; ++i)
    if (std::find(fixed.begin(), fixed.end(), i) == fixed.end()) warn.free_index.push_back(i);
  const int n_intr_free = int(warn.free_index.size());
  const int n_free = n_intr_free + 6 * int(views.size());
  const CovarianceEstimate ce =
      intrinsicCovariance(options.loss, res.points, n_free, &intr, &poses, adj.problem.get());
  for (int t = 0; t < n_intr_free; ++t)
    result.stddev[warn.free_index[t]] = std::sqrt(ce.covariance(t, t));

  warn.ce = &ce;
  warn.max_normal_angle_deg = maxNormalAngleDeg(result.cam_from_target);
  warn.views = views.size();
  warn.points = res.points;
  appendWarnings(warn, &result);
  result.ok = true;
  return result;
}

}  // namespace gonio::vision
