#include "fitting/landing.h"

#include <ceres/jet.h>

#include <cmath>

#include "core/error.h"
#include "core/format.h"
#include "fitting/fit_stages.h"
#include "model/dynamics.h"
#include "model/rk.h"

namespace disc {
namespace {

using Jet = ceres::Jet<double, kNumLaunchParameters>;

// The crossing inside one dense segment: the time where component `iy` equals `ground`, by
// bisection on the (monotone near the ground) scalar continuous extension.
double CrossingTime(const DenseSegment<Jet, 9>* seg9, const DenseSegment<Jet, 8>* seg8, int iy,
                    double ground) {
  auto y = [&](double t) { return seg9 ? seg9->EvalScalar(iy, t) : seg8->EvalScalar(iy, t); };
  double a = seg9 ? seg9->t0 : seg8->t0;
  double b = a + (seg9 ? seg9->h : seg8->h);
  for (int k = 0; k < 200 && b - a > 1e-15 * std::max(1.0, std::abs(b)); ++k) {
    const double m = 0.5 * (a + b);
    (y(m) >= ground ? a : b) = m;
  }
  return 0.5 * (a + b);
}

}  // namespace

LaunchVector LaunchVectorOf(const Coefficients& coef, const TrackFit& t) {
  LaunchVector p;
  p << coef.c_d, coef.c_m, coef.e, t.r0, t.v0, t.alpha0_rad, t.phi0_rad, t.spin_hz;
  return p;
}

LandingEstimate PredictLanding(const FitOptions& o, const LaunchVector& p, double ground_y_m,
                               const Eigen::MatrixXd* covariance, double t_max_s) {
  LandingEstimate out;
  out.ground_y_m = ground_y_m;
  Eigen::Matrix<Jet, kNumLaunchParameters, 1> q;
  for (int i = 0; i < kNumLaunchParameters; ++i) q[i] = Jet(p[i], i);
  const Vec3T<Jet> r0(q[3], q[4], q[5]), v0(q[6], q[7], q[8]);
  if (!(p[4] >= ground_y_m)) {
    out.note = "the launch point lies below the ground";
    return out;
  }
  const ModelConstants<Jet> k{
      o.disc.mass_kg, o.disc.radius_m, o.disc.thickness_m, 2.0 * kPi * q[11], q[0], q[1],
      q[2],           o.air.rho_kg_m3, o.air.g_m_s2};
  RkOptions rk;
  rk.rtol = o.rtol;
  rk.atol = o.atol;
  rk.max_steps = 200000;
  // State layouts of model/dynamics.h: vector (r, v, n), thesis (alpha, phi, r, v).
  const bool vector_form = o.formulation == Formulation::kVector;
  const int pos = vector_form ? 0 : 2;
  Eigen::Matrix<Jet, 9, 1> y_land;  // state at the crossing (first `n` components used)
  double t_land = 0;
  bool found = false;
  try {
    if (vector_form) {
      Eigen::Matrix<Jet, 9, 1> s;
      s << r0, v0, fit_internal::NormalFromAnglesT<Jet>(v0, q[9], q[10]);
      IntegrateDopri5<Jet, 9>(
          VectorRhs<Jet>{k}, 0.0, s, t_max_s, rk, [&](const DenseSegment<Jet, 9>& seg) {
            const double end = seg.t0 + seg.h;
            if (seg.EvalScalar(1, end) < ground_y_m && seg.EvalScalar(4, end) < 0) {
              t_land = CrossingTime(&seg, nullptr, 1, ground_y_m);
              y_land = seg.Eval(t_land);
              found = true;
              return false;
            }
            return true;
          });
    } else {
      Eigen::Matrix<Jet, 8, 1> s;
      s << q[9], q[10], r0, v0;
      IntegrateDopri5<Jet, 8>(
          ThesisRhs<Jet>{k, o.formulation == Formulation::kThesisAtan2}, 0.0, s, t_max_s, rk,
          [&](const DenseSegment<Jet, 8>& seg) {
            const double end = seg.t0 + seg.h;
            if (seg.EvalScalar(3, end) < ground_y_m && seg.EvalScalar(6, end) < 0) {
              t_land = CrossingTime(nullptr, &seg, 3, ground_y_m);
              y_land.head<8>() = seg.Eval(t_land);
              found = true;
              return false;
            }
            return true;
          });
    }
  } catch (const Error& e) {
    out.note = std::string("integration failed: ") + e.what();
    return out;
  }
  if (!found) {
    out.note = "no landing within " + FormatSig(t_max_s) + " s of the first observation";
    return out;
  }
  // Implicit function theorem at y(t*, p) = ground: dt*/dp = -(dy/dp) / (dy/dt).
  const Jet x = y_land[pos], y = y_land[pos + 1], z = y_land[pos + 2];
  const double vx = y_land[pos + 3].a, vy = y_land[pos + 4].a, vz = y_land[pos + 5].a;
  Jet t_star(t_land);
  t_star.v = -y.v / vy;
  const Jet dt = t_star - Jet(t_land);  // value 0, derivative dt*/dp
  const Jet xl = x + vx * dt, zl = z + vz * dt;
  const Jet dx = xl - r0[0], dz = zl - r0[2];
  const Jet range = sqrt(dx * dx + dz * dz);
  out.landed = true;
  out.flight_time_s = t_land;
  out.point_m = Eigen::Vector3d(xl.a, ground_y_m, zl.a);
  out.range_m = range.a;
  out.range_gradient = range.v;
  if (covariance && covariance->rows() == kNumLaunchParameters &&
      covariance->cols() == kNumLaunchParameters) {
    const double var = out.range_gradient.dot(*covariance * out.range_gradient);
    out.range_stderr_m = std::sqrt(std::max(var, 0.0));
    out.range_ci95_low_m = out.range_m - 1.959963984540054 * out.range_stderr_m;
    out.range_ci95_high_m = out.range_m + 1.959963984540054 * out.range_stderr_m;
  } else if (covariance) {
    out.note = "no covariance of the launch parameters: no interval";
  }
  return out;
}

}  // namespace disc
