// Right-hand sides of the three formulations (MODEL.md §4-§6 and §14.2), templated on the scalar
// type so that fitting can differentiate through them (T = double or a ceres::Jet; this header does
// not include Ceres: Jets are found through argument-dependent lookup).
//
// State layouts:
//   thesis forms (8): [alpha, phi, x, y, z, vx, vy, vz]            (MODEL.md §2)
//   vector form (9):  [x, y, z, vx, vy, vz, nx, ny, nz]            (MODEL.md §14.1)
// Throws IntegrationError where a thesis frame breaks (vertical velocity, L parallel to v).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

#include "core/error.h"
#include "model/params.h"

namespace disc {

// The double value of a scalar (identity for double, the value part of a ceres::Jet).
inline double ScalarOf(double x) { return x; }
template <typename T>
double ScalarOf(const T& x) {
  return ScalarOf(x.a);
}

template <typename T>
using Vec3T = Eigen::Matrix<T, 3, 1>;

// Model constants: the ones a fit can determine (spin rate, coefficients) in the scalar type T,
// the morphology, air and gravity as plain doubles (with T a ceres::Jet, a product with a double
// costs half a Jet x Jet product; the right-hand sides below group the double factors first).
template <typename T>
struct ModelConstants {
  double mass, radius, thickness;
  T omega, c_d, c_m, e;
  double rho, g;
};

template <typename T = double>
ModelConstants<T> MakeConstants(const ModelParams& p) {
  return {p.disc.mass_kg,
          p.disc.radius_m,
          p.disc.thickness_m,
          T(2.0 * kPi * p.disc.spin_hz),  // MODEL.md §3: Hz times 2π
          T(p.coef.c_d),
          T(p.coef.c_m),
          T(p.coef.e),
          p.air.rho_kg_m3,
          p.air.g_m_s2};
}

// Aerodynamic forces (N) and the orientation rates at one state.
template <typename T>
struct ForceBreakdown {
  Vec3T<T> lift, drag, magnus;
  Vec3T<T> l_hat;  // spin-axis direction used by the lift (thesis) or n/|n| (vector)
};

namespace internal {
template <typename T>
T SafeSqrt(const T& x) {
  using std::sqrt;
  return ScalarOf(x) > 0 ? sqrt(x) : T(0.0);
}
}  // namespace internal

// ---------------------------------------------------------------- thesis forms (MODEL.md §4-§6)
template <typename T>
struct ThesisRhs {
  static constexpr int kSize = 8;
  using State = Eigen::Matrix<T, 8, 1>;
  ModelConstants<T> k;
  bool atan2_revision = false;  // false: saved code (eqs. 2.17-2.19); true: earlier revision

  ForceBreakdown<T> Forces(const State& s) const {
    using std::abs;
    using std::atan2;
    using std::cos;
    using std::sin;
    using std::sqrt;
    const T& alpha = s[0];
    const T& phi = s[1];
    const T vx = s[5], vy = s[6], vz = s[7];
    const T v2 = vx * vx + vy * vy + vz * vz;
    const T V = internal::SafeSqrt(v2);
    const T H = internal::SafeSqrt(vx * vx + vz * vz);
    if (!(ScalarOf(H) > 1e-12 * ScalarOf(V))) {
      throw IntegrationError(
          "thesis formulation undefined at vertical velocity (horizontal speed 0, MODEL.md §12); "
          "use --model vector");
    }
    const T sa = sin(alpha), ca = cos(alpha), sp = sin(phi), cp = cos(phi);
    // MODEL.md §4, saved revision (eqs. 2.17-2.19 as coded).
    const T sx = vx / V * sa + vy / V * ca * cp + vz / V * ca * sp;
    const T sy = vy * vx / (V * H) * sa - H / V * ca * cp + vy * vz / (V * H) * ca * sp;
    const T sz = vz / H * sa - vx / H * ca * sp;
    Vec3T<T> l(sx, sy, sz);
    if (atan2_revision) {
      // MODEL.md §4, earlier revision: beta' = ArcTan[vx, vy] = atan2(vy, vx), gamma' likewise.
      const T b = atan2(vy, vx), g = atan2(vz, vx);
      const T cb = cos(b), sb = sin(b), cg = cos(g), sg = sin(g);
      l = Vec3T<T>(cb * cg * sa + sb * ca * cp + cb * sg * ca * sp,
                   sb * cg * sa - cb * ca * cp + sb * sg * ca * sp, sg * sa - cg * ca * sp);
    }
    const Vec3T<T> v(vx, vy, vz);
    ForceBreakdown<T> f;
    f.l_hat = l;
    // MODEL.md §5, lift: Q = |v × L|^2 as the Solve result spells it.
    const T Q = l[0] * l[0] * (vy * vy + vz * vz) + l[1] * l[1] * (vx * vx + vz * vz) +
                l[2] * l[2] * (vx * vx + vy * vy) - 2.0 * l[0] * l[2] * vx * vz -
                2.0 * l[1] * vy * (l[0] * vx + l[2] * vz);
    if (!(ScalarOf(Q) > 0)) {
      throw IntegrationError(
          "thesis formulation: lift direction undefined, spin axis parallel to the velocity "
          "(|v x L|^2 = 0, MODEL.md §14.5); use --model vector");
    }
    const double kl = kPi * kPi / 2.0 * k.radius * k.radius * k.rho;
    const T c = kl * (2.0 * sa * ca) * v2 / sqrt(v2 * Q);  // sin 2α = 2 sin α cos α
    f.lift = c * (v * v.dot(l) - l * v2);
    // MODEL.md §5, drag with induced drag and frontal area.
    const T c_eff = k.c_d + kPi * kPi * sa * sa / k.e;
    const T area = kPi * k.radius * k.radius * abs(sa) + 2.0 * k.thickness * k.radius * abs(ca);
    f.drag = -0.5 * k.rho * c_eff * area * V * v;
    // MODEL.md §5, Magnus: saved lx, lz and the stale mu_y, in both revisions.
    const Vec3T<T> mu(sx, vy / V * sa - H / V * ca * cp, sz);
    const T km = 0.5 * k.c_m * k.rho * (2.0 * k.thickness * k.radius);
    f.magnus = km * V * mu.cross(v);
    return f;
  }

