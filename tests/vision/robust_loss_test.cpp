#include "gonio/vision/robust_loss.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

using namespace gonio::vision;

namespace {

const RobustLossType kRobust[] = {RobustLossType::kHuber, RobustLossType::kCauchy,
                                  RobustLossType::kWelsch};

// rho, rho', rho'' of a loss at s.
std::array<double, 3> evaluate(const ceres::LossFunction& loss, double s) {
  std::array<double, 3> rho{};
  loss.Evaluate(s, rho.data());
  return rho;
}

// Residual of a line fit: y - (a x + b), one residual per block so the loss
// sees |r|^2.
struct LineResidual {
  LineResidual(double x, double y) : x(x), y(y) {}
  template <typename T>
  bool operator()(const T* ab, T* r) const {
    r[0] = T(y) - (ab[0] * T(x) + ab[1]);
    return true;
  }
  static ceres::CostFunction* Create(double x, double y) {
    return new ceres::AutoDiffCostFunction<LineResidual, 1, 2>(new LineResidual(x, y));
  }
  double x, y;
};

}  // namespace

TEST(RobustLoss, ParseAndNameRoundTrip) {
  for (auto t : {RobustLossType::kNone, RobustLossType::kHuber, RobustLossType::kCauchy,
                 RobustLossType::kWelsch}) {
    const auto parsed = parseRobustLossType(robustLossName(t));
    ASSERT_TRUE(parsed.has_value());
    EXPECT_EQ(*parsed, t);
  }
  EXPECT_FALSE(parseRobustLossType("Welsch").has_value());
  EXPECT_FALSE(parseRobustLossType("tukey").has_value());
  EXPECT_FALSE(parseRobustLossType("").has_value());
}

TEST(RobustLoss, NoneIsPlainLeastSquares) {
  EXPECT_EQ(makeLossFunction({RobustLossType::kNone, 1.0}), nullptr);
  EXPECT_DOUBLE_EQ(robustWeight({RobustLossType::kNone, 1.0}, 100.0), 1.0);
}

TEST(RobustLoss, InvalidScaleIsReportedAndGivesNoLoss) {
  for (auto t : kRobust) {
    for (double c : {0.0, -1.0, std::nan(""), HUGE_VAL}) {
      const RobustLossOptions o{t, c};
      EXPECT_FALSE(o.validate().empty()) << robustLossName(t) << " c=" << c;
      EXPECT_EQ(makeLossFunction(o), nullptr);
    }
    EXPECT_TRUE(RobustLossOptions({t, 2.0}).validate().empty());
  }
  EXPECT_TRUE(RobustLossOptions({RobustLossType::kNone, -1.0}).validate().empty());
}

TEST(RobustLoss, DerivativesMatchFiniteDifferences) {
  for (auto t : kRobust) {
    for (double c : {0.5, 1.0, 3.0}) {
      std::unique_ptr<ceres::LossFunction> loss(makeLossFunction({t, c}));
      ASSERT_NE(loss, nullptr);
      for (double s : {0.01, 0.3, 0.9 * c * c, 1.7 * c * c, 5.0, 40.0}) {
        const double h = 1e-6 * std::max(1.0, s);
        const auto p = evaluate(*loss, s + h), m = evaluate(*loss, s - h), r = evaluate(*loss, s);
        const double d1 = (p[0] - m[0]) / (2 * h), d2 = (p[1] - m[1]) / (2 * h);
        EXPECT_NEAR(r[1], d1, 1e-6 * (1 + std::abs(d1))) << robustLossName(t) << " s=" << s;
        EXPECT_NEAR(r[2], d2, 1e-5 * (1 + std::abs(d2))) << robustLossName(t) << " s=" << s;
      }
    }
  }
}

TEST(RobustLoss, BehavesLikeLeastSquaresNearZero) {
  for (auto t : kRobust) {
    std::unique_ptr<ceres::LossFunction> loss(makeLossFunction({t, 2.0}));
    const auto r = evaluate(*loss, 1e-8);
    EXPECT_NEAR(r[0], 1e-8, 1e-14);
    EXPECT_NEAR(r[1], 1.0, 1e-8);
  }
}

