// Robust statistics of core/: median, MAD, polynomial fits that reject outliers.
#include "core/robust.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"

namespace disc {
namespace {

TEST(Polynomial, ReproducesACubicExactly) {
  std::vector<double> t, y;
  for (int i = 0; i < 30; ++i) {
    t.push_back(0.001 * i);
    y.push_back(1.5 - 2.0 * t.back() + 30.0 * t.back() * t.back() - 400.0 * std::pow(t.back(), 3));
  }
  const Polynomial p = FitPolynomial(t, y, 3, 0.01);
  EXPECT_NEAR(p.Value(0.0), 1.5, 1e-10);
  EXPECT_NEAR(p.Derivative(0.0, 1), -2.0, 1e-7);
  EXPECT_NEAR(p.Derivative(0.01, 2), 60.0 - 2400.0 * 0.01, 1e-5);
  EXPECT_EQ(p.outliers, 0u);
}

TEST(Polynomial, DropsGrossOutliers) {
  std::vector<double> t, y;
  for (int i = 0; i < 40; ++i) {
    t.push_back(0.001 * i);
    y.push_back(3.0 * t.back() + 1e-4 * std::sin(7.0 * i));  // small deterministic "noise"
  }
  y[5] += 0.05;
  y[20] -= 0.03;
  const Polynomial p = FitPolynomial(t, y, 1, 0.0);
  EXPECT_EQ(p.outliers, 2u);
  EXPECT_NEAR(p.Derivative(0.0, 1), 3.0, 0.01);
  EXPECT_LT(p.sigma, 2e-4);
}

TEST(Polynomial, TooFewPointsThrows) {
  EXPECT_THROW(FitPolynomial({0, 1, 2}, {0, 1, 2}, 2, 0), InvalidArgument);
}

TEST(Polynomial, PlainFitIsExactWithDegreePlusOnePoints) {
  const Polynomial p = FitPolynomial({0, 1, 2}, {1, 2, 5}, 2, 0, {0, 4});
  EXPECT_NEAR(p.Value(3), 10, 1e-12);  // 1 + t^2
  EXPECT_THROW(FitPolynomial({1, 1, 1}, {1, 2, 5}, 2, 0, {0, 4}), InvalidArgument);
}

TEST(RobustStatistics, MedianMadAndSpread) {
  EXPECT_DOUBLE_EQ(Median({3, 1, 2}), 2);
  EXPECT_DOUBLE_EQ(Median({4, 1, 3, 2}), 2.5);
  EXPECT_TRUE(std::isnan(Median({})));
  // |x - 3| = 2, 1, 0, 1, 97: median 1.
  EXPECT_DOUBLE_EQ(MedianAbsDeviation({1, 2, 3, 4, 100}), 1.4826);
  EXPECT_DOUBLE_EQ(HalfInterquartileRange({1, 2, 3, 4, 5}), 1.0);
  EXPECT_DOUBLE_EQ(HalfInterquartileRange({7}), 0.0);
}

}  // namespace
}  // namespace disc
