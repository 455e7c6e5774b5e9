// Small-sample statistics of a population of estimates (issue 9: per-seed summaries): the Student
// t distribution and the mean, SD and t-based 95 % interval of the mean. Standard library only.
#pragma once

#include <vector>

namespace disc {

// CDF of Student's t distribution with `dof` > 0 degrees of freedom (regularized incomplete beta
// function, continued fraction). Throws InvalidArgument for dof <= 0; NaN for a NaN t.
double StudentTCdf(double t, double dof);

// Quantile of Student's t distribution: the t with StudentTCdf(t, dof) = p, for 0 < p < 1 and
// dof > 0 (not necessarily an integer). Throws InvalidArgument otherwise. Accurate to ~1e-10.
double StudentTQuantile(double p, double dof);

struct SampleSummary {
  int n = 0;
  double mean = 0;
  double sd = 0;                       // sample SD (n - 1); NaN for n < 2
  double ci95_low = 0, ci95_high = 0;  // mean ± t(0.975, n-1) sd / sqrt(n); NaN for n < 2
};
// Mean, SD and the t interval of the mean; n = 0 gives NaNs.
SampleSummary Summarize(const std::vector<double>& values);

}  // namespace disc
