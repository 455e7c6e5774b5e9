// Embedded Dormand-Prince 5(4) integrator with error control and 4th-order dense output
// (Hairer, Nørsett & Wanner, "Solving ODEs I", §II.4-II.6), templated on the scalar type.
// Step sizes are chosen from the scalar (value) part, so with ceres::Jet the derivatives are
// the exact derivatives of the discrete scheme actually taken.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "model/dynamics.h"

namespace disc {

struct RkOptions {
  double rtol = 1e-8;
  double atol = 1e-10;
  double h_initial = 0.0;   // 0 = automatic
  double h_max = 0.0;       // 0 = unlimited
  long max_steps = 200000;  // step budget (accepted + rejected)
};

struct RkStats {
  long steps = 0;
  long rejected = 0;
  long rhs_evals = 0;
};

// One accepted step [t0, t0 + h] with its continuous extension.
template <typename T, int N>
struct DenseSegment {
  using Vec = Eigen::Matrix<T, N, 1>;
  double t0 = 0, h = 0;
  Vec r1, r2, r3, r4, r5;  // Hairer's rcont1..5
  const Vec& y0() const { return r1; }
  Vec y1() const { return r1 + r2; }
  Vec Eval(double t) const { return EvalSegment<N>(0, t); }
  // Components [i, i + M) only (a fit's observed positions: 3 of the 8 or 9).
  template <int M>
  Eigen::Matrix<T, M, 1> EvalSegment(int i, double t) const {
    const double th = (t - t0) / h, th1 = 1.0 - th;
    const auto c = [i](const Vec& r) { return r.template segment<M>(i); };
    return c(r1) + th * (c(r2) + th1 * (c(r3) + th * (c(r4) + th1 * c(r5))));
  }
  // One component only, in double: for event location.
  double EvalScalar(int i, double t) const {
    const double th = (t - t0) / h, th1 = 1.0 - th;
    return ScalarOf(r1[i]) +
           th * (ScalarOf(r2[i]) +
                 th1 * (ScalarOf(r3[i]) + th * (ScalarOf(r4[i]) + th1 * ScalarOf(r5[i]))));
  }
};

// Dormand-Prince 5(4) coefficients (Hairer, Norsett & Wanner): the one tableau of the scalar
// integrator below and the batched one (model/batch_simulate.cc).
namespace dopri5 {
inline constexpr double a21 = 1.0 / 5;
inline constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
inline constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
inline constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561,
                        a54 = -212.0 / 729;
inline constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247,
                        a64 = 49.0 / 176, a65 = -5103.0 / 18656;
inline constexpr double a71 = 35.0 / 384, a73 = 500.0 / 1113, a74 = 125.0 / 192,
                        a75 = -2187.0 / 6784, a76 = 11.0 / 84;
inline constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920,
                        e5 = -17253.0 / 339200, e6 = 22.0 / 525, e7 = -1.0 / 40;
inline constexpr double d1 = -12715105075.0 / 11282082432, d3 = 87487479700.0 / 32700410799,
                        d4 = -10690763975.0 / 1880347072, d5 = 701980252875.0 / 199316789632,
                        d6 = -1453857185.0 / 822651844, d7 = 69997945.0 / 29380423;
}  // namespace dopri5

// Integrates dy/dt = f(y) from t0 towards t_end. After each accepted step calls
// observer(segment), which returns false to stop. Returns the final time reached.
// Throws IntegrationError on a non-finite state, a collapsing step size or an exhausted budget.
template <typename T, int N, typename Rhs, typename Observer>
double IntegrateDopri5(const Rhs& f, double t0, Eigen::Matrix<T, N, 1> y, double t_end,
                       const RkOptions& opt, Observer&& observer, RkStats* stats = nullptr) {
  using Vec = Eigen::Matrix<T, N, 1>;
  using namespace dopri5;

  RkStats local;
  RkStats& st = stats ? *stats : local;
  auto norm = [&](const Vec& err, const Vec& ya, const Vec& yb) {
    double s = 0;
    for (int i = 0; i < N; ++i) {
      const double sk =
          opt.atol + opt.rtol * std::max(std::abs(ScalarOf(ya[i])), std::abs(ScalarOf(yb[i])));
      const double q = ScalarOf(err[i]) / sk;
      s += q * q;
    }
    return std::sqrt(s / N);
  };

  Vec k1 = f(y);
  ++st.rhs_evals;
  double t = t0;
  double h = opt.h_initial;
  if (h <= 0) {  // Hairer's starting step heuristic
    double dn0 = 0, dn1 = 0;
    for (int i = 0; i < N; ++i) {
      const double sk = opt.atol + opt.rtol * std::abs(ScalarOf(y[i]));
      dn0 += std::pow(ScalarOf(y[i]) / sk, 2);
      dn1 += std::pow(ScalarOf(k1[i]) / sk, 2);
    }
    dn0 = std::sqrt(dn0 / N);
    dn1 = std::sqrt(dn1 / N);
    h = (dn0 < 1e-5 || dn1 < 1e-5) ? 1e-6 : 0.01 * dn0 / dn1;
    h = std::min(h, t_end - t0);
    const Vec y1 = y + h * k1;
    const Vec k2 = f(y1);
    ++st.rhs_evals;
    double dd = 0;
    for (int i = 0; i < N; ++i) {
      const double sk = opt.atol + opt.rtol * std::abs(ScalarOf(y[i]));
      dd += std::pow((ScalarOf(k2[i]) - ScalarOf(k1[i])) / sk, 2);
    }
    dd = std::sqrt(dd / N) / h;
    const double h1 = (std::max(dn1, dd) <= 1e-15) ? std::max(1e-6, h * 1e-3)
                                                   : std::pow(0.01 / std::max(dn1, dd), 0.2);
    h = std::min(100 * h, h1);
  }
  if (opt.h_max > 0) h = std::min(h, opt.h_max);
  double err_old = 1e-4;
  bool last_rejected = false;
  DenseSegment<T, N> seg;
  while (t < t_end) {
    if (st.steps + st.rejected >= opt.max_steps) {
      throw IntegrationError("step budget of " + std::to_string(opt.max_steps) +
                             " steps exhausted at t = " + std::to_string(t) + " s");
    }
    if (t + h > t_end) h = t_end - t;
    if (!(h > 1e-14 * std::max(1.0, std::abs(t)))) {
      throw IntegrationError("step size collapsed to " + std::to_string(h) +
                             " at t = " + std::to_string(t) + " s");
    }
    // The step and the tableau are plain doubles: with T a ceres::Jet, double x Jet costs half
    // a Jet x Jet product, with the same value and derivatives (a Jet constant's derivative
    // part is zero), and for T = double the operations are the same as with T(...) wrapped.
    const Vec k2 = f(Vec(y + h * (a21 * k1)));
    const Vec k3 = f(Vec(y + h * (a31 * k1 + a32 * k2)));
    const Vec k4 = f(Vec(y + h * (a41 * k1 + a42 * k2 + a43 * k3)));
    const Vec k5 = f(Vec(y + h * (a51 * k1 + a52 * k2 + a53 * k3 + a54 * k4)));
    const Vec ys = y + h * (a61 * k1 + a62 * k2 + a63 * k3 + a64 * k4 + a65 * k5);
    const Vec k6 = f(ys);
    const Vec ynew = y + h * (a71 * k1 + a73 * k3 + a74 * k4 + a75 * k5 + a76 * k6);
    const Vec k7 = f(ynew);
    st.rhs_evals += 6;
    const Vec err = h * (e1 * k1 + e3 * k3 + e4 * k4 + e5 * k5 + e6 * k6 + e7 * k7);
    double en = norm(err, y, ynew);
    if (!std::isfinite(en)) en = 1e10;  // treat as a rejected step, shrink
    if (en <= 1.0) {
      for (int i = 0; i < N; ++i) {
        if (!std::isfinite(ScalarOf(ynew[i]))) {
          throw IntegrationError("non-finite state at t = " + std::to_string(t + h) + " s");
        }
      }
      seg.t0 = t;
      seg.h = h;
      seg.r1 = y;
      seg.r2 = ynew - y;
      seg.r3 = h * k1 - seg.r2;
      seg.r4 = seg.r2 - h * k7 - seg.r3;
      seg.r5 = h * (d1 * k1 + d3 * k3 + d4 * k4 + d5 * k5 + d6 * k6 + d7 * k7);
      ++st.steps;
      t += h;
      y = ynew;
      k1 = k7;  // FSAL
      // PI step control (Hairer's dopri5: beta = 0.04).
      double fac = std::pow(std::max(en, 1e-10), 0.2 - 0.04 * 0.75) * std::pow(err_old, -0.04);
      fac = std::clamp(fac / 0.9, 0.1, 5.0);
      double hn = h / fac;
      if (last_rejected) hn = std::min(hn, h);
      err_old = std::max(en, 1e-4);
      last_rejected = false;
      if (!observer(static_cast<const DenseSegment<T, N>&>(seg))) return t;
      h = hn;
      if (opt.h_max > 0) h = std::min(h, opt.h_max);
    } else {
      ++st.rejected;
      h = h / std::min(5.0, std::pow(en, 0.2 - 0.04 * 0.75) / 0.9);
      last_rejected = true;
    }
  }
  return t;
}

// Root of component i on a segment, given a sign change between ta and tb (bisection + secant).
template <typename T, int N>
double LocateRoot(const DenseSegment<T, N>& seg, int i, double ta, double tb, double value = 0.0) {
  double fa = seg.EvalScalar(i, ta) - value, fb = seg.EvalScalar(i, tb) - value;
  for (int it = 0; it < 200 && tb - ta > 1e-15 * std::max(1.0, std::abs(tb)); ++it) {
    // Illinois-style regula falsi guarded by bisection.
    double tm = tb - fb * (tb - ta) / (fb - fa);
    if (!(tm > ta && tm < tb) || it % 3 == 2) tm = 0.5 * (ta + tb);
    const double fm = seg.EvalScalar(i, tm) - value;
    if (fm == 0) return tm;
    if ((fm < 0) == (fa < 0)) {
      ta = tm;
      fa = fm;
    } else {
      tb = tm;
      fb = fm;
    }
  }
  return 0.5 * (ta + tb);
}

}  // namespace disc