TEST(RobustLoss, WelschMatchesItsDefinition) {
  // rho(s) = c^2 (1 - exp(-s/c^2)), Li 2014 eq. 4.33 (x2 for Ceres' 1/2 rho).
  const double c = 1.5;
  std::unique_ptr<ceres::LossFunction> loss(makeLossFunction({RobustLossType::kWelsch, c}));
  for (double s : {0.0, 1.0, 4.0, 100.0}) {
    const auto r = evaluate(*loss, s);
    EXPECT_NEAR(r[0], c * c * (1 - std::exp(-s / (c * c))), 1e-12);
    EXPECT_NEAR(r[1], std::exp(-s / (c * c)), 1e-12);
  }
  // Bounded cost: a huge outlier costs at most c^2 / 2.
  EXPECT_NEAR(evaluate(*loss, 1e6)[0], c * c, 1e-9);
}

TEST(RobustLoss, WeightIsRhoPrimeOfSquaredResidual) {
  for (auto t : kRobust) {
    const RobustLossOptions o{t, 1.3};
    std::unique_ptr<ceres::LossFunction> loss(makeLossFunction(o));
    for (double r : {0.0, 0.5, 1.3, 2.0, 10.0}) {
      EXPECT_NEAR(robustWeight(o, r), evaluate(*loss, r * r)[1], 1e-12) << robustLossName(t);
      EXPECT_NEAR(robustWeight(o, -r), robustWeight(o, r), 1e-15);
    }
  }
}

TEST(RobustLoss, WeightsAtTheScale) {
  EXPECT_DOUBLE_EQ(robustWeight({RobustLossType::kHuber, 2.0}, 2.0), 1.0);
  EXPECT_DOUBLE_EQ(robustWeight({RobustLossType::kHuber, 2.0}, 4.0), 0.5);
  EXPECT_DOUBLE_EQ(robustWeight({RobustLossType::kCauchy, 2.0}, 2.0), 0.5);
  EXPECT_NEAR(robustWeight({RobustLossType::kWelsch, 2.0}, 2.0), std::exp(-1.0), 1e-15);
  // Re-descending losses give gross outliers (10 c) almost no weight.
  EXPECT_LT(robustWeight({RobustLossType::kCauchy, 1.0}, 10.0), 0.01);
  EXPECT_LT(robustWeight({RobustLossType::kWelsch, 1.0}, 10.0), 1e-40);
}

// y = 0.5 x + 2 with sigma = 0.1 noise and 20 % one-sided gross outliers
// (+5..+15): least squares is pulled off; the re-descending losses are not.
TEST(RobustLoss, RedescendingLossesBeatLeastSquaresOnLineWithOutliers) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::uniform_real_distribution<double> gross(5.0, 15.0);
  std::vector<std::pair<double, double>> pts;
  const int n = 100;
  for (int i = 0; i < n; ++i) {
    const double x = -10 + 20.0 * i / (n - 1);
    double y = 0.5 * x + 2 + noise(rng);
    if (i % 5 == 0) y += gross(rng);
    pts.emplace_back(x, y);
  }
  auto fit = [&](RobustLossType t) {
    // Start from the least-squares solution, as a bundle adjustment starts
    // from a closed form that the outliers have already biased.
    double ab[2] = {0, 0};
    for (int pass = 0; pass < (t == RobustLossType::kNone ? 1 : 2); ++pass) {
      ceres::Problem problem;
      for (auto [x, y] : pts)
        problem.AddResidualBlock(LineResidual::Create(x, y),
                                 pass == 0 ? nullptr : makeLossFunction({t, 0.3}), ab);
      ceres::Solver::Options opts;
      opts.max_num_iterations = 100;
      ceres::Solver::Summary summary;
      ceres::Solve(opts, &problem, &summary);
    }
    return std::array<double, 2>{ab[0], ab[1]};
  };
  // Noise-derived tolerance: sigma_b = 0.1 / sqrt(80) ~ 0.011, so 0.05 is ~4.5 sigma
  // for the intercept; the slope is better determined still.
  const auto ls = fit(RobustLossType::kNone);
  EXPECT_GT(std::abs(ls[1] - 2.0), 1.0) << "outliers should bias least squares";
  for (auto t : {RobustLossType::kCauchy, RobustLossType::kWelsch}) {
    const auto r = fit(t);
    EXPECT_NEAR(r[0], 0.5, 0.01) << robustLossName(t);
    EXPECT_NEAR(r[1], 2.0, 0.05) << robustLossName(t);
  }
}
