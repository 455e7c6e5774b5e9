#include "model/batch_simulate.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>

#include "core/error.h"
#include "model/batch_dynamics.h"
#include "model/rk.h"

namespace disc {
namespace {

// Eight lanes: four SSE2 or two AVX2 registers per quantity, enough independent work to hide the
// latency of the divisions and square roots.
constexpr int kW = 8;
using L = Lanes<kW>;

// Step-size factors need a few digits only; std::pow per lane and step would cost more than the
// lane's share of a right-hand side. log2 and exp2 from the bits, relative error below 1e-6, on
// all lanes at once (integer and floating-point lane operations only, so they vectorise).
DISC_LANES_INLINE L FastLog2(const L& x) {  // every lane > 0, finite, normal
  std::uint64_t b[kW], mb[kW], eb[kW];
  std::memcpy(b, x.v, sizeof b);
  for (int i = 0; i < kW; ++i) {
    mb[i] = (b[i] & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL;  // mantissa m in [1, 2)
    eb[i] = (b[i] >> 52) | 0x4330000000000000ULL;                    // 2^52 + biased exponent
  }
  L m, e;
  std::memcpy(m.v, mb, sizeof mb);
  std::memcpy(e.v, eb, sizeof eb);
  e = e - (4503599627370496.0 + 1023.0);          // the exponent, exactly
  const L t = (m - 1.0) / (m + 1.0), t2 = t * t;  // log m = 2 atanh t, |t| <= 1/3
  const L p = t * (2.0 + t2 * (2.0 / 3 + t2 * (2.0 / 5 + t2 * (2.0 / 7 + t2 * (2.0 / 9)))));
  return e + p * (1.0 / 0.69314718055994530942);
}
DISC_LANES_INLINE L FastExp2(const L& y) {  // every lane |y| < 1000
  // floor(y) by the 1.5 2^52 rounding trick: the sum's low bits hold the integer.
  constexpr double kMagic = 6755399441055744.0;
  constexpr std::uint64_t kMagicBits = 0x4338000000000000ULL;
  const L t = y + kMagic;
  L n = t - kMagic;  // y rounded to nearest
  const LaneMask<kW> above = Greater(n, y);
  std::uint64_t tb[kW], sb[kW];
  std::memcpy(tb, t.v, sizeof tb);
  for (int i = 0; i < kW; ++i) {
    const std::uint64_t fl = tb[i] - kMagicBits - (above.m[i] ? 1 : 0);  // floor(y), two's compl.
    sb[i] = (fl + 1023) << 52;                                           // 2^floor(y)
  }
  n = Select(above, n - 1.0, n);
  const L f = (y - n) * 0.69314718055994530942;  // e^f, f in [0, ln 2)
  const L p =
      1.0 +
      f * (1.0 + f * (0.5 + f * (1.0 / 6 + f * (1.0 / 24 + f * (1.0 / 120 + f * (1.0 / 720))))));
  L s;
  std::memcpy(s.v, sb, sizeof sb);
  return p * s;
}

using namespace dopri5;  // the Dormand-Prince 5(4) tableau of model/rk.h

// The stage arrays of one batch, N components of kW lanes.
template <int N>
struct Stages {
  L y[N], k1[N], k2[N], k3[N], k4[N], k5[N], k6[N], k7[N], ynew[N], tmp[N];
  L h, en;
  L err_old;                 // previous accepted error norm (PI control), >= 1e-4
  L fac_accept, fac_reject;  // h divides by these after an accepted or a rejected step
  LaneMask<kW> finite;       // every component of ynew finite
};

// One Dormand-Prince step of every lane with its own h (idle lanes step h = 0): k2..k7, ynew and
// the lane's error norm en. Forced inline so it is compiled for the caller's instruction set. The
// six stages run in one loop, so the right-hand side is inlined once: seven inlined copies of it
// made a loop body larger than the instruction cache.
template <typename Rhs, int N>
DISC_LANES_INLINE void Step(const Rhs& f, Stages<N>& s, double rtol, double atol, int* bad) {
  // Rows: stages 2..7, the nonzero terms a_j k_j in order (a72 = 0 is left out, so every stage
  // adds its terms as model/rk.h does). As a row of all six coefficients with a test for zero,
  // the tests cost a load and a floating-point compare per term.
  static constexpr int kTerms[6] = {1, 2, 3, 4, 5, 5};
  static constexpr int kJ[6][5] = {{0},          {0, 1},          {0, 1, 2},
                                   {0, 1, 2, 3}, {0, 1, 2, 3, 4}, {0, 2, 3, 4, 5}};
  static constexpr double kA[6][5] = {{a21},
                                      {a31, a32},
                                      {a41, a42, a43},
                                      {a51, a52, a53, a54},
                                      {a61, a62, a63, a64, a65},
                                      {a71, a73, a74, a75, a76}};
  L* const k[7] = {s.k1, s.k2, s.k3, s.k4, s.k5, s.k6, s.k7};
  const L& h = s.h;
  for (int stage = 0; stage < 6; ++stage) {
    L* const out = stage == 5 ? s.ynew : s.tmp;
    for (int c = 0; c < N; ++c) {
      L acc = kA[stage][0] * k[0][c];
      for (int t = 1; t < kTerms[stage]; ++t) acc += kA[stage][t] * k[kJ[stage][t]][c];
      out[c] = s.y[c] + h * acc;
    }
    f(out, k[stage + 1], bad);
  }
  L sum(0.0);
  for (int c = 0; c < N; ++c) {
    const L err = h * (e1 * s.k1[c] + e3 * s.k3[c] + e4 * s.k4[c] + e5 * s.k5[c] + e6 * s.k6[c] +
                       e7 * s.k7[c]);
    const L sk = atol + rtol * Max(Abs(s.y[c]), Abs(s.ynew[c]));
    const L q = err / sk;
    sum += q * q;
  }
  s.en = Sqrt(sum * (1.0 / N));
}

// The step-size factors of every lane from its error norm (Hairer's dopri5, as model/rk.h): PI
// control (beta = 0.04) after an accepted step, en^(1/5 - 0.75 beta) after a rejected one; a
// non-finite norm counts as 1e10 (a rejected step: shrink).
template <int N>
DISC_LANES_INLINE void StepFactors(Stages<N>& s) {
  const L big(1.79769313486231570815e308);
  const L en = Select(LessEqual(Abs(s.en), big), s.en, L(1e10));
  const L lg = FastLog2(Max(en, L(1e-10)));
  const L rej = FastExp2(0.17 * lg) / 0.9;
  s.fac_reject = Select(Greater(rej, L(5.0)), L(5.0), rej);
  const L acc = FastExp2(0.17 * lg - 0.04 * FastLog2(s.err_old)) / 0.9;
  s.fac_accept = Select(Greater(L(0.1), acc), L(0.1), Select(Greater(acc, L(5.0)), L(5.0), acc));
  LaneMask<kW> finite = LessEqual(Abs(s.ynew[0]), big);
  for (int c = 1; c < N; ++c) finite = finite & LessEqual(Abs(s.ynew[c]), big);
  s.finite = finite;
}

// Accepted lanes move to ynew, with k7 as their next k1 (FSAL).
template <int N>
DISC_LANES_INLINE void Advance(Stages<N>& s, const LaneMask<kW>& accepted) {
  for (int c = 0; c < N; ++c) {
    s.y[c] = Select(accepted, s.ynew[c], s.y[c]);
    s.k1[c] = Select(accepted, s.k7[c], s.k1[c]);
  }
}

// Per-lane bookkeeping of the flight in a lane.
struct Lane {
  bool active = false;
  long tag = 0;
  double t = 0, h = 0, t_end = 0;
  bool last_rejected = false;
  double azimuth = 0;
  FlightResult result;
};

const char* FailureMessage(int code) {
  return code == kBadVertical
             ? "thesis formulation undefined at vertical velocity (horizontal speed 0, MODEL.md "
               "§12); use --model vector"
             : "thesis formulation: lift direction undefined, spin axis parallel to the velocity "
               "(|v x L|^2 = 0, MODEL.md §14.5); use --model vector";
}

// The batch of one formulation: lanes, their stages and the flight source.
template <typename Rhs>
class Batch {
 public:
  static constexpr int N = Rhs::kSize;
  static constexpr int kPos = Rhs::kPos, kVel = Rhs::kVel;
  static constexpr int iy = kPos + 1, ivy = kVel + 1;
  static constexpr bool kThesis = N == 10;

  Batch(Formulation formulation, const IntegratorOptions& opt,
        const std::function<bool(FlightSpec*, long*)>& next,
        const std::function<void(long, FlightResult&&)>& done, BatchStats* stats)
      : formulation_(formulation), opt_(opt), next_(next), done_(done), stats_(stats) {
    if constexpr (kThesis) f_.atan2_revision = formulation == Formulation::kThesisAtan2;
    // Idle lanes compute on a harmless state: level flight at 10 m/s, axis off the velocity.
    const ModelConstants<double> k = MakeConstants(ModelParams{});
    for (int i = 0; i < kW; ++i) {
      f_.k.Set(i, k);
      bad_[i] = kLaneOk;
      for (int c = 0; c < N; ++c) s_.y[c][i] = 0.0;
      s_.y[kVel][i] = 10.0;
      s_.y[iy][i] = 1.0;
      if constexpr (kThesis) {
        s_.y[1][i] = 1.0;  // cos α = 1
        s_.y[3][i] = 1.0;  // cos φ = 1
      } else {
        s_.y[8][i] = 1.0;  // n = z
      }
      s_.h[i] = 0.0;
      s_.err_old[i] = 1e-4;
    }
  }

  // Fills idle lanes from the source; returns true when any lane was filled.
  bool Refill() {
    bool filled = false;
    for (int i = 0; i < kW; ++i) {
      while (!lanes_[i].active && !dry_) {
        FlightSpec spec;
        long tag = 0;
        if (!next_(&spec, &tag)) {
          dry_ = true;
          break;
        }
        if (Load(i, spec, tag)) filled = true;
      }
    }
    return filled;
  }

  bool AnyActive() const {
    for (const Lane& l : lanes_) {
      if (l.active) return true;
    }
    return false;
  }

  // After Refill: k1 and the starting step of the lanes just filled (Hairer's heuristic, as
  // model/rk.h), two batched evaluations.
  DISC_LANES_INLINE void StartNewLanes() {
    f_(s_.y, s_.tmp, bad_);
    for (int i = 0; i < kW; ++i) {
      if (!fresh_[i]) continue;
      for (int c = 0; c < N; ++c) s_.k1[c][i] = s_.tmp[c][i];
    }
    double h0[kW];
    for (int i = 0; i < kW; ++i) {
      h0[i] = 0;
      if (!fresh_[i]) continue;
      double dn0 = 0, dn1 = 0;
      for (int c = 0; c < N; ++c) {
        const double sk = opt_.atol + opt_.rtol * std::abs(s_.y[c][i]);
        dn0 += (s_.y[c][i] / sk) * (s_.y[c][i] / sk);
        dn1 += (s_.k1[c][i] / sk) * (s_.k1[c][i] / sk);
      }
      dn0 = std::sqrt(dn0 / N);
      dn1 = std::sqrt(dn1 / N);
      double h = (dn0 < 1e-5 || dn1 < 1e-5) ? 1e-6 : 0.01 * dn0 / dn1;
      h = std::min(h, lanes_[i].t_end);
      h0[i] = h;
      dn1_[i] = dn1;
    }
    for (int c = 0; c < N; ++c) {
      for (int i = 0; i < kW; ++i) s_.ynew[c][i] = s_.y[c][i] + h0[i] * s_.k1[c][i];
    }
    f_(s_.ynew, s_.tmp, bad_);
    for (int i = 0; i < kW; ++i) {
      if (!fresh_[i]) continue;
      fresh_[i] = false;
      lanes_[i].result.rhs_evals += 2;
      if (bad_[i] != kLaneOk) {
        Fail(i, FailureMessage(bad_[i]));
        continue;
      }
      double dd = 0;
      for (int c = 0; c < N; ++c) {
        const double sk = opt_.atol + opt_.rtol * std::abs(s_.y[c][i]);
        const double q = (s_.tmp[c][i] - s_.k1[c][i]) / sk;
        dd += q * q;
      }
      dd = std::sqrt(dd / N) / h0[i];
      const double m = std::max(dn1_[i], dd);
      const double h1 = m <= 1e-15 ? std::max(1e-6, h0[i] * 1e-3) : std::pow(0.01 / m, 0.2);
      lanes_[i].h = std::min(100 * h0[i], h1);
    }
  }

  // One step of every lane: the stages, then per lane acceptance, events and step control.
  DISC_LANES_INLINE void StepAll() {
    for (int i = 0; i < kW; ++i) {
      Lane& l = lanes_[i];
      s_.h[i] = 0.0;
      if (!l.active) continue;
      if (l.result.steps + rejected_[i] >= opt_.max_steps) {
        Fail(i, "step budget of " + std::to_string(opt_.max_steps) +
                    " steps exhausted at t = " + std::to_string(l.t) + " s");
        continue;
      }
      if (l.t + l.h > l.t_end) l.h = l.t_end - l.t;
      if (!(l.h > 1e-14 * std::max(1.0, std::abs(l.t)))) {
        Fail(i, "step size collapsed to " + std::to_string(l.h) + " at t = " + std::to_string(l.t) +
                    " s");
        continue;
      }
      s_.h[i] = l.h;
    }
    Step(f_, s_, opt_.rtol, opt_.atol, bad_);
    StepFactors(s_);
    if (stats_) stats_->lane_evals += 6 * kW;
    LaneMask<kW> accepted;
    for (int i = 0; i < kW; ++i) {
      accepted.m[i] = 0;
      if (!lanes_[i].active) continue;
      lanes_[i].result.rhs_evals += 6;
      if (bad_[i] != kLaneOk) {
        Fail(i, FailureMessage(bad_[i]));
        continue;
      }
      if (AfterStep(i)) accepted.m[i] = -1;
    }
    Advance(s_, accepted);
  }

  bool Dry() const { return dry_; }

 private:
  // Puts a flight in lane i; false when it needed no integration (reported at once).
  bool Load(int i, const FlightSpec& spec, long tag) {
    spec.Validate();
    if (spec.formulation != formulation_) {
      throw InvalidArgument("SimulateBatch: flight of formulation " +
                            FormulationName(spec.formulation) + " in a batch of " +
                            FormulationName(formulation_));
    }
    Lane& l = lanes_[i];
    l = Lane();
    l.tag = tag;
    l.t_end = opt_.t_max_s;
    l.azimuth = spec.launch.azimuth_rad;
    l.result.apex_height_m = spec.launch.height_m;
    const Eigen::VectorXd s0 = InitialState(spec);
    double y[N];
    if constexpr (kThesis) {
      y[0] = std::sin(s0[0]);
      y[1] = std::cos(s0[0]);
      y[2] = std::sin(s0[1]);
      y[3] = std::cos(s0[1]);
      for (int c = 2; c < 8; ++c) y[c + 2] = s0[c];
    } else {
      for (int c = 0; c < N; ++c) y[c] = s0[c];
    }
    if (y[iy] <= 0 && y[ivy] <= 0) {  // launched at ground level, downwards: lands at once
      Land(i, 0.0, y);
      Report(i);
      return false;
    }
    f_.k.Set(i, MakeConstants(spec.model));
    for (int c = 0; c < N; ++c) s_.y[c][i] = y[c];
    bad_[i] = kLaneOk;
    rejected_[i] = 0;
    s_.err_old[i] = 1e-4;
    fresh_[i] = true;
    l.active = true;
    return true;
  }

  // Acceptance, events and step control of lane i after Step; true when the step is accepted
  // and the flight goes on (the lane then takes ynew).
  bool AfterStep(int i) {
    Lane& l = lanes_[i];
    double en = s_.en[i];
    if (!std::isfinite(en)) en = 1e10;  // as a rejected step: shrink
    const double h = l.h;
    if (!(en <= 1.0)) {
      ++rejected_[i];
      if (stats_) ++stats_->rejected;
      l.h = h / s_.fac_reject[i];
      l.last_rejected = true;
      return false;
    }
    if (!s_.finite[i]) {
      Fail(i, "non-finite state at t = " + std::to_string(l.t + h) + " s");
      return false;
    }
    ++l.result.steps;
    const double t0 = l.t, t1 = l.t + h;
    const double vy0 = s_.y[ivy][i], vy1 = s_.ynew[ivy][i];
    const double y0 = s_.y[iy][i], y1 = s_.ynew[iy][i];
    const bool apex = vy0 > 0 && vy1 <= 0, lands = y0 > 0 && y1 <= 0;
    if (apex || lands) {
      DenseSegment<double, N> seg;
      seg.t0 = t0;
      seg.h = h;
      for (int c = 0; c < N; ++c) {
        seg.r1[c] = s_.y[c][i];
        seg.r2[c] = s_.ynew[c][i] - s_.y[c][i];
        seg.r3[c] = h * s_.k1[c][i] - seg.r2[c];
        seg.r4[c] = seg.r2[c] - h * s_.k7[c][i] - seg.r3[c];
        seg.r5[c] = h * (d1 * s_.k1[c][i] + d3 * s_.k3[c][i] + d4 * s_.k4[c][i] + d5 * s_.k5[c][i] +
                         d6 * s_.k6[c][i] + d7 * s_.k7[c][i]);
      }
      if (apex) {
        const double ta = LocateRoot(seg, ivy, t0, t1);
        const double ya = seg.EvalScalar(iy, ta);
        if (ya > l.result.apex_height_m) {
          l.result.apex_height_m = ya;
          l.result.apex_time_s = ta;
        }
      }
      if (lands) {
        const double tl = LocateRoot(seg, iy, t0, t1);
        const Eigen::Matrix<double, N, 1> s = seg.Eval(tl);
        Land(i, tl, s.data());
        Report(i);
        return false;
      }
    }
    l.t = t1;
    // PI step control (Hairer's dopri5: beta = 0.04), as model/rk.h; factor from StepFactors.
    double hn = h / s_.fac_accept[i];
    if (l.last_rejected) hn = std::min(hn, h);
    s_.err_old[i] = std::max(en, 1e-4);
    l.last_rejected = false;
    l.h = hn;
    if (!(l.t < l.t_end)) {
      l.result.landed = false;
      l.result.flight_time_s = l.t;
      l.result.status = "no landing within t_max = " + std::to_string(opt_.t_max_s) + " s";
      Report(i);
      return false;
    }
    return true;
  }

  void Land(int i, double t, const double* s) {
    FlightResult& r = lanes_[i].result;
    r.landed = true;
    r.status = "ok";
    r.flight_time_s = t;
    const double x = s[kPos], z = s[kPos + 2];
    r.range_m = std::hypot(x, z);  // MODEL.md §8: net horizontal distance
    r.downrange_m = x;
    r.lateral_m = z;
    const Eigen::Vector3d v(s[kVel], s[kVel + 1], s[kVel + 2]);
    r.landing_velocity = Eigen::AngleAxisd(lanes_[i].azimuth, Eigen::Vector3d::UnitY()) * v;
    if constexpr (kThesis) {
      r.landing_alpha_rad = std::atan2(s[0], s[1]);
      r.landing_phi_rad = std::atan2(s[2], s[3]);
    } else {
      const Eigen::Vector3d n(s[6], s[7], s[8]);
      if (v.norm() > 0 && n.norm() > 0) {
        AnglesFromNormal(v, n.normalized(), &r.landing_alpha_rad, &r.landing_phi_rad);
      }
    }
  }

  // As Simulate() reports a flight whose integration threw: not landed, time 0, the message.
  void Fail(int i, const std::string& message) {
    FlightResult& r = lanes_[i].result;
    r.landed = false;
    r.status = message;
    r.flight_time_s = 0;
    r.range_m = r.downrange_m = r.lateral_m = 0;
    Report(i);
  }

  void Report(int i) {
    Lane& l = lanes_[i];
    if (stats_) {
      ++stats_->flights;
      stats_->steps += l.result.steps;
      stats_->rhs_evals += l.result.rhs_evals;
    }
    l.active = false;
    fresh_[i] = false;
    s_.h[i] = 0.0;
    done_(l.tag, std::move(l.result));
  }

  Formulation formulation_;
  const IntegratorOptions& opt_;
  const std::function<bool(FlightSpec*, long*)>& next_;
  const std::function<void(long, FlightResult&&)>& done_;
  BatchStats* stats_;
  Rhs f_;
  Stages<N> s_;
  std::array<Lane, kW> lanes_;
  int bad_[kW];
  bool fresh_[kW] = {};
  long rejected_[kW] = {};
  double dn1_[kW] = {};
  bool dry_ = false;
};

template <typename Rhs>
DISC_LANES_INLINE void RunBatch(Batch<Rhs>& b) {
  for (;;) {
    if (b.Refill()) b.StartNewLanes();
    if (b.AnyActive()) {
      b.StepAll();
    } else if (b.Dry()) {
      break;
    }
  }
}

// The same loop compiled twice: for the build's instruction set, and for AVX2 with fused
// multiply-add where the CPU has both (chosen at run time, so the generic x86-64 binary runs
// everywhere). This file is compiled with -ffp-contract=fast (model/CMakeLists.txt), so the AVX2
// copy fuses a * b + c where it finds one: a stage sum of Dormand-Prince is a chain of them, and
// the thesis right-hand side needs 8 % fewer instructions. The copies then round differently and
// agree to within the integration error, not bit for bit (without FMA they gave the same bits,
// and a one-thread Table 4.4 slice took 13 % longer: bench/bench_model.cc).
template <typename Rhs>
void RunGeneric(Batch<Rhs>& b) {
  RunBatch(b);
}
#if defined(__GNUC__) && defined(__x86_64__)
#define DISC_HAVE_AVX2_COPY 1
template <typename Rhs>
__attribute__((target("avx2,fma"))) void RunAvx2(Batch<Rhs>& b) {
  RunBatch(b);
}
#endif

// Whether SimulateBatch and LaneRhsSeconds run the AVX2 copy.
bool UseAvx2Copy(bool allow_avx2) {
#ifdef DISC_HAVE_AVX2_COPY
  return allow_avx2 && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  (void)allow_avx2;
  return false;
#endif
}

template <typename Rhs>
void Dispatch(Formulation formulation, const IntegratorOptions& opt,
              const std::function<bool(FlightSpec*, long*)>& next,
              const std::function<void(long, FlightResult&&)>& done, BatchStats* stats,
              bool allow_avx2) {
  Batch<Rhs> b(formulation, opt, next, done, stats);
#ifdef DISC_HAVE_AVX2_COPY
  if (UseAvx2Copy(allow_avx2)) {
    RunAvx2(b);
    return;
  }
#endif
  RunGeneric(b);
}

template <typename Rhs>
DISC_LANES_INLINE double ChainRhs(const Rhs& f, Stages<Rhs::kSize>& s, long calls) {
  int bad[kW] = {};
  for (long n = 0; n < calls; ++n) {
    f(s.y, s.k1, bad);
    for (int c = 0; c < Rhs::kSize; ++c) s.y[c] += 1e-7 * s.k1[c];
  }
  double sum = 0;
  for (int i = 0; i < kW; ++i) sum += s.y[Rhs::kVel][i];
  return sum;
}
template <typename Rhs>
double ChainGeneric(const Rhs& f, Stages<Rhs::kSize>& s, long calls) {
  return ChainRhs(f, s, calls);
}
#ifdef DISC_HAVE_AVX2_COPY
template <typename Rhs>
__attribute__((target("avx2,fma"))) double ChainAvx2(const Rhs& f, Stages<Rhs::kSize>& s,
                                                     long calls) {
  return ChainRhs(f, s, calls);
}
#endif

template <typename Rhs>
double TimeRhs(Formulation formulation, long evaluations, bool allow_avx2) {
  Rhs f;
  if constexpr (Rhs::kSize == 10) f.atan2_revision = formulation == Formulation::kThesisAtan2;
  Stages<Rhs::kSize> s;
  for (int i = 0; i < kW; ++i) {
    FlightSpec spec = Preset("ruellia-notebook");
    spec.formulation = formulation;
    spec.launch.phi0_rad = (100 + 20 * i) * kDegToRad;
    spec.model.disc.spin_hz = 300 + 400 * i;
    f.k.Set(i, MakeConstants(spec.model));
    const Eigen::VectorXd s0 = InitialState(spec);
    if constexpr (Rhs::kSize == 10) {
      s.y[0][i] = std::sin(s0[0]);
      s.y[1][i] = std::cos(s0[0]);
      s.y[2][i] = std::sin(s0[1]);
      s.y[3][i] = std::cos(s0[1]);
      for (int c = 2; c < 8; ++c) s.y[c + 2][i] = s0[c];
    } else {
      for (int c = 0; c < 9; ++c) s.y[c][i] = s0[c];
    }
  }
  const long calls = std::max(1L, evaluations / kW);
  const auto t0 = std::chrono::steady_clock::now();
  double sink = 0;
#ifdef DISC_HAVE_AVX2_COPY
  sink = UseAvx2Copy(allow_avx2) ? ChainAvx2(f, s, calls) : ChainGeneric(f, s, calls);
#else
  sink = ChainGeneric(f, s, calls);
#endif
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!std::isfinite(sink)) throw Error("LaneRhsSeconds: the timed states left the model");
  return el / (static_cast<double>(calls) * kW);
}

}  // namespace

double LaneRhsSeconds(Formulation formulation, long evaluations, bool allow_avx2) {
  if (formulation == Formulation::kVector) {
    return TimeRhs<VectorLaneRhs<kW>>(formulation, evaluations, allow_avx2);
  }
  return TimeRhs<ThesisLaneRhs<kW>>(formulation, evaluations, allow_avx2);
}

int BatchLanes() { return kW; }

std::string BatchInstructionSet(bool allow_avx2) {
  return UseAvx2Copy(allow_avx2) ? "avx2+fma" : "generic";
}

void SimulateBatch(Formulation formulation, const IntegratorOptions& opt,
                   const std::function<bool(FlightSpec* spec, long* tag)>& next,
                   const std::function<void(long tag, FlightResult&& result)>& done,
                   BatchStats* stats, const BatchOptions& batch) {
  opt.Validate();
  if (opt.kind != IntegratorKind::kRungeKutta) {
    throw InvalidArgument("SimulateBatch: integrator " + IntegratorName(opt.kind) +
                          " cannot run in lanes; use rk45 or Simulate()");
  }
  if (formulation == Formulation::kVector) {
    Dispatch<VectorLaneRhs<kW>>(formulation, opt, next, done, stats, batch.allow_avx2);
  } else {
    Dispatch<ThesisLaneRhs<kW>>(formulation, opt, next, done, stats, batch.allow_avx2);
  }
}

std::vector<FlightResult> SimulateBatch(const std::vector<FlightSpec>& specs,
                                        const IntegratorOptions& opt, BatchStats* stats,
                                        const BatchOptions& batch) {
  std::vector<FlightResult> out(specs.size());
  for (Formulation f : {Formulation::kThesis, Formulation::kThesisAtan2, Formulation::kVector}) {
    std::size_t pos = 0;
    auto next = [&](FlightSpec* spec, long* tag) {
      while (pos < specs.size() && specs[pos].formulation != f) ++pos;
      if (pos == specs.size()) return false;
      *spec = specs[pos];
      *tag = static_cast<long>(pos++);
      return true;
    };
    auto done = [&](long tag, FlightResult&& r) { out[static_cast<std::size_t>(tag)] = r; };
    SimulateBatch(f, opt, next, done, stats, batch);
  }
  return out;
}

}  // namespace disc
