#include "gonio/vision/covariance.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

namespace gonio::vision {

CovarianceEstimate covarianceFromNormalMatrix(const Eigen::MatrixXd& normal, double sigma2) {
  const int n = static_cast<int>(normal.rows());
  CovarianceEstimate out;
  out.covariance = Eigen::MatrixXd::Zero(n, n);
  out.undetermined.assign(n, false);
  out.weakest_direction = Eigen::VectorXd::Zero(n);
  if (n == 0) return out;
  // Jacobi scaling makes the rank test independent of units (px vs mm vs rad).
  // A parameter the residuals do not depend on has a zero diagonal: undetermined.
  Eigen::VectorXd d(n);
  for (int i = 0; i < n; ++i) {
    const double h = normal(i, i);
    out.undetermined[i] = !(h > 0) || !std::isfinite(h);
    d[i] = out.undetermined[i] ? 0.0 : 1.0 / std::sqrt(h);
  }
  const Eigen::MatrixXd hs = d.asDiagonal() * normal * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(hs);
  const Eigen::VectorXd& lambda = eig.eigenvalues();  // ascending
  const Eigen::MatrixXd& v = eig.eigenvectors();
  const double lambda_max = lambda(n - 1);
  Eigen::VectorXd inv_lambda = Eigen::VectorXd::Zero(n);
  for (int k = 0; k < n; ++k) {
    if (lambda_max > 0 && lambda(k) > kRankTolerance * lambda_max) {
      inv_lambda(k) = 1.0 / lambda(k);
      continue;
    }
    ++out.null_dims;  // an unobserved parameter (zero column) is one of these too
    for (int j = 0; j < n; ++j)
      if (std::abs(v(j, k)) > kInvolvedComponent) out.undetermined[j] = true;
  }
  out.reciprocal_condition = lambda_max > 0 ? std::max(0.0, lambda(0)) / lambda_max : 0.0;
  out.weakest_direction = v.col(0);
  out.covariance =
      sigma2 * d.asDiagonal() * v * inv_lambda.asDiagonal() * v.transpose() * d.asDiagonal();
  const double inf = std::numeric_limits<double>::infinity();
  for (int j = 0; j < n; ++j) {
    if (!out.undetermined[j]) {
      out.covariance(j, j) = std::max(0.0, out.covariance(j, j));  // rounding, never NaN stddev
      continue;
    }
    out.covariance.row(j).setZero();
    out.covariance.col(j).setZero();
    out.covariance(j, j) = inf;
  }
  return out;
}

double propagateVariance(const Eigen::RowVectorXd& g, const Eigen::MatrixXd& c) {
  const int n = static_cast<int>(g.size());
  Eigen::RowVectorXd gf = g;
  Eigen::MatrixXd cf = c;
  for (int j = 0; j < n; ++j) {
    if (std::isfinite(c(j, j))) continue;
    if (g(j) != 0) return std::numeric_limits<double>::infinity();
    gf(j) = 0;
    cf.row(j).setZero();
    cf.col(j).setZero();
  }
  return std::max(0.0, (gf * cf * gf.transpose())(0, 0));
}

}  // namespace gonio::vision
