#include "core/robust.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"

namespace disc {

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  double med = v[m];
  if (v.size() % 2 == 0) med = 0.5 * (med + *std::max_element(v.begin(), v.begin() + m));
  return med;
}

double MedianAbsDeviation(const std::vector<double>& v) {
  const double m = Median(v);
  std::vector<double> d;
  d.reserve(v.size());
  for (double x : v) d.push_back(std::abs(x - m));
  return 1.4826 * Median(std::move(d));
}

double HalfInterquartileRange(std::vector<double> v) {
  if (v.size() < 2) return 0;
  std::sort(v.begin(), v.end());
  const auto q = [&](double p) {
    const double x = p * static_cast<double>(v.size() - 1);
    const std::size_t i = static_cast<std::size_t>(x);
    const double f = x - static_cast<double>(i);
    return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
  };
  return 0.5 * (q(0.75) - q(0.25));
}

double Polynomial::Value(double t) const { return Derivative(t, 0); }

double Polynomial::Derivative(double t, int order) const {
  const double s = t - t_ref;
  double sum = 0;
  for (int k = static_cast<int>(c.size()) - 1; k >= order; --k) {
    double f = 1;
    for (int j = 0; j < order; ++j) f *= (k - j);
    sum = sum * s + f * c[k];
  }
  return sum;
}

Polynomial FitPolynomial(const std::vector<double>& t, const std::vector<double>& y, int degree,
                         double t_ref, const PolynomialFitOptions& options) {
  const std::size_t n = t.size();
  const std::size_t need = static_cast<std::size_t>(degree) + (options.rounds > 0 ? 2 : 1);
  if (degree < 0 || n != y.size() || n < need) {
    throw InvalidArgument("FitPolynomial: " + std::to_string(n) + " points (" +
                          std::to_string(y.size()) + " values): need at least " +
                          std::to_string(need) + " for degree " + std::to_string(degree));
  }
  double span = 0;
  for (double ti : t) span = std::max(span, std::abs(ti - t_ref));
  if (!(span > 0)) span = 1;
  std::vector<char> use(n, 1);
  Polynomial fit;
  fit.t_ref = t_ref;
  for (int round = 0; round <= options.rounds; ++round) {
    std::size_t m = 0;
    for (char u : use) m += u;
    if (m < need) break;
    Eigen::MatrixXd a(m, degree + 1);
    Eigen::VectorXd b(m);
    for (std::size_t i = 0, row = 0; i < n; ++i) {
      if (!use[i]) continue;
      const double s = (t[i] - t_ref) / span;  // scaled for conditioning
      double p = 1;
      for (int k = 0; k <= degree; ++k, p *= s) a(row, k) = p;
      b[row++] = y[i];
    }
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
    if (qr.rank() < degree + 1) {
      throw InvalidArgument("FitPolynomial: singular fit (points at too few distinct times)");
    }
    const Eigen::VectorXd cs = qr.solve(b);
    fit.c.resize(degree + 1);
    for (int k = 0; k <= degree; ++k) fit.c[k] = cs[k] / std::pow(span, k);
    std::vector<double> res(n), abs_in;
    for (std::size_t i = 0; i < n; ++i) {
      res[i] = y[i] - fit.Value(t[i]);
      if (use[i]) abs_in.push_back(std::abs(res[i]));
    }
    fit.sigma = 1.4826 * Median(abs_in);
    if (round == options.rounds) break;
    bool changed = false;
    const double limit = std::max(options.reject_sigma * fit.sigma, 1e-12);
    for (std::size_t i = 0; i < n; ++i) {
      const char u = std::abs(res[i]) <= limit;
      if (u != use[i]) changed = true;
      use[i] = u;
    }
    if (!changed) break;
  }
  fit.outliers = 0;
  for (char u : use) fit.outliers += !u;
  return fit;
}

}  // namespace disc
