// calibrateAxis()'s bundle adjustment (Dong 2015, eqs. 14-15). A translation
// unit of its own because GCC's inlining budget is per unit: beside the other
// stages it inlined less of the autodiff (Jet) arithmetic (callgrind: ~0.2%
// more instructions for a calibration with known intrinsics).
#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>

#include "axis_calibration_stages.h"

namespace gonio::vision::axis_stages {
namespace {

// Reprojection error of one target point in one view of the rotation sequence
// (Dong 2015, eqs. 14-15). Shape of Ceres' simple_bundle_adjuster.
struct AxisReprojectionError {
  AxisReprojectionError(const Eigen::Vector2d& uv, const Eigen::Vector3d& X_t)
      : u(uv.x()), v(uv.y()), X{X_t.x(), X_t.y(), X_t.z()} {}

  template <typename T>
  bool operator()(const T* intr, const T* pout, const T* theta, T* residual) const {
    const T Xt[3] = {T(X[0]), T(X[1]), T(X[2])};
    T uv[2];
    projectAxisPoint(intr, pout, theta[0], Xt, uv);
    residual[0] = uv[0] - T(u);
    residual[1] = uv[1] - T(v);
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector2d& uv, const Eigen::Vector3d& X_t) {
    return new ceres::AutoDiffCostFunction<AxisReprojectionError, 2, 9, 10, 1>(
        new AxisReprojectionError(uv, X_t));
  }
  double u, v;
  double X[3];
};

}  // namespace

bool IntrinsicsFreedom::isFree(int c) const {
  return free && std::find(fixed.begin(), fixed.end(), c) == fixed.end();
}

IntrinsicsFreedom intrinsicsFreedom(bool estimated, const AxisCalibrationOptions& options) {
  IntrinsicsFreedom f;
  f.free = estimated || options.refine_intrinsics;
  if (f.free) {
    if (options.fix_k3) f.fixed.push_back(8);
    if (options.fix_tangential) f.fixed.push_back(6), f.fixed.push_back(7);
  }
  return f;
}

void adjustBundle(const Target& target, const std::vector<LabeledView>& views,
                  const AxisCalibrationOptions& options, const IntrinsicsFreedom& freedom,
                  AxisParameters* params, BundleAdjustment* ba) {
  ceres::Problem& problem = ba->problem;
  double* intr = params->intr.data();
  for (size_t i = 0; i < views.size(); ++i)
    for (size_t k = 0; k < views[i].ids.size(); ++k) {
      problem.AddResidualBlock(
          AxisReprojectionError::Create(views[i].uv[k], target.point(views[i].ids[k])),
          makeLossFunction(options.loss), intr, params->pout.data(), &params->theta[i]);
      ba->observations.emplace_back(i, k);
    }
  problem.SetParameterBlockConstant(&params->theta[0]);
  ba->freedom = freedom;
  if (!freedom.free)
    problem.SetParameterBlockConstant(intr);
  else if (!freedom.fixed.empty())
    problem.SetManifold(intr, new ceres::SubsetManifold(9, freedom.fixed));
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  ba->iterations = static_cast<int>(summary.iterations.size());
  if (!summary.IsSolutionUsable()) ba->error = "the bundle adjustment failed: " + summary.message;
}

}  // namespace gonio::vision::axis_stages
