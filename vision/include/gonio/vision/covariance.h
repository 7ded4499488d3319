// Covariance of a least-squares (or M-) estimate from its normal matrix, for
// both calibrations. A direction the data do not determine (an eigenvalue of
// the Jacobi-scaled normal matrix below kRankTolerance of the largest) has
// infinite variance, never 0: every parameter taking part in it (|component|
// of the unit null vector above kInvolvedComponent) gets +inf on the diagonal
// and 0 off it; the determined subspace gets sigma2 H^+ as usual.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace gonio::vision {

struct CovarianceEstimate {
  Eigen::MatrixXd covariance;      // n x n; +inf diagonal where undetermined
  std::vector<bool> undetermined;  // per parameter
  int null_dims = 0;               // number of undetermined directions
  // lambda_min / lambda_max of the Jacobi-scaled normal matrix (0 when singular).
  double reciprocal_condition = 0;
  // Unit eigenvector of the smallest eigenvalue, in Jacobi-scaled coordinates
  // (which parameters a poorly determined direction mixes, for warnings).
  Eigen::VectorXd weakest_direction;
};

inline constexpr double kRankTolerance = 1e-10;
inline constexpr double kInvolvedComponent = 0.05;

// `normal` = J^T W J (symmetric, n x n), `sigma2` = residual variance per
// coordinate. Parameters with a zero diagonal (not observed at all) are
// undetermined.
CovarianceEstimate covarianceFromNormalMatrix(const Eigen::MatrixXd& normal, double sigma2);

// Variance of g x for x with covariance `c`: +inf where g has a nonzero
// component on a parameter of infinite variance (0 * inf is not 0 here).
double propagateVariance(const Eigen::RowVectorXd& g, const Eigen::MatrixXd& c);

}  // namespace gonio::vision
