// Robust statistics shared by every module: median, MAD, interquartile spread and polynomial
// fits that reject outliers. Eigen and the standard library only.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

namespace disc {

// Median (mean of the two middle values for an even count); NaN for an empty input.
double Median(std::vector<double> v);
// Median absolute deviation from the median, times 1.4826 (the standard deviation for a normal
// distribution); NaN for an empty input.
double MedianAbsDeviation(const std::vector<double>& v);
// Half the interquartile range (linear interpolation between order statistics); 0 for < 2 values.
double HalfInterquartileRange(std::vector<double> v);

// Polynomial p(t) = Σ c_k (t - t_ref)^k of one coordinate.
struct Polynomial {
  double t_ref = 0;
  Eigen::VectorXd c;  // c[k]: coefficient of (t - t_ref)^k
  double sigma = 0;   // robust residual scale (MAD) of the points kept
  std::size_t outliers = 0;
  double Value(double t) const;
  double Derivative(double t, int order) const;
};

struct PolynomialFitOptions {
  // Points whose residual exceeds reject_sigma robust sigmas are dropped and the fit repeated,
  // at most `rounds` times; rounds = 0 is a plain least-squares fit.
  int rounds = 3;
  double reject_sigma = 4;
};

// Least-squares fit of `degree` to (t, y), times scaled for conditioning. Throws InvalidArgument
// when the sizes differ or there are fewer than degree + 2 points (degree + 1 for a plain fit),
// and when the points do not determine the polynomial (too few distinct times).
Polynomial FitPolynomial(const std::vector<double>& t, const std::vector<double>& y, int degree,
                         double t_ref, const PolynomialFitOptions& options = {});

}  // namespace disc
