// calibrateIntrinsics()'s bundle adjustment (Li 2014, sec. 4.3 with the
// selected M-estimator): the stages that build and solve the Ceres problem.
// A translation unit of its own because GCC's inlining budget is per unit:
// beside the other stages it inlined less of the autodiff (Jet) arithmetic
// and a calibration took ~2% more instructions (callgrind).
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>
#include <memory>

#include "intrinsic_calibration_stages.h"

namespace gonio::vision::intrinsic_stages {
namespace {

// Reprojection error of one target point in one view, in the shape of Ceres'
// examples/simple_bundle_adjuster.cc. Parameter blocks: the 9 intrinsics
// (CameraIntrinsics layout) and the view's pose cam_from_target as
// [angle-axis (3), translation (3, mm)]. Residual: projected - observed, pixels.
struct ReprojectionError {
  ReprojectionError(const Eigen::Vector2d& uv, const Eigen::Vector3d& point_in_target)
      : uv(uv), point_in_target(point_in_target) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* cam_from_target, T* residual) const {
    const T X_target[3] = {T(point_in_target.x()), T(point_in_target.y()), T(point_in_target.z())};
    T X_cam[3];
    ceres::AngleAxisRotatePoint(cam_from_target, X_target, X_cam);
    X_cam[0] += cam_from_target[3];
    X_cam[1] += cam_from_target[4];
    X_cam[2] += cam_from_target[5];
    if (!(X_cam[2] > T(0))) return false;  // behind the camera: Ceres rejects the step
    T uv_pred[2];
    projectCameraPoint(intrinsics, X_cam, uv_pred);
    residual[0] = uv_pred[0] - T(uv.x());
    residual[1] = uv_pred[1] - T(uv.y());
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& uv,
                                     const Eigen::Vector3d& point_in_target) {
    return new ceres::AutoDiffCostFunction<ReprojectionError, 2, 9, 6>(
        new ReprojectionError(uv, point_in_target));
  }

  Eigen::Vector2d uv;
  Eigen::Vector3d point_in_target;
};

// One solver stage: the whole problem with `loss`, solved into intr and poses.
std::unique_ptr<ceres::Problem> solveStage(const Target& target,
                                           const std::vector<LabeledView>& views,
                                           const RobustLossOptions& loss, int max_iterations,
                                           const std::vector<int>& fixed, double* intr,
                                           std::vector<PoseParams>* poses,
                                           ceres::Solver::Summary* summary) {
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  auto problem = std::make_unique<ceres::Problem>(problem_options);
  problem->AddParameterBlock(intr, CameraIntrinsics::kNumParams);
  if (!fixed.empty())
    problem->SetManifold(intr, new ceres::SubsetManifold(CameraIntrinsics::kNumParams, fixed));
  for (size_t v = 0; v < views.size(); ++v) {
    problem->AddParameterBlock((*poses)[v].data(), 6);
    for (size_t k = 0; k < views[v].ids.size(); ++k)
      problem->AddResidualBlock(
          ReprojectionError::Create(views[v].uv[k], target.point(views[v].ids[k])),
          makeLossFunction(loss), intr, (*poses)[v].data());
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  solver.max_num_iterations = max_iterations;
  solver.function_tolerance = 1e-12;
  solver.gradient_tolerance = 1e-12;
  solver.parameter_tolerance = 1e-12;
  solver.num_threads = 1;  // deterministic
  solver.logging_type = ceres::SILENT;
  ceres::Solve(solver, problem.get(), summary);
  return problem;
}

}  // namespace

std::vector<double> graduatedScales(double least_squares_rms_px, double scale_px) {
  std::vector<double> scales;
  for (double s = 2.0 * least_squares_rms_px; s > scale_px; s *= 0.5) scales.push_back(s);
  scales.push_back(scale_px);
  return scales;
}

// Least squares first, from the closed form; then, for a robust loss, the
// same problem with the loss scale halved from ~2x the least-squares RMS down
// to c (graduated non-convexity): a re-descending loss started far from the
// solution would otherwise down-weight inliers and outliers alike.
Adjustment adjustBundle(const Target& target, const std::vector<LabeledView>& views,
                        const IntrinsicCalibrationOptions& options, const std::vector<int>& fixed,
                        std::array<double, CameraIntrinsics::kNumParams>* intr,
                        std::vector<PoseParams>* poses) {
  Adjustment out;
  std::vector<double> scales{0.0};  // 0: plain least squares
  ceres::Solver::Summary summary;
  for (size_t stage = 0; stage < scales.size(); ++stage) {
    RobustLossOptions loss = options.loss;
    if (scales[stage] == 0.0)
      loss.type = RobustLossType::kNone;
    else
      loss.scale_px = scales[stage];
    out.problem = solveStage(target, views, loss, options.max_iterations, fixed, intr->data(),
                             poses, &summary);
    if (!summary.IsSolutionUsable()) {
      out.error = "the bundle adjustment failed: " + summary.message;
      return out;
    }
    out.iterations += int(summary.iterations.size()) - 1;
    if (stage == 0 && options.loss.type != RobustLossType::kNone) {
      const double rms = std::sqrt(2.0 * summary.final_cost / out.problem->NumResidualBlocks());
      for (double s : graduatedScales(rms, options.loss.scale_px)) scales.push_back(s);
    }
  }
  out.converged = summary.termination_type != ceres::NO_CONVERGENCE;
  return out;
}

}  // namespace gonio::vision::intrinsic_stages
