#include "ballistic/ballistic.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <type_traits>

#include "ballistic/ballistic_internal.h"
#include "core/error.h"
#include "core/format.h"
#include "core/robust.h"
#include "core/units.h"

namespace disc {
namespace {

constexpr std::size_t kMinPoints = 8;
constexpr double kRejectSigma = 4.0;
constexpr int kRejectRounds = 4;

}  // namespace

namespace ballistic_internal {

PointMassProblem::PointMassProblem(const std::vector<double>& t,
                                   const std::vector<Eigen::Vector3d>& r, int dims,
                                   const BallisticOptions& o)
    : t_(t), r_(r), dims_(dims), g_(o.g_m_s2), s_(o.spin_axis_sign) {
  keep_.assign(t.size(), 1);
}

std::size_t PointMassProblem::NumKept() const {
  return static_cast<std::size_t>(std::count(keep_.begin(), keep_.end(), 1));
}

Eigen::Vector3d PointMassProblem::MagnusVector(const Eigen::VectorXd& p) const {
  if (dims_ == 2) return Eigen::Vector3d(0, 0, p[WIndex()]);
  return p.segment<3>(WIndex());
}

void PointMassProblem::Unpack(const Eigen::VectorXd& p, Eigen::Vector3d* r0,
                              Eigen::Vector3d* v0) const {
  r0->setZero();
  v0->setZero();
  for (int d = 0; d < dims_; ++d) {
    (*r0)[d] = p[d];
    (*v0)[d] = p[dims_ + d];
  }
}

namespace {

// [x]_x: the matrix of y -> x cross y.
Eigen::Matrix3d Skew(const Eigen::Vector3d& x) {
  Eigen::Matrix3d m;
  m << 0, -x.z(), x.y(), x.z(), 0, -x.x(), -x.y(), x.x(), 0;
  return m;
}

}  // namespace

// The one RK4 integration of the model. With kCols > 0 it also carries the forward sensitivities
// S_r = dr/dq, S_v = dv/dq (3 x kCols) of q = (v0, k_D, w), the parameters after r0 (7 in 3-D, 4
// in 2-D; in 2-D the z rows stay 0): a does not depend on r, so dr/dr0 = I and dv/dr0 = 0 at all
// times and need not be carried. Differentiating the discrete map itself: each stage
// v_k = v + c h a_{k-1} gives S_vk = S_v + c h J_{k-1}, with J_k = da/dv(v_k) S_vk + da/dq(v_k),
// and the step's sums give S_r += h/6 (S_v + 2 S_v2 + 2 S_v3 + S_v4), S_v += h/6 (J1 + 2 J2 +
// 2 J3 + J4). The step size h depends on p only through an integer step count, constant almost
// everywhere, so this is the exact Jacobian of the positions Predict returns (to rounding). For
// a = g - k_D |v| v + s |v| (w x v):
//   da/dv   = -k_D (|v| I + v v^T / |v|) + s ((w x v) v^T / |v| + |v| [w]_x)   (0 at v = 0,
//             where |v| v and |v| (w x v) are of second order),
//   da/dk_D = -|v| v,  da/dw = -s |v| [v]_x  (2-D: the k_M column s |v| (z_hat x v)).
template <int kCols>
void PointMassProblem::Integrate(const Eigen::VectorXd& p, std::vector<Eigen::Vector3d>* pos,
                                 std::vector<double>* speed, Eigen::MatrixXd* jac) const {
  static_assert(kCols == 0 || kCols == 4 || kCols == 7, "sensitivities of q in 2-D or 3-D");
  using Sens = Eigen::Matrix<double, 3, kCols>;
  Eigen::Vector3d r, v;
  Unpack(p, &r, &v);
  const double k_d = p[KdIndex()];
  const Eigen::Vector3d w = MagnusVector(p);
  const Eigen::Vector3d g(0, -g_, 0);
  auto accel = [&](const Eigen::Vector3d& vel) -> Eigen::Vector3d {
    const double speed_v = vel.norm();
    return g - k_d * speed_v * vel + s_ * speed_v * w.cross(vel);
  };
  const int kd = KdIndex() - dims_, wi = WIndex() - dims_;  // columns of k_D and w in q
  const Eigen::Matrix3d w_cross = Skew(w);
  // J = da/dv(vel) s_vel + da/dq(vel); generic, so that it is instantiated only where called
  // (not for kCols = 0).
  auto accel_sens = [&](const Eigen::Vector3d& vel, const auto& s_vel) {
    using S = std::decay_t<decltype(s_vel)>;
    const double speed_v = vel.norm();
    S j = S::Zero();
    if (speed_v > 0) {
      const Eigen::RowVector3d u = vel.transpose() / speed_v;
      const Eigen::Matrix3d a_v = -k_d * (speed_v * Eigen::Matrix3d::Identity() + vel * u) +
                                  s_ * (w.cross(vel) * u + speed_v * w_cross);
      j.noalias() = a_v * s_vel;
    }
    j.col(kd) -= speed_v * vel;
    if constexpr (kCols == 7) {
      j.template middleCols<3>(wi) -= (s_ * speed_v) * Skew(vel);
    } else if constexpr (kCols == 4) {
      j.col(wi) += (s_ * speed_v) * Eigen::Vector3d::UnitZ().cross(vel);
    }
    return j;
  };
  Sens s_r = Sens::Zero(), s_v = Sens::Zero();
  Eigen::Index row = 0;
  auto store_rows = [&](std::size_t i) {
    if (!keep_[i]) return;
    jac->block(row, 0, dims_, dims_).setIdentity();
    jac->block(row, dims_, dims_, kCols) = s_r.topRows(dims_);
    row += dims_;
  };
  if constexpr (kCols > 0) {
    for (int d = 0; d < dims_; ++d) s_v(d, d) = 1;  // dv0/dv0
    jac->resize(dims_ * NumKept(), dims_ + kCols);
    store_rows(0);
  }
  // Step: RK4's global error scales as (h / tau)^4 with tau the shortest time scale of the
  // aerodynamic terms, 1/(k V) with V bounded by |v0| + g T over the track; gravity alone is a
  // constant acceleration, which RK4 integrates exactly, so it sets no step (a V/g scale did,
  // and made tracks with a wrong, slow clock take minutes). h <= tau / 25 and <= 1 ms bounds the
  // error by (1/25)^4 ~ 3e-6 of the displacement, far below any tracking noise; at most 100 steps
  // per observation interval bound the cost of absurd parameter values during the search.
  // (tau / 100 before: 2.4 steps per 0.5 ms interval on bench_fitting's seed tracks, now 1, and
  // their k_D and k_M moved by less than 1e-8 of their standard errors; on the real seed track
  // in ../shared/data not at all.)
  const double span = t_.empty() ? 0.0 : t_.back() - t_.front();
  const double v_scale = v.norm() + g_ * span;
  const double rate = (std::abs(k_d) + w.norm()) * v_scale;
  const double h_max = std::min(1e-3, 0.04 / std::max(rate, 1e-9));
  pos->resize(t_.size());
  if (speed) speed->resize(t_.size());
  (*pos)[0] = r;
  if (speed) (*speed)[0] = v.norm();
  for (std::size_t i = 1; i < t_.size(); ++i) {
    const double dt = t_[i] - t_[i - 1];
    const int steps = std::clamp(static_cast<int>(std::ceil(dt / h_max)), 1, 100);
    const double h = dt / steps;
    for (int k = 0; k < steps; ++k) {
      const Eigen::Vector3d a1 = accel(v);
      const Eigen::Vector3d v2 = v + 0.5 * h * a1;
      const Eigen::Vector3d a2 = accel(v2);
      const Eigen::Vector3d v3 = v + 0.5 * h * a2;
      const Eigen::Vector3d a3 = accel(v3);
      const Eigen::Vector3d v4 = v + h * a3;
      const Eigen::Vector3d a4 = accel(v4);
      if constexpr (kCols > 0) {
        const Sens j1 = accel_sens(v, s_v);
        const Sens s_v2 = s_v + (0.5 * h) * j1;
        const Sens j2 = accel_sens(v2, s_v2);
        const Sens s_v3 = s_v + (0.5 * h) * j2;
        const Sens j3 = accel_sens(v3, s_v3);
        const Sens s_v4 = s_v + h * j3;
        const Sens j4 = accel_sens(v4, s_v4);
        s_r += (h / 6.0) * (s_v + 2.0 * s_v2 + 2.0 * s_v3 + s_v4);
        s_v += (h / 6.0) * (j1 + 2.0 * j2 + 2.0 * j3 + j4);
      }
      r += h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4);
      v += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    }
    (*pos)[i] = r;
    if (speed) (*speed)[i] = v.norm();
    if constexpr (kCols > 0) store_rows(i);
  }
}

void PointMassProblem::Predict(const Eigen::VectorXd& p, std::vector<Eigen::Vector3d>* pos,
                               std::vector<double>* speed) const {
  Integrate<0>(p, pos, speed, nullptr);
}

Eigen::VectorXd PointMassProblem::Residuals(const Eigen::VectorXd& p) const {
  std::vector<Eigen::Vector3d> pos;
  Predict(p, &pos, nullptr);
  Eigen::VectorXd res(dims_ * NumKept());
  Eigen::Index j = 0;
  for (std::size_t i = 0; i < t_.size(); ++i) {
    if (!keep_[i]) continue;
    for (int d = 0; d < dims_; ++d) res[j++] = pos[i][d] - r_[i][d];
  }
  return res;
}

// One integration with sensitivities in place of NumParams() + 1 for forward differences (and
// exact, where those carried sqrt(eps) errors).
Eigen::MatrixXd PointMassProblem::Jacobian(const Eigen::VectorXd& p) const {
  std::vector<Eigen::Vector3d> pos;
  Eigen::MatrixXd jac;
  if (dims_ == 3) {
    Integrate<7>(p, &pos, nullptr, &jac);
  } else {
    Integrate<4>(p, &pos, nullptr, &jac);
  }
  return jac;
}

}  // namespace ballistic_internal

