// Right-hand sides of the three formulations on SIMD lanes (model/lanes.h), one flight per lane,
// for the batched integrator (model/batch_simulate.h). The same equations as model/dynamics.h
// (MODEL.md §4-§6, §14.2), rearranged to need no transcendental function:
//
//   thesis forms (10): [sin α, cos α, sin φ, cos φ, x, y, z, vx, vy, vz]
//   vector form (9):   [x, y, z, vx, vy, vz, nx, ny, nz]              (as in dynamics.h)
//
// The thesis angles are carried as the points (cos α, sin α) and (cos φ, sin φ), moved by
// d(sin α)/dt = cos α α', d(cos α)/dt = -sin α α' (likewise φ), and normalised where they are read,
// so the right-hand side at (s, c) is dynamics.h's at the angle atan2(s, c) for any radius, and
// the radius is a constant of the motion. The atan2 revision's cos(atan2(y, x)) and
// sin(atan2(y, x)) are x/hypot(x, y) and y/hypot(x, y). What remains is arithmetic and square
// roots. A lane where a thesis frame breaks (dynamics.h throws there) is flagged in `bad`
// (kBadVertical, kBadParallel) and given finite values.
#pragma once

#include "model/dynamics.h"
#include "model/lanes.h"

namespace disc {

enum LaneFailure : int { kLaneOk = 0, kBadVertical = 1, kBadParallel = 2 };

template <int W>
struct LaneConstants {
  Lanes<W> mass, radius, thickness, omega, c_d, c_m, e, rho, g;
  DISC_LANES_INLINE void Set(int i, const ModelConstants<double>& k) {
    mass[i] = k.mass;
    radius[i] = k.radius;
    thickness[i] = k.thickness;
    omega[i] = k.omega;
    c_d[i] = k.c_d;
    c_m[i] = k.c_m;
    e[i] = k.e;
    rho[i] = k.rho;
    g[i] = k.g;
  }
};

// Thesis forms (MODEL.md §4-§6), state of 10 above. `bad[i]` is raised (never lowered).
template <int W>
struct ThesisLaneRhs {
  static constexpr int kSize = 10;
  static constexpr int kPos = 4, kVel = 7;
  LaneConstants<W> k;
  bool atan2_revision = false;

  DISC_LANES_INLINE void operator()(const Lanes<W>* s, Lanes<W>* d, int* bad) const {
    using L = Lanes<W>;
    constexpr double kPi2 = kPi * kPi;
    const L &vx = s[7], &vy = s[8], &vz = s[9];
    const L v2 = vx * vx + vy * vy + vz * vz;
    const L h2 = vx * vx + vz * vz;
    const L V = Select(Greater(v2, L(0.0)), Sqrt(v2), L(0.0));
    const L H = Select(Greater(h2, L(0.0)), Sqrt(h2), L(0.0));
    const LaneMask<W> vertical = ~Greater(H, 1e-12 * V);
    // A broken lane computes with V = H = 1 (finite) and is flagged.
    const L Vs = Select(vertical, L(1.0), V), Hs = Select(vertical, L(1.0), H);
    const L iV = 1.0 / Vs, iH = 1.0 / Hs;
    const L ra = 1.0 / Sqrt(s[0] * s[0] + s[1] * s[1]);
    const L rp = 1.0 / Sqrt(s[2] * s[2] + s[3] * s[3]);
    const L sa = s[0] * ra, ca = s[1] * ra, sp = s[2] * rp, cp = s[3] * rp;
    // MODEL.md §4, saved revision (eqs. 2.17-2.19 as coded).
    const L casp = ca * sp, cacp = ca * cp;
    const L sx = (vx * sa + vy * cacp + vz * casp) * iV;
    const L sy = (vy * iH * (vx * sa + vz * casp) - Hs * cacp) * iV;
    const L sz = (vz * sa - vx * casp) * iH;
    L lx = sx, ly = sy, lz = sz;
    if (atan2_revision) {
      // MODEL.md §4, earlier revision: b = atan2(vy, vx), g = atan2(vz, vx).
      const L rb2 = vx * vx + vy * vy;
      const LaneMask<W> rb_pos = Greater(rb2, L(0.0));
      const L irb = 1.0 / Select(rb_pos, Sqrt(rb2), L(1.0));
      L cb = vx * irb;
      const L sb = vy * irb;
      for (int i = 0; i < W; ++i) {  // atan2(±0, ±0) is ±0 or ±π
        if (!rb_pos[i]) cb[i] = std::signbit(vx[i]) ? -1.0 : 1.0;
      }
      const L cg = vx * iH, sg = vz * iH;
      lx = cb * cg * sa + sb * cacp + cb * sg * casp;
      ly = sb * cg * sa - cb * cacp + sb * sg * casp;
      lz = sg * sa - cg * casp;
    }
    // MODEL.md §5, lift: Q = |v × L|^2 as the Solve result spells it.
    const L Q = lx * lx * (vy * vy + vz * vz) + ly * ly * h2 + lz * lz * (vx * vx + vy * vy) -
                2.0 * lx * lz * vx * vz - 2.0 * ly * vy * (lx * vx + lz * vz);
    const LaneMask<W> parallel = ~Greater(Q, L(0.0));
    const L Qs = Select(parallel, L(1.0), Q);
    const L R = k.radius, rho = k.rho, m = k.mass;
    const L s2a = 2.0 * sa * ca;
    const L kl = (kPi2 / 2.0) * R * R * rho;
    const L c = kl * s2a * v2 / Sqrt(v2 * Qs);
    const L vl = vx * lx + vy * ly + vz * lz;
    // MODEL.md §5, drag with induced drag and frontal area.
    const L c_eff = k.c_d + kPi2 * sa * sa / k.e;
    const L area = kPi * R * R * Abs(sa) + 2.0 * k.thickness * R * Abs(ca);
    const L kd = -0.5 * rho * c_eff * area * V;
    // MODEL.md §5, Magnus: saved lx, lz and the stale mu_y, in both revisions.
    const L muy = (vy * sa - Hs * cacp) * iV;
    const L km = 0.5 * k.c_m * rho * (2.0 * k.thickness * R) * V;
    const L im = 1.0 / m;
    const L ax = c * (vx * vl - lx * v2) + kd * vx + km * (muy * vz - sz * vy);
    const L ay = c * (vy * vl - ly * v2) + kd * vy + km * (sz * vx - sx * vz);
    const L az = c * (vz * vl - lz * v2) + kd * vz + km * (sx * vy - muy * vx);
    // MODEL.md §6 (eqs. 2.45-2.46).
    const L Lmom = 0.5 * m * R * R * k.omega;  // MODEL.md §3
    const L dalpha =
        k.g * H / Select(vertical, L(1.0), v2) * cp - rho * kPi2 * R * R * V / (2.0 * m) * s2a;
    const L dphi = -(kPi2 * kPi * R * R * R * rho * v2 / (16.0 * Lmom)) * s2a;
    d[0] = ca * dalpha;
    d[1] = -sa * dalpha;
    d[2] = cp * dphi;
    d[3] = -sp * dphi;
    d[4] = vx;
    d[5] = vy;
    d[6] = vz;
    d[7] = ax * im;
    d[8] = ay * im - k.g;
    d[9] = az * im;
    for (int i = 0; i < W; ++i) {
      if (bad[i] == kLaneOk && vertical[i]) bad[i] = kBadVertical;
      if (bad[i] == kLaneOk && parallel[i]) bad[i] = kBadParallel;
    }
  }
};

// Vector form (MODEL.md §14.2), state of 9 above; never flags a lane.
template <int W>
struct VectorLaneRhs {
  static constexpr int kSize = 9;
  static constexpr int kPos = 0, kVel = 3;
  LaneConstants<W> k;

