#include "fitting/ballistic.h"

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace disc {
BallisticEstimate EstimateBallistic(const std::vector<double>& t_s,
                                    const std::vector<Eigen::Vector3d>& r_m, bool has_z,
                                    const DiscParams& disc, const AirParams& air,
                                    double spin_axis_sign) {
  BallisticEstimate b;
  const std::size_t n = t_s.size();
  if (n < 6 || r_m.size() != n) {
    b.note = "too few points for polynomial fits";
    return b;
  }
  const int dims = has_z ? 3 : 2;
  const double t0 = t_s.front();
  auto coord = [&](std::size_t i0, std::size_t i1, int d) {
    std::vector<double> tt(t_s.begin() + i0, t_s.begin() + i1), yy;
    for (std::size_t i = i0; i < i1; ++i) yy.push_back(r_m[i][d]);
    return std::make_pair(tt, yy);
  };

  // Initial state: a cubic (quadratic for short tracks) over the first 50 ms, at t0.
  std::size_t m0 = 0;
  while (m0 < n && t_s[m0] - t0 <= 0.05) ++m0;
  m0 = std::max(m0, std::min<std::size_t>(n, 12));
  const int deg0 = m0 >= 12 ? 3 : 2;
  double noise2 = 0;
  for (int d = 0; d < dims; ++d) {
    const auto [tt, yy] = coord(0, m0, d);
    const Polynomial p = FitPolynomial(tt, yy, deg0, t0);
    b.r0[d] = p.Value(t0);
    b.v0[d] = p.Derivative(t0, 1);
    noise2 += p.sigma * p.sigma;
  }
  b.noise_m = std::sqrt(noise2 / dims);

  // Windows of local quadratic fits: velocity and acceleration at each window's centre.
  const std::size_t w = std::clamp<std::size_t>(n / 2, 9, 61);
  const std::size_t stride = std::max<std::size_t>(1, w / 4);
  std::vector<double> kd, km, speeds;
  double phi_c = 0, phi_s = 0, phi_w = 0;
  const Eigen::Vector3d g(0, -air.g_m_s2, 0);
  for (std::size_t i0 = 0; i0 + w <= n; i0 += stride) {
    const double tc = 0.5 * (t_s[i0] + t_s[i0 + w - 1]);
    Eigen::Vector3d v = Eigen::Vector3d::Zero(), a = Eigen::Vector3d::Zero();
    for (int d = 0; d < dims; ++d) {
      const auto [tt, yy] = coord(i0, i0 + w, d);
      const Polynomial p = FitPolynomial(tt, yy, 2, tc);
      v[d] = p.Derivative(tc, 1);
      a[d] = p.Derivative(tc, 2);
    }
    const double speed = v.norm();
    if (!(speed > 0)) continue;
    const Eigen::Vector3d u = v / speed;
    const Eigen::Vector3d aero = a - g;  // thesis §3.1: subtract gravity
    const double a_par = -aero.dot(u);   // deceleration along the velocity
    const Eigen::Vector3d perp = aero + a_par * u;
    // Direction of the Magnus force of the given sense at alpha 0 (n × v, MODEL.md §14.2).
    const Eigen::Vector3d axis = spin_axis_sign * NormalFromAngles(v, 0.0, 270.0 * kDegToRad);
    const Eigen::Vector3d m_dir = axis.cross(u);
    double a_perp = perp.norm();
    if (perp.dot(m_dir) < 0) a_perp = -a_perp;
    if (perp.norm() > 0) {
      const Eigen::Vector3d n_est = u.cross(perp).normalized();
      double alpha_w = 0, phi = 0;
      AnglesFromNormal(v, n_est, &alpha_w, &phi);
      const double w_perp = perp.norm();
      phi_c += w_perp * std::cos(phi);
      phi_s += w_perp * std::sin(phi);
      phi_w += w_perp;
    }
    kd.push_back(a_par / (speed * speed));
    km.push_back(a_perp / (speed * speed));
    speeds.push_back(speed);
  }
  if (kd.empty()) {
    b.note = "no window for local polynomial fits";
    return b;
  }
  b.windows = static_cast<int>(kd.size());
  b.k_d_per_m = Median(kd);
  b.k_m_per_m = Median(km);
  b.k_d_spread_per_m = HalfInterquartileRange(kd);
  b.k_m_spread_per_m = HalfInterquartileRange(km);
  double s = 0;
  for (double v : speeds) s += v;
  b.speed_m_s = s / speeds.size();
  // Thesis eqs. 3.1-3.4: |F| = m k V², C = |F| / (½ ρ V² A), with A = 2 r d (edge-on area).
  const double area = 2.0 * disc.radius_m * disc.thickness_m;
  b.c_d = 2.0 * disc.mass_kg * b.k_d_per_m / (air.rho_kg_m3 * area);
  b.c_m = 2.0 * disc.mass_kg * b.k_m_per_m / (air.rho_kg_m3 * area);
  if (phi_w > 0 && std::hypot(phi_c, phi_s) > 0.5 * phi_w) {
    b.phi_valid = true;
    b.phi_magnus_rad = std::atan2(phi_s, phi_c);
    if (b.phi_magnus_rad < 0) b.phi_magnus_rad += 2.0 * kPi;
  }
  b.valid = std::isfinite(b.c_d) && std::isfinite(b.c_m);
  if (!b.valid) b.note = "non-finite ballistic estimate";
  return b;
}

}  // namespace disc
