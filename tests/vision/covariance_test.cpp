// The covariance helper both calibrations use: an undetermined direction has
// infinite variance (never 0), the determined ones the usual sigma2 H^-1, and
// propagation through an undetermined parameter gives infinity.
#include "gonio/vision/covariance.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

using gonio::vision::covarianceFromNormalMatrix;
using gonio::vision::propagateVariance;

namespace {

// J^T J of a random full-rank Jacobian with columns of very different units.
Eigen::MatrixXd randomNormal(int rows, int n, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  Eigen::MatrixXd J(rows, n);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < n; ++c) J(r, c) = g(rng) * std::pow(10.0, c - 2);
  return J.transpose() * J;
}

TEST(Covariance, FullRankIsTheInverseTimesSigma2) {
  std::mt19937_64 rng(3);
  const Eigen::MatrixXd H = randomNormal(40, 5, rng);
  const auto c = covarianceFromNormalMatrix(H, 0.25);
  EXPECT_EQ(c.null_dims, 0);
  const Eigen::MatrixXd expected = 0.25 * H.inverse();
  for (int i = 0; i < 5; ++i) {
    EXPECT_FALSE(c.undetermined[i]);
    for (int j = 0; j < 5; ++j)
      EXPECT_NEAR(c.covariance(i, j), expected(i, j), 1e-9 * std::abs(expected(i, i)));
  }
  EXPECT_GT(c.reciprocal_condition, 0);
}

TEST(Covariance, NullDirectionIsInfiniteAndTheRestFinite) {
  // Parameters 1 and 2 enter only through their sum: x1 - x2 is not determined.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, 1);
  Eigen::MatrixXd J(30, 4);
  for (int r = 0; r < 30; ++r) {
    const double s = g(rng);
    J.row(r) << g(rng), s, s, g(rng);
  }
  const auto c = covarianceFromNormalMatrix(J.transpose() * J, 1.0);
  EXPECT_EQ(c.null_dims, 1);
  EXPECT_TRUE(c.undetermined[1]);
  EXPECT_TRUE(c.undetermined[2]);
  EXPECT_TRUE(std::isinf(c.covariance(1, 1)));
  EXPECT_TRUE(std::isinf(c.covariance(2, 2)));
  EXPECT_FALSE(c.undetermined[0]);
  EXPECT_FALSE(c.undetermined[3]);
  EXPECT_TRUE(std::isfinite(c.covariance(0, 0)) && c.covariance(0, 0) > 0);
  EXPECT_TRUE(std::isfinite(c.covariance(3, 3)) && c.covariance(3, 3) > 0);
  // The determined parameters' variances are those of the problem without the
  // redundant column (x1 + x2 as one parameter): 0 and 3 are unaffected.
  Eigen::MatrixXd Jr(30, 3);
  Jr << J.col(0), J.col(1), J.col(3);
  const Eigen::MatrixXd Cr = (Jr.transpose() * Jr).inverse();
  EXPECT_NEAR(c.covariance(0, 0), Cr(0, 0), 1e-9 * Cr(0, 0));
  EXPECT_NEAR(c.covariance(3, 3), Cr(2, 2), 1e-9 * Cr(2, 2));
  EXPECT_GT(std::abs(c.weakest_direction[1]), 0.5);
}

TEST(Covariance, UnobservedParameterIsInfinite) {
  std::mt19937_64 rng(7);
  Eigen::MatrixXd H = randomNormal(20, 3, rng);
  H.row(1).setZero();
  H.col(1).setZero();
  const auto c = covarianceFromNormalMatrix(H, 1.0);
  EXPECT_TRUE(c.undetermined[1]);
  EXPECT_TRUE(std::isinf(c.covariance(1, 1)));
  EXPECT_TRUE(std::isfinite(c.covariance(0, 0)));
  EXPECT_GE(c.null_dims, 1);
}

TEST(Covariance, PropagationThroughAnInfiniteParameterIsInfinite) {
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(3, 3);
  C(0, 0) = 4;
  C(2, 2) = 1;
  C(0, 2) = C(2, 0) = 1;
  C(1, 1) = std::numeric_limits<double>::infinity();
  Eigen::RowVectorXd g(3);
  g << 1, 0, 2;
  EXPECT_DOUBLE_EQ(propagateVariance(g, C), 4 + 4 * 1 + 4);  // no 0 * inf = NaN
  g << 1, 1e-12, 2;
  EXPECT_TRUE(std::isinf(propagateVariance(g, C)));
}

}  // namespace
