// calibrateAxis()'s residuals and covariance at the bundle adjustment's
// solution.
#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "axis_calibration_stages.h"

namespace gonio::vision::axis_stages {
namespace {

// The Jacobian of every residual (robust loss applied) at the solution, over
// [intr (all 9), pout (10), theta_1..m-1], dense.
Eigen::MatrixXd evaluateJacobian(AxisParameters* params, ceres::Problem* problem, double* cost) {
  ceres::Problem::EvaluateOptions eo;
  std::vector<double*> pblocks;
  pblocks.push_back(params->intr.data());
  pblocks.push_back(params->pout.data());
  for (size_t i = 1; i < params->theta.size(); ++i) pblocks.push_back(&params->theta[i]);
  eo.parameter_blocks = pblocks;
  eo.apply_loss_function = true;
  // Constant / manifold blocks report zero columns in the evaluated Jacobian
  // only for constant ones; we build J ourselves column-wise instead.
  ceres::CRSMatrix crs;
  std::vector<double> resid;
  // Temporarily free the intrinsics so Evaluate returns their columns.
  double* intr = params->intr.data();
  const bool intr_const = problem->IsParameterBlockConstant(intr);
  if (intr_const) problem->SetParameterBlockVariable(intr);
  if (problem->GetManifold(intr)) problem->SetManifold(intr, nullptr);
  problem->Evaluate(eo, cost, &resid, nullptr, &crs);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int p = crs.rows[r]; p < crs.rows[r + 1]; ++p) J(r, crs.cols[p]) = crs.values[p];
  return J;
}

}  // namespace

AxisResiduals axisResiduals(const Target& target, const std::vector<LabeledView>& views,
                            const RobustLossOptions& loss, const AxisParameters& params) {
  const size_t m = views.size();
  AxisResiduals out;
  out.view_rms_px.assign(m, 0.0);
  std::vector<int> view_n(m, 0);
  double sum2 = 0;
  for (size_t i = 0; i < m; ++i)
    for (size_t k = 0; k < views[i].ids.size(); ++k) {
      double r[2];
      const double Xt[3] = {target.point(views[i].ids[k]).x(), target.point(views[i].ids[k]).y(),
                            0};
      double uv[2];
      projectAxisPoint(params.intr.data(), params.pout.data(), params.theta[i], Xt, uv);
      r[0] = uv[0] - views[i].uv[k].x();
      r[1] = uv[1] - views[i].uv[k].y();
      const double e2 = r[0] * r[0] + r[1] * r[1];
      sum2 += e2;
      ++out.observations;
      out.view_rms_px[i] += e2;
      ++view_n[i];
      const double w = robustWeight(loss, std::sqrt(e2));
      if (w < 0.5)
        out.downweighted.push_back({static_cast<int>(i), views[i].ids[k], std::sqrt(e2), w});
    }
  for (size_t i = 0; i < m; ++i) out.view_rms_px[i] = std::sqrt(out.view_rms_px[i] / view_n[i]);
  out.rms_px = std::sqrt(sum2 / out.observations);
  return out;
}

AxisCovariance axisCovariance(size_t observations, AxisParameters* params, BundleAdjustment* ba) {
  const size_t m = params->theta.size();
  double cost = 0;
  const Eigen::MatrixXd J = evaluateJacobian(params, &ba->problem, &cost);
  // Columns: [intr free, pout (10), theta_1..m-1]
  std::vector<int> cols;
  for (int c = 0; c < 9; ++c)
    if (ba->freedom.isFree(c)) cols.push_back(c);
  for (int c = 9; c < J.cols(); ++c) cols.push_back(c);
  Eigen::MatrixXd Js(J.rows(), cols.size());
  for (size_t c = 0; c < cols.size(); ++c) Js.col(c) = J.col(cols[c]);
  const double dof = std::max<double>(1.0, 2.0 * observations - cols.size());
  const double s2 = 2 * cost / dof;  // residual variance per coordinate
  // s2 (Js^T Js)^-1, infinite along any direction the views do not determine.
  const CovarianceEstimate ce = covarianceFromNormalMatrix(Js.transpose() * Js, s2);
  AxisCovariance out;
  out.theta_stddev_rad.assign(m, 0.0);
  for (size_t c1 = 0; c1 < cols.size(); ++c1)
    for (size_t c2 = 0; c2 < cols.size(); ++c2)
      if (cols[c1] < 19 && cols[c2] < 19)
        out.covariance(cols[c1], cols[c2]) = ce.covariance(c1, c2);
  for (size_t c = 0; c < cols.size(); ++c) {
    const double sd = std::sqrt(ce.covariance(c, c));
    const int col = cols[c];
    if (col < 9)
      out.intrinsics_stddev[col] = sd;
    else if (col >= 19)
      out.theta_stddev_rad[col - 19 + 1] = sd;
  }
  if (ce.null_dims > 0) out.warning = poorlyConstrainedWarning(ce, cols);
  return out;
}

std::string poorlyConstrainedWarning(const CovarianceEstimate& ce, const std::vector<int>& cols) {
  static const char* names[19] = {"fx",        "fy",        "cx",        "cy",        "k1",
                                  "k2",        "p1",        "p2",        "k3",        "rvec_wt.x",
                                  "rvec_wt.y", "rvec_wt.z", "rvec_cw.x", "rvec_cw.y", "rvec_cw.z",
                                  "t",         "T_cw.x",    "T_cw.y",    "T_cw.z"};
  std::ostringstream w;
  w << "the calibration is poorly constrained (reciprocal condition of the normal matrix "
    << ce.reciprocal_condition << "): some combination of parameters is not determined by "
    << "these views, its uncertainty is reported as infinite (mostly";
  int shown = 0;
  for (size_t c = 0; c < cols.size() && shown < 3; ++c)
    if (std::abs(ce.weakest_direction[c]) > 0.3) {
      w << " " << (cols[c] < 19 ? names[cols[c]] : "theta");
      ++shown;
    }
  w << ")";
  return w.str();
}

}  // namespace gonio::vision::axis_stages