namespace {

using ballistic_internal::PointMassProblem;

// Levenberg-Marquardt on the column-scaled Jacobian (Marquardt's diagonal damping). Returns
// false when the cost is not finite.
//
// Converged when an accepted step lowers chi^2 = cost / sigma^2, sigma^2 = cost / (m - p), by at
// most chi2_change (1e-6: the parameters then sit within about 1e-3 standard errors of the
// optimum), or when a step's cost differs from the current one only at the level of the
// integration's rounding (1e-9 relative; the point-mass integration's rounding measured about
// 1e-11): a smaller change cannot be told apart. Before, the test was a 1e-12 relative change of
// the cost, below that rounding, and a fit ended in up to 12 rejected steps with growing damping; a
// track took 9-28 iterations, each 11 integrations, where 4-8 reach the same estimate.
bool Solve(PointMassProblem* prob, Eigen::VectorXd* p, int max_iterations, double chi2_change) {
  Eigen::VectorXd res = prob->Residuals(*p);
  double cost = res.squaredNorm();
  if (!std::isfinite(cost)) return false;
  const double dof = std::max<double>(1.0, static_cast<double>(res.size()) - p->size());
  double lambda = 1e-4;
  for (int it = 0; it < max_iterations; ++it) {
    const Eigen::MatrixXd jac = prob->Jacobian(*p);
    Eigen::VectorXd col = jac.colwise().norm().transpose();
    for (Eigen::Index j = 0; j < col.size(); ++j) {
      if (!(col[j] > 0)) col[j] = 1;
    }
    const Eigen::MatrixXd js = jac * col.cwiseInverse().asDiagonal();
    const Eigen::MatrixXd a = js.transpose() * js;
    const Eigen::VectorXd grad = js.transpose() * res;
    bool accepted = false, converged = false;
    for (int tries = 0; tries < 12 && !accepted; ++tries) {
      Eigen::MatrixXd damped = a;
      damped.diagonal() += lambda * a.diagonal();
      const Eigen::VectorXd step_s = -damped.ldlt().solve(grad);
      const Eigen::VectorXd step = step_s.cwiseQuotient(col);
      Eigen::VectorXd q = *p + step;
      const Eigen::VectorXd res_q = prob->Residuals(q);
      const double cost_q = res_q.squaredNorm();
      if (std::isfinite(cost_q) && cost_q <= cost) {
        converged = (cost - cost_q) * dof <= chi2_change * cost_q || cost - cost_q <= 1e-9 * cost ||
                    step_s.norm() <= 1e-10 * (1.0 + (p->cwiseProduct(col)).norm());
        *p = q;
        res = res_q;
        cost = cost_q;
        lambda = std::max(lambda / 10, 1e-12);
        accepted = true;
      } else if (std::isfinite(cost_q) && cost_q - cost <= 1e-9 * cost) {
        converged = true;  // a rise at the rounding level: at the optimum
        break;
      } else {
        lambda *= 10;
      }
    }
    if (!accepted || converged) break;
  }
  return true;
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / v.size();
}

// Tracking-noise scale: residuals of local cubics over short non-overlapping windows, robust
// (MAD) per coordinate and corrected for the degrees of freedom the fits take; the root mean
// square over the coordinates.
double NoiseEstimate(const std::vector<double>& t, const std::vector<Eigen::Vector3d>& r,
                     int dims) {
  const std::size_t n = t.size();
  const std::size_t w = std::min<std::size_t>(n, 15);
  const int degree = w >= 10 ? 3 : 2;
  double sum2 = 0;
  for (int d = 0; d < dims; ++d) {
    std::vector<double> res;
    for (std::size_t i0 = 0; i0 + w <= n; i0 += w) {
      std::vector<double> tt(t.begin() + i0, t.begin() + i0 + w), yy;
      for (std::size_t i = i0; i < i0 + w; ++i) yy.push_back(r[i][d]);
      const double tc = 0.5 * (tt.front() + tt.back());
      const Polynomial poly = FitPolynomial(tt, yy, degree, tc);
      for (std::size_t i = 0; i < w; ++i) res.push_back(yy[i] - poly.Value(tt[i]));
    }
    const double sigma = MedianAbsDeviation(res) * std::sqrt(double(w) / double(w - degree - 1));
    sum2 += sigma * sigma;
  }
  return std::sqrt(sum2 / dims);
}

}  // namespace