  State operator()(const State& s) const {
    using std::cos;
    using std::sin;
    using std::sqrt;
    const ForceBreakdown<T> f = Forces(s);
    const T vx = s[5], vy = s[6], vz = s[7];
    const T v2 = vx * vx + vy * vy + vz * vz;
    const T V = sqrt(v2);
    const T H = sqrt(vx * vx + vz * vz);
    const T s2a = 2.0 * sin(s[0]) * cos(s[0]);  // sin 2α
    const double R = k.radius;
    const T L = 0.5 * k.mass * R * R * k.omega;  // MODEL.md §3
    State d;
    // MODEL.md §6 (eqs. 2.45-2.46).
    d[0] = k.g * H / v2 * cos(s[1]) - k.rho * (kPi * kPi) * R * R * V / (2.0 * k.mass) * s2a;
    d[1] = -((kPi * kPi * kPi) * R * R * R * k.rho * v2 / (16.0 * L)) * s2a;
    d[2] = vx;
    d[3] = vy;
    d[4] = vz;
    const Vec3T<T> a = (f.lift + f.drag + f.magnus) / k.mass;
    d[5] = a[0];
    d[6] = a[1] - k.g;
    d[7] = a[2];
    return d;
  }
};

// ---------------------------------------------------------------- vector form (MODEL.md §14.2)
template <typename T>
struct VectorRhs {
  static constexpr int kSize = 9;
  using State = Eigen::Matrix<T, 9, 1>;
  ModelConstants<T> k;

  // Forces and dn/dt; finite at every state with |n| > 0 (zero aerodynamics at V = 0).
  ForceBreakdown<T> Forces(const State& s, Vec3T<T>* dn = nullptr) const {
    using std::abs;
    using std::sqrt;
    const Vec3T<T> v = s.template segment<3>(3);
    const Vec3T<T> n = s.template segment<3>(6);
    ForceBreakdown<T> f;
    const T nnorm = sqrt(n.squaredNorm());
    const Vec3T<T> nh = n / nnorm;
    f.l_hat = nh;
    const T v2 = v.squaredNorm();
    if (!(ScalarOf(v2) > 0)) {
      f.lift.setZero();
      f.drag.setZero();
      f.magnus.setZero();
      if (dn) dn->setZero();
      return f;
    }
    const T V = sqrt(v2);
    const Vec3T<T> u = v / V;
    const T sa = nh.dot(u);
    const Vec3T<T> nperp = nh - sa * u;
    const T ca = internal::SafeSqrt(nperp.squaredNorm());
    const double R = k.radius;
    // Lift without dividing by |n_perp|: exactly 0 when n is parallel to v.
    f.lift = -(kPi * kPi) * R * R * k.rho * v2 * sa * nperp;
    const T c_eff = k.c_d + kPi * kPi * sa * sa / k.e;
    const T area = kPi * R * R * abs(sa) + 2.0 * k.thickness * R * ca;
    f.drag = -0.5 * k.rho * c_eff * area * V * v;
    f.magnus = 0.5 * k.c_m * k.rho * (2.0 * k.thickness * R) * V * nh.cross(v);
    if (dn) {
      const T L = 0.5 * k.mass * R * R * k.omega;
      // τ/|L| = (π³R³ρ/16) V² sin2α (n × û)/|L|, cross product with the stored n (|n| conserved).
      *dn = ((kPi * kPi * kPi / 16.0) * R * R * R * k.rho * v2 * 2.0 * sa * ca / L) * n.cross(u);
    }
    return f;
  }

  State operator()(const State& s) const {
    Vec3T<T> dn;
    const ForceBreakdown<T> f = Forces(s, &dn);
    State d;
    d.template segment<3>(0) = s.template segment<3>(3);
    Vec3T<T> a = (f.lift + f.drag + f.magnus) / k.mass;
    a[1] -= k.g;
    d.template segment<3>(3) = a;
    d.template segment<3>(6) = dn;
    return d;
  }
};

}  // namespace disc
