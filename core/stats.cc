#include "core/stats.h"

#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"

namespace disc {
namespace {

// Continued fraction of the regularized incomplete beta function (modified Lentz).
double BetaContinuedFraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300;
  const double qab = a + b, qap = a + 1, qam = a - 1;
  double c = 1, d = 1 - qab * x / qap;
  if (std::abs(d) < kTiny) d = kTiny;
  d = 1 / d;
  double h = d;
  for (int m = 1; m <= 500; ++m) {
    const int m2 = 2 * m;
    double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
    d = 1 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1 / d;
    h *= d * c;
    aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
    d = 1 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1) < 1e-15) break;
  }
  return h;
}

// I_x(a, b).
double RegularizedBeta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                                a * std::log(x) + b * std::log1p(-x));
  if (x < (a + 1) / (a + b + 2)) return front * BetaContinuedFraction(a, b, x) / a;
  return 1 - front * BetaContinuedFraction(b, a, 1 - x) / b;
}

}  // namespace

double StudentTCdf(double t, double dof) {
  if (!(dof > 0))
    throw InvalidArgument("StudentTCdf: dof = " + std::to_string(dof) + ": must be > 0");
  if (std::isnan(t)) return t;
  if (std::isinf(t)) return t > 0 ? 1.0 : 0.0;
  // P(|T| > |t|) = I_{dof / (dof + t²)}(dof / 2, 1 / 2).
  const double tail = 0.5 * RegularizedBeta(0.5 * dof, 0.5, dof / (dof + t * t));
  return t >= 0 ? 1 - tail : tail;
}

double StudentTQuantile(double p, double dof) {
  if (!(p > 0 && p < 1)) {
    throw InvalidArgument("StudentTQuantile: p = " + std::to_string(p) + ": must be in (0, 1)");
  }
  if (!(dof > 0)) {
    throw InvalidArgument("StudentTQuantile: dof = " + std::to_string(dof) + ": must be > 0");
  }
  if (p == 0.5) return 0;
  if (p < 0.5) return -StudentTQuantile(1 - p, dof);
  // Bracket, then bisect on the CDF (monotone); the upper bound doubles until it covers p.
  double lo = 0, hi = 1;
  while (StudentTCdf(hi, dof) < p && hi < 1e300) {
    lo = hi;
    hi *= 2;
  }
  for (int k = 0; k < 200 && hi - lo > 1e-12 * std::max(1.0, hi); ++k) {
    const double m = 0.5 * (lo + hi);
    (StudentTCdf(m, dof) < p ? lo : hi) = m;
  }
  return 0.5 * (lo + hi);
}

SampleSummary Summarize(const std::vector<double>& values) {
  SampleSummary s;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  s.n = static_cast<int>(values.size());
  if (s.n == 0) {
    s.mean = s.sd = s.ci95_low = s.ci95_high = nan;
    return s;
  }
  double sum = 0;
  for (double v : values) sum += v;
  s.mean = sum / s.n;
  if (s.n < 2) {
    s.sd = s.ci95_low = s.ci95_high = nan;
    return s;
  }
  double ss = 0;
  for (double v : values) ss += (v - s.mean) * (v - s.mean);
  s.sd = std::sqrt(ss / (s.n - 1));
  const double half = StudentTQuantile(0.975, s.n - 1) * s.sd / std::sqrt(double(s.n));
  s.ci95_low = s.mean - half;
  s.ci95_high = s.mean + half;
  return s;
}

}  // namespace disc