  DISC_LANES_INLINE void operator()(const Lanes<W>* s, Lanes<W>* d, int*) const {
    using L = Lanes<W>;
    constexpr double kPi2 = kPi * kPi;
    const L &vx = s[3], &vy = s[4], &vz = s[5];
    const L &nx = s[6], &ny = s[7], &nz = s[8];
    const L inn = 1.0 / Sqrt(nx * nx + ny * ny + nz * nz);
    const L hx = nx * inn, hy = ny * inn, hz = nz * inn;
    const L v2 = vx * vx + vy * vy + vz * vz;
    // At V = 0 the aerodynamics vanish: compute with V = 1 and zero them.
    const LaneMask<W> moving = Greater(v2, L(0.0));
    const L V = Select(moving, Sqrt(v2), L(1.0));
    const L iV = 1.0 / V;
    const L ux = vx * iV, uy = vy * iV, uz = vz * iV;
    const L sa = hx * ux + hy * uy + hz * uz;
    const L px = hx - sa * ux, py = hy - sa * uy, pz = hz - sa * uz;
    const L p2 = px * px + py * py + pz * pz;
    const L ca = Select(Greater(p2, L(0.0)), Sqrt(p2), L(0.0));
    const L R = k.radius, rho = k.rho, m = k.mass;
    const L kl = -kPi2 * R * R * rho * v2 * sa;  // lift without dividing by |n_perp|
    const L c_eff = k.c_d + kPi2 * sa * sa / k.e;
    const L area = kPi * R * R * Abs(sa) + 2.0 * k.thickness * R * ca;
    const L kd = -0.5 * rho * c_eff * area * V;
    const L km = 0.5 * k.c_m * rho * (2.0 * k.thickness * R) * V;
    const L im = Select(moving, 1.0 / m, L(0.0));
    const L ax = (kl * px + kd * vx + km * (hy * vz - hz * vy)) * im;
    const L ay = (kl * py + kd * vy + km * (hz * vx - hx * vz)) * im;
    const L az = (kl * pz + kd * vz + km * (hx * vy - hy * vx)) * im;
    const L Lmom = 0.5 * m * R * R * k.omega;
    // τ/|L| = (π³R³ρ/16) V² sin2α (n × û)/|L|, with the stored n (|n| conserved).
    const L kn =
        Select(moving, (kPi2 * kPi / 16.0) * R * R * R * rho * v2 * 2.0 * sa * ca / Lmom, L(0.0));
    d[0] = vx;
    d[1] = vy;
    d[2] = vz;
    d[3] = ax;
    d[4] = ay - k.g;
    d[5] = az;
    d[6] = kn * (ny * uz - nz * uy);
    d[7] = kn * (nz * ux - nx * uz);
    d[8] = kn * (nx * uy - ny * ux);
  }
};

}  // namespace disc
