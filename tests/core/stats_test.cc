// Student t distribution and the population summary (issue 9), against tabulated values.
#include "core/stats.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"

namespace disc {
namespace {

TEST(StudentT, QuantilesMatchTables) {
  // Two-sided 95 % points t(0.975, dof) of the standard tables (R: qt(0.975, dof)).
  const std::pair<double, double> q975[] = {{1, 12.70620474}, {2, 4.30265273},  {3, 3.18244631},
                                            {5, 2.57058184},  {10, 2.22813885}, {30, 2.04227246},
                                            {1e6, 1.95996636}};
  for (const auto& [dof, t] : q975) {
    EXPECT_NEAR(StudentTQuantile(0.975, dof), t, 2e-8 * t) << "dof " << dof;
    EXPECT_NEAR(StudentTQuantile(0.025, dof), -t, 2e-8 * t) << "dof " << dof;
  }
  EXPECT_NEAR(StudentTQuantile(0.95, 3), 2.35336343, 1e-7);
  EXPECT_NEAR(StudentTQuantile(0.995, 4), 4.60409487, 1e-7);
  // A non-integer dof: the quantile inverts the CDF.
  EXPECT_NEAR(StudentTCdf(StudentTQuantile(0.9, 2.5), 2.5), 0.9, 1e-12);
  EXPECT_EQ(StudentTQuantile(0.5, 7), 0.0);
}

TEST(StudentT, CdfMatchesClosedForms) {
  // dof 1 is the Cauchy distribution: F(t) = 1/2 + atan(t)/pi; dof 2: 1/2 + t / (2 sqrt(2 + t²)).
  for (double t : {-5.0, -1.0, -0.2, 0.0, 0.3, 1.0, 4.0, 30.0}) {
    EXPECT_NEAR(StudentTCdf(t, 1), 0.5 + std::atan(t) / M_PI, 1e-12) << t;
    EXPECT_NEAR(StudentTCdf(t, 2), 0.5 + t / (2 * std::sqrt(2 + t * t)), 1e-12) << t;
  }
  EXPECT_THROW(StudentTCdf(1, 0), InvalidArgument);
  EXPECT_THROW(StudentTQuantile(1.0, 3), InvalidArgument);
  EXPECT_THROW(StudentTQuantile(0.5, -1), InvalidArgument);
}

TEST(Summarize, MeanSdAndTIntervalByHand) {
  // {1, 2, 3, 4}: mean 2.5, SD sqrt(5/3), half width t(0.975, 3) SD / 2.
  const SampleSummary s = Summarize({1, 2, 3, 4});
  EXPECT_EQ(s.n, 4);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_NEAR(s.sd, std::sqrt(5.0 / 3.0), 1e-14);
  const double half = 3.18244631 * std::sqrt(5.0 / 3.0) / 2;
  EXPECT_NEAR(s.ci95_low, 2.5 - half, 1e-7);
  EXPECT_NEAR(s.ci95_high, 2.5 + half, 1e-7);
  const SampleSummary one = Summarize({0.3});
  EXPECT_EQ(one.n, 1);
  EXPECT_DOUBLE_EQ(one.mean, 0.3);
  EXPECT_TRUE(std::isnan(one.sd));
  EXPECT_TRUE(std::isnan(one.ci95_low));
  EXPECT_TRUE(std::isnan(Summarize({}).mean));
}

}  // namespace
}  // namespace disc