void BallisticOptions::Validate() const {
  auto fail = [](const std::string& field, double v, const std::string& rule) {
    throw InvalidArgument("BallisticOptions." + field + " = " + FormatSig(v) + ": " + rule);
  };
  if (!(std::isfinite(g_m_s2) && g_m_s2 >= 0)) fail("g_m_s2", g_m_s2, "must be finite and >= 0");
  if (spin_axis_sign != 1.0 && spin_axis_sign != -1.0) {
    fail("spin_axis_sign", spin_axis_sign, "must be +1 or -1");
  }
  if (max_iterations < 1) fail("max_iterations", max_iterations, "must be >= 1");
}

double CoefficientFromBallistic(double k_per_m, double mass_kg, double area_m2, double rho_kg_m3) {
  // Thesis eqs. 3.1-3.4: C = 2 m k / (rho A).
  return 2.0 * mass_kg * k_per_m / (rho_kg_m3 * area_m2);
}

double EdgeOnArea(double radius_m, double thickness_m) { return 2.0 * radius_m * thickness_m; }

BallisticEstimate EstimateBallistic(const std::vector<double>& t_s,
                                    const std::vector<Eigen::Vector3d>& r_m, bool has_z,
                                    const BallisticOptions& options) {
  options.Validate();
  if (t_s.size() != r_m.size()) {
    throw InvalidArgument("EstimateBallistic: " + std::to_string(t_s.size()) + " times but " +
                          std::to_string(r_m.size()) + " positions");
  }
  BallisticEstimate b;
  const std::size_t n = t_s.size();
  const int dims = has_z ? 3 : 2;
  if (n < kMinPoints) {
    b.note = "too few points (" + std::to_string(n) + " < " + std::to_string(kMinPoints) + ")";
    return b;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(t_s[i]) || !r_m[i].allFinite() || (i > 0 && !(t_s[i] > t_s[i - 1]))) {
      b.note = "times must be finite and increasing and positions finite (point " +
               std::to_string(i) + ")";
      return b;
    }
  }
  const double t0 = t_s.front();
  const double s = options.spin_axis_sign;
  const Eigen::Vector3d g(0, -options.g_m_s2, 0);

  // Start values from robust polynomial fits: r0 and v0 from a cubic (quadratic for short
  // tracks) over the first 50 ms, k_D and k_M from local quadratics (thesis §3.1's route).
  Eigen::Vector3d r0 = Eigen::Vector3d::Zero(), v0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  double kd_start = 0, km_start = 0;
  try {
    auto coord = [&](std::size_t i0, std::size_t i1, int d) {
      std::vector<double> tt(t_s.begin() + i0, t_s.begin() + i1), yy;
      for (std::size_t i = i0; i < i1; ++i) yy.push_back(r_m[i][d]);
      return std::make_pair(tt, yy);
    };
    std::size_t m0 = 0;
    while (m0 < n && t_s[m0] - t0 <= 0.05) ++m0;
    m0 = std::max(m0, std::min<std::size_t>(n, 12));
    const int deg0 = m0 >= 12 ? 3 : 2;
    for (int d = 0; d < dims; ++d) {
      const auto [tt, yy] = coord(0, m0, d);
      const Polynomial poly = FitPolynomial(tt, yy, deg0, t0);
      r0[d] = poly.Value(t0);
      v0[d] = poly.Derivative(t0, 1);
    }
    const std::size_t w = std::clamp<std::size_t>(n / 2, 7, 61);
    const std::size_t stride = std::max<std::size_t>(1, w / 4);
    std::vector<Eigen::Vector3d> us, perps;
    std::vector<double> kd, speeds;
    Eigen::Vector3d axis_sum = Eigen::Vector3d::Zero();
    for (std::size_t i0 = 0; i0 + w <= n; i0 += stride) {
      const double tc = 0.5 * (t_s[i0] + t_s[i0 + w - 1]);
      Eigen::Vector3d v = Eigen::Vector3d::Zero(), a = Eigen::Vector3d::Zero();
      for (int d = 0; d < dims; ++d) {
        const auto [tt, yy] = coord(i0, i0 + w, d);
        const Polynomial poly = FitPolynomial(tt, yy, 2, tc);
        v[d] = poly.Derivative(tc, 1);
        a[d] = poly.Derivative(tc, 2);
      }
      const double speed = v.norm();
      if (!(speed > 0)) continue;
      const Eigen::Vector3d u = v / speed;
      const Eigen::Vector3d aero = a - g;  // thesis §3.1: subtract gravity
      const double a_par = -aero.dot(u);
      const Eigen::Vector3d perp = aero + a_par * u;
      // perp = s k_M V^2 (m x u) for m perpendicular to u, so u x perp points along s k_M m.
      axis_sum += u.cross(perp);
      kd.push_back(a_par / (speed * speed));
      us.push_back(u);
      perps.push_back(perp / (speed * speed));
    }
    if (kd.empty()) {
      b.note = "no window for the local polynomial fits (is the track moving?)";
      return b;
    }
    if (dims == 3) {
      const Eigen::Vector3d lift_axis = v0.cross(Eigen::Vector3d::UnitY());
      axis = axis_sum.norm() > 0    ? axis_sum.normalized()
             : lift_axis.norm() > 0 ? lift_axis.normalized()
                                    : Eigen::Vector3d::UnitZ();
    }
    std::vector<double> km;
    for (std::size_t i = 0; i < us.size(); ++i) km.push_back(s * perps[i].dot(axis.cross(us[i])));
    kd_start = Median(kd);
    km_start = Median(km);
    b.noise_m = NoiseEstimate(t_s, r_m, dims);
  } catch (const InvalidArgument& e) {
    b.note = std::string("polynomial fits for the start failed: ") + e.what();
    return b;
  }
  if (!(v0.norm() > 0)) {
    b.note = "no start velocity from the polynomial fit (is the track moving?)";
    return b;
  }
  b.r0_polynomial = r0;
  b.v0_polynomial = v0;

  PointMassProblem prob(t_s, r_m, dims, options);
  Eigen::VectorXd p = Eigen::VectorXd::Zero(prob.NumParams());
  for (int d = 0; d < dims; ++d) {
    p[d] = r0[d];
    p[dims + d] = v0[d];
  }
  p[prob.KdIndex()] = std::isfinite(kd_start) ? kd_start : 0.0;
  const double km0 = std::isfinite(km_start) ? km_start : 0.0;
  if (dims == 3) {
    p.segment<3>(prob.WIndex()) = km0 * axis;
  } else {
    p[prob.WIndex()] = km0;
  }

  // Fit, drop points beyond 4 robust sigmas of the fit (all points are re-examined each round,
  // so a point dropped by an early, pulled fit can come back), refit.
  std::vector<Eigen::Vector3d> pos;
  std::vector<double> speed;
  // The rounds that only choose the points stop at a chi^2 change of 1e-3 (the parameters
  // within about 0.03 standard errors, the residuals they judge against 4 sigma as close), and
  // the fit of the final points runs on to 1e-6. The fit converges only linearly (along the part
  // of w along v, which the data barely fix): on bench_fitting's 50 3-D seed tracks, whose
  // points the rounds drop and take back up to the last round, 55 of the ~60 integrations with
  // sensitivities per track were the rounds' at 1e-6.
  const int rounds = options.reject_outliers ? kRejectRounds : 0;
  bool final_fit = false;
  for (int round = 0;; ++round) {
    final_fit = round >= rounds;
    if (!Solve(&prob, &p, options.max_iterations, final_fit ? 1e-6 : 1e-3)) {
      b.note = "point-mass fit failed (non-finite cost)";
      return b;
    }
    if (final_fit) break;
    prob.Predict(p, &pos, nullptr);
    std::vector<double> coord_res;
    for (std::size_t i = 0; i < n; ++i) {
      if (!prob.keep()[i]) continue;
      for (int d = 0; d < dims; ++d) coord_res.push_back(pos[i][d] - r_m[i][d]);
    }
    // A floor of 1 nm: noise-free (synthetic) tracks must not lose points to rounding.
    const double sigma = MedianAbsDeviation(coord_res);
    std::vector<char> keep(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d e = pos[i] - r_m[i];
      const double norm = dims == 3 ? e.norm() : e.head<2>().norm();
      keep[i] = norm <= kRejectSigma * std::max(sigma, 1e-9);
    }
    if (keep == prob.keep()) break;
    if (static_cast<std::size_t>(std::count(keep.begin(), keep.end(), 1)) < kMinPoints) break;
    prob.keep() = keep;
  }
  if (!final_fit && !Solve(&prob, &p, options.max_iterations, 1e-6)) {
    b.note = "point-mass fit failed (non-finite cost)";
    return b;
  }

  const std::size_t kept = prob.NumKept();
  const Eigen::Index np = prob.NumParams();
  const Eigen::VectorXd res = prob.Residuals(p);
  const double ssr = res.squaredNorm();
  const double m_obs = static_cast<double>(res.size());
  b.points = kept;
  b.outliers = n - kept;
  b.rms_residual_m = std::sqrt(ssr / m_obs);
  b.k_d_per_m = p[prob.KdIndex()];
  prob.Unpack(p, &b.r0, &b.v0);
  // In 3-D only the part of w across the velocity pushes (w x v): its component along v0 is
  // barely determined (v turns little over a track) and must not count. So k_M = |w_perp| with
  // w_perp = w - (w . u) u, u = v0 / |v0|, m = w_perp / k_M, signed: (m, k_M) and (-m, -k_M) are
  // the same push, and m is taken on the side of the backspin lift axis v0 x y_hat, so that
  // k_M > 0 lifts (as in 2-D for a flight to +x). d k_M / d w = m (to first order), for the
  // standard error.
  const Eigen::Vector3d w = prob.MagnusVector(p);
  Eigen::VectorXd grad_km = Eigen::VectorXd::Zero(np);
  if (dims == 3) {
    const Eigen::Vector3d u = b.v0.norm() > 0 ? b.v0.normalized() : Eigen::Vector3d::UnitX();
    const Eigen::Vector3d w_perp = w - w.dot(u) * u;
    const double sign = w_perp.dot(b.v0.cross(Eigen::Vector3d::UnitY())) < 0 ? -1.0 : 1.0;
    b.k_m_per_m = sign * w_perp.norm();
    if (w_perp.norm() > 0) b.magnus_axis = w_perp / b.k_m_per_m;
    grad_km.segment<3>(prob.WIndex()) = b.magnus_axis;
  } else {
    b.k_m_per_m = w.z();
    grad_km[prob.WIndex()] = 1;
  }

  // Standard errors: (J^T J)^-1 sigma^2 with sigma^2 = SSR / (m - p), column-scaled.
  if (m_obs > np) {
    const Eigen::MatrixXd jac = prob.Jacobian(p);
    const Eigen::VectorXd col = jac.colwise().norm().transpose();
    bool ok = (col.array() > 0).all();
    if (ok) {
      const Eigen::MatrixXd js = jac * col.cwiseInverse().asDiagonal();
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(js.transpose() * js);
      const Eigen::VectorXd ev = eig.eigenvalues();
      ok = ev.minCoeff() > 1e-14 * ev.maxCoeff();
      if (ok) {
        const double sigma2 = ssr / (m_obs - np);
        const Eigen::MatrixXd inv_s =
            eig.eigenvectors() * ev.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
        const Eigen::MatrixXd cov =
            sigma2 * col.cwiseInverse().asDiagonal() * inv_s * col.cwiseInverse().asDiagonal();
        b.k_d_stderr_per_m = std::sqrt(cov(prob.KdIndex(), prob.KdIndex()));
        b.k_m_stderr_per_m = std::sqrt(grad_km.dot(cov * grad_km));
      }
    }
    if (!ok) b.note = "covariance singular: no standard errors";
  }

  prob.Predict(p, &pos, &speed);
  std::vector<double> kept_speed;
  for (std::size_t i = 0; i < n; ++i) {
    if (prob.keep()[i]) kept_speed.push_back(speed[i]);
  }
  b.mean_speed_m_s = Mean(kept_speed);
  b.launch_speed_m_s = b.v0.norm();
  b.launch_angle_deg = std::atan2(b.v0.y(), std::hypot(b.v0.x(), b.v0.z())) * kRadToDeg;

  auto remark = [&](const std::string& text) { b.note += (b.note.empty() ? "" : "; ") + text; };
  if (b.outliers > 0) remark(std::to_string(b.outliers) + " outlying point(s) dropped");
  b.model_follows = !(b.noise_m > 0) || b.rms_residual_m <= 2.0 * b.noise_m;
  if (!b.model_follows) {
    remark("residuals " + FormatSig(b.rms_residual_m, 3) + " m above twice the tracking noise " +
           FormatSig(b.noise_m, 3) +
           " m: the constant-k point mass does not follow the track (biased k, standard errors "
           "too small)");
  }
  b.valid = std::isfinite(b.k_d_per_m) && std::isfinite(b.k_m_per_m) && b.v0.allFinite();
  if (!b.valid) remark("non-finite estimate");
  return b;
}

}  // namespace disc
