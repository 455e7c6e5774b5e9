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
  // Per-lane products and reciprocals of the above, so that a right-hand side divides only by
  // the state (a division or square root costs ten or more multiplications in the lanes).
  Lanes<W> inv_mass, inv_e;
  Lanes<W> lift;        // π²R²ρ/2 (MODEL.md §5, lift)
  Lanes<W> drag;        // -ρ/2 (MODEL.md §5, drag)
  Lanes<W> face, edge;  // πR², 2tR: frontal area = face |sin α| + edge |cos α|
  Lanes<W> magnus;      // c_m ρ t R (MODEL.md §5, Magnus: ½ c_m ρ (2tR))
  Lanes<W> alpha_rate;  // ρπ²R²/(2m) (MODEL.md §6, eq. 2.45)
  Lanes<W> phi_rate;    // π³R³ρ/(16 L), L = ½ m R² ω (MODEL.md §3, §6 eq. 2.46)
  DISC_LANES_INLINE void Set(int i, const ModelConstants<double>& k) {
    constexpr double kPi2 = kPi * kPi;
    mass[i] = k.mass;
    radius[i] = k.radius;
    thickness[i] = k.thickness;
    omega[i] = k.omega;
    c_d[i] = k.c_d;
    c_m[i] = k.c_m;
    e[i] = k.e;
    rho[i] = k.rho;
    g[i] = k.g;
    const double R = k.radius;
    inv_mass[i] = 1.0 / k.mass;
    inv_e[i] = 1.0 / k.e;
    lift[i] = (kPi2 / 2.0) * R * R * k.rho;
    drag[i] = -0.5 * k.rho;
    face[i] = kPi * R * R;
    edge[i] = 2.0 * k.thickness * R;
    magnus[i] = 0.5 * k.c_m * k.rho * (2.0 * k.thickness * R);
    alpha_rate[i] = k.rho * kPi2 * R * R / (2.0 * k.mass);
    const double Lmom = 0.5 * k.mass * R * R * k.omega;  // MODEL.md §3
    phi_rate[i] = kPi2 * kPi * R * R * R * k.rho / (16.0 * Lmom);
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
    const L na = Sqrt(s[0] * s[0] + s[1] * s[1]), np = Sqrt(s[2] * s[2] + s[3] * s[3]);
    // The atan2 revision's |(vx, vy)| (1 where it is 0: atan2(±0, ±0) is ±0 or ±π).
    LaneMask<W> rb_pos;
    L rb(1.0);
    if (atan2_revision) {
      const L rb2 = vx * vx + vy * vy;
      rb_pos = Greater(rb2, L(0.0));
      rb = Select(rb_pos, Sqrt(rb2), L(1.0));
    }
    // 1/V, 1/H, 1/|(s, c)| of both angles (and 1/rb) from one division.
    const L vh = Vs * Hs, ap = na * np;
    const L r = 1.0 / (vh * ap * rb);
    const L vhr = vh * r, apr = ap * r * rb;
    const L iV = Hs * apr, iH = Vs * apr;
    const L ra = np * vhr * rb, rp = na * vhr * rb;
    const L sa = s[0] * ra, ca = s[1] * ra, sp = s[2] * rp, cp = s[3] * rp;
    // MODEL.md §4, saved revision (eqs. 2.17-2.19 as coded).
    const L casp = ca * sp, cacp = ca * cp;
    const L sx = (vx * sa + vy * cacp + vz * casp) * iV;
    const L sy = (vy * iH * (vx * sa + vz * casp) - Hs * cacp) * iV;
    const L sz = (vz * sa - vx * casp) * iH;
    L lx = sx, ly = sy, lz = sz;
    if (atan2_revision) {
      // MODEL.md §4, earlier revision: b = atan2(vy, vx), g = atan2(vz, vx).
      const L irb = vh * ap * r;
      const L cb = Select(rb_pos, vx * irb, CopySign(1.0, vx));
      const L sb = vy * irb;
      const L cg = vx * iH, sg = vz * iH;
      lx = cb * cg * sa + sb * cacp + cb * sg * casp;
      ly = sb * cg * sa - cb * cacp + sb * sg * casp;
      lz = sg * sa - cg * casp;
    }
    // MODEL.md §5, lift: Q = |v × L|^2 as the Solve result spells it; the thesis's
    // v²/sqrt(v² Q) as V/sqrt(Q).
    const L Q = lx * lx * (vy * vy + vz * vz) + ly * ly * h2 + lz * lz * (vx * vx + vy * vy) -
                2.0 * lx * lz * vx * vz - 2.0 * ly * vy * (lx * vx + lz * vz);
    const LaneMask<W> parallel = ~Greater(Q, L(0.0));
    const L Qs = Select(parallel, L(1.0), Q);
    const L s2a = 2.0 * sa * ca;
    const L c = k.lift * s2a * V / Sqrt(Qs);
    const L vl = vx * lx + vy * ly + vz * lz;
    // MODEL.md §5, drag with induced drag and frontal area.
    const L c_eff = k.c_d + kPi2 * sa * sa * k.inv_e;
    const L area = k.face * Abs(sa) + k.edge * Abs(ca);
    const L kd = k.drag * c_eff * area * V;
    // MODEL.md §5, Magnus: saved lx, lz and the stale mu_y, in both revisions.
    const L muy = (vy * sa - Hs * cacp) * iV;
    const L km = k.magnus * V;
    const L ax = c * (vx * vl - lx * v2) + kd * vx + km * (muy * vz - sz * vy);
    const L ay = c * (vy * vl - ly * v2) + kd * vy + km * (sz * vx - sx * vz);
    const L az = c * (vz * vl - lz * v2) + kd * vz + km * (sx * vy - muy * vx);
    // MODEL.md §6 (eqs. 2.45-2.46); g H / v² as g H (1/V)².
    const L dalpha = k.g * H * iV * iV * cp - k.alpha_rate * V * s2a;
    const L dphi = -k.phi_rate * v2 * s2a;
    d[0] = ca * dalpha;
    d[1] = -sa * dalpha;
    d[2] = cp * dphi;
    d[3] = -sp * dphi;
    d[4] = vx;
    d[5] = vy;
    d[6] = vz;
    d[7] = ax * k.inv_mass;
    d[8] = ay * k.inv_mass - k.g;
    d[9] = az * k.inv_mass;
    // Flags in the lanes' rare broken case only: one test of all lanes per evaluation.
    if (Any(vertical | parallel)) {
      for (int i = 0; i < W; ++i) {
        if (bad[i] == kLaneOk && vertical[i]) bad[i] = kBadVertical;
        if (bad[i] == kLaneOk && parallel[i]) bad[i] = kBadParallel;
      }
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
    const L v2 = vx * vx + vy * vy + vz * vz;
    // At V = 0 the aerodynamics vanish: compute with V = 1 and zero them.
    const LaneMask<W> moving = Greater(v2, L(0.0));
    const L V = Select(moving, Sqrt(v2), L(1.0));
    const L nn = Sqrt(nx * nx + ny * ny + nz * nz);
    const L r = 1.0 / (nn * V);  // 1/|n| and 1/V from one division
    const L inn = V * r, iV = nn * r;
    const L hx = nx * inn, hy = ny * inn, hz = nz * inn;
    const L ux = vx * iV, uy = vy * iV, uz = vz * iV;
    const L sa = hx * ux + hy * uy + hz * uz;
    const L px = hx - sa * ux, py = hy - sa * uy, pz = hz - sa * uz;
    const L p2 = px * px + py * py + pz * pz;
    const L ca = Select(Greater(p2, L(0.0)), Sqrt(p2), L(0.0));
    const L kl = -2.0 * k.lift * v2 * sa;  // lift without dividing by |n_perp|
    const L c_eff = k.c_d + kPi2 * sa * sa * k.inv_e;
    const L area = k.face * Abs(sa) + k.edge * ca;
    const L kd = k.drag * c_eff * area * V;
    const L km = k.magnus * V;
    const L im = Select(moving, k.inv_mass, L(0.0));
    const L ax = (kl * px + kd * vx + km * (hy * vz - hz * vy)) * im;
    const L ay = (kl * py + kd * vy + km * (hz * vx - hx * vz)) * im;
    const L az = (kl * pz + kd * vz + km * (hx * vy - hy * vx)) * im;
    // τ/|L| = (π³R³ρ/16) V² sin2α (n × û)/|L|, with the stored n (|n| conserved).
    const L kn = Select(moving, 2.0 * k.phi_rate * v2 * sa * ca, L(0.0));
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
