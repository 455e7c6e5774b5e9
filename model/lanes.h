// A fixed number of doubles operated on element by element: the SIMD lanes of the batched
// integrator (model/batch_simulate.h). Every operation is a plain loop over the lanes, forced
// inline, so the compiler turns it into vector instructions of whatever width the enclosing
// function is compiled for (SSE2 in the generic x86-64 build, AVX2 in a target_clones copy).
// Lanes never mix: lane i of a result depends only on lane i of the operands, and every
// operation is correctly rounded IEEE arithmetic (no approximations), so a lane computes bit for
// bit what a scalar loop compiled alike would. Where the enclosing function may fuse a * b + c
// (the AVX2+FMA copy of model/batch_simulate.cc), it rounds once there, as that scalar loop would.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__GNUC__)
#define DISC_LANES_INLINE inline __attribute__((always_inline))
#else
#define DISC_LANES_INLINE inline
#endif

namespace disc {

template <int W>
struct Lanes {
  static constexpr int kWidth = W;
  alignas(8 * W) double v[W];

  Lanes() = default;
  DISC_LANES_INLINE Lanes(double x) {  // NOLINT: broadcast, implicit on purpose
    for (int i = 0; i < W; ++i) v[i] = x;
  }
  DISC_LANES_INLINE double& operator[](int i) { return v[i]; }
  DISC_LANES_INLINE double operator[](int i) const { return v[i]; }
};

// A lane mask: all bits set (true) or clear, so selects compile to blends. Comparisons and
// selects are written as integer and bit operations: as `a > b ? -1 : 0` and `m ? a : b`, GCC 12
// vectorised only part of them and compiled the rest to scalar compares and branches (the AVX2
// copy of the thesis right-hand side on 8 lanes: 1416 instructions then, 694 now, same bits).
template <int W>
struct LaneMask {
  alignas(8 * W) std::int64_t m[W];
  DISC_LANES_INLINE bool operator[](int i) const { return m[i] != 0; }
};

#define DISC_LANES_BINARY(OP)                                                    \
  template <int W>                                                               \
  DISC_LANES_INLINE Lanes<W> operator OP(const Lanes<W>& a, const Lanes<W>& b) { \
    Lanes<W> r;                                                                  \
    for (int i = 0; i < W; ++i) r.v[i] = a.v[i] OP b.v[i];                       \
    return r;                                                                    \
  }                                                                              \
  template <int W>                                                               \
  DISC_LANES_INLINE Lanes<W> operator OP(double a, const Lanes<W>& b) {          \
    Lanes<W> r;                                                                  \
    for (int i = 0; i < W; ++i) r.v[i] = a OP b.v[i];                            \
    return r;                                                                    \
  }                                                                              \
  template <int W>                                                               \
  DISC_LANES_INLINE Lanes<W> operator OP(const Lanes<W>& a, double b) {          \
    Lanes<W> r;                                                                  \
    for (int i = 0; i < W; ++i) r.v[i] = a.v[i] OP b;                            \
    return r;                                                                    \
  }                                                                              \
  template <int W>                                                               \
  DISC_LANES_INLINE Lanes<W>& operator OP##=(Lanes<W>& a, const Lanes<W>& b) {   \
    for (int i = 0; i < W; ++i) a.v[i] = a.v[i] OP b.v[i];                       \
    return a;                                                                    \
  }
DISC_LANES_BINARY(+)
DISC_LANES_BINARY(-)
DISC_LANES_BINARY(*)
DISC_LANES_BINARY(/)
#undef DISC_LANES_BINARY

template <int W>
DISC_LANES_INLINE Lanes<W> operator-(const Lanes<W>& a) {
  Lanes<W> r;
  for (int i = 0; i < W; ++i) r.v[i] = -a.v[i];
  return r;
}

#define DISC_LANES_COMPARE(NAME, OP)                                                   \
  template <int W>                                                                     \
  DISC_LANES_INLINE LaneMask<W> NAME(const Lanes<W>& a, const Lanes<W>& b) {           \
    LaneMask<W> r;                                                                     \
    for (int i = 0; i < W; ++i) r.m[i] = -static_cast<std::int64_t>(a.v[i] OP b.v[i]); \
    return r;                                                                          \
  }
DISC_LANES_COMPARE(Greater, >)
DISC_LANES_COMPARE(LessEqual, <=)
#undef DISC_LANES_COMPARE

template <int W>
DISC_LANES_INLINE LaneMask<W> operator|(const LaneMask<W>& a, const LaneMask<W>& b) {
  LaneMask<W> r;
  for (int i = 0; i < W; ++i) r.m[i] = a.m[i] | b.m[i];
  return r;
}
template <int W>
DISC_LANES_INLINE LaneMask<W> operator&(const LaneMask<W>& a, const LaneMask<W>& b) {
  LaneMask<W> r;
  for (int i = 0; i < W; ++i) r.m[i] = a.m[i] & b.m[i];
  return r;
}
template <int W>
DISC_LANES_INLINE LaneMask<W> operator~(const LaneMask<W>& a) {
  LaneMask<W> r;
  for (int i = 0; i < W; ++i) r.m[i] = ~a.m[i];
  return r;
}

// mask ? a : b, lane by lane.
template <int W>
DISC_LANES_INLINE Lanes<W> Select(const LaneMask<W>& mask, const Lanes<W>& a, const Lanes<W>& b) {
  std::int64_t ab[W], bb[W];
  std::memcpy(ab, a.v, sizeof ab);
  std::memcpy(bb, b.v, sizeof bb);
  for (int i = 0; i < W; ++i) ab[i] = (ab[i] & mask.m[i]) | (bb[i] & ~mask.m[i]);
  Lanes<W> r;
  std::memcpy(r.v, ab, sizeof ab);
  return r;
}

// True when any lane of the mask is set.
template <int W>
DISC_LANES_INLINE bool Any(const LaneMask<W>& a) {
  std::int64_t r = 0;
  for (int i = 0; i < W; ++i) r |= a.m[i];
  return r != 0;
}

// Correctly rounded square root (a vector sqrt where math-errno is off, as in batch_simulate.cc).
template <int W>
DISC_LANES_INLINE Lanes<W> Sqrt(const Lanes<W>& a) {
  Lanes<W> r;
  for (int i = 0; i < W; ++i) r.v[i] = std::sqrt(a.v[i]);
  return r;
}
template <int W>
DISC_LANES_INLINE Lanes<W> Abs(const Lanes<W>& a) {
  Lanes<W> r;
  for (int i = 0; i < W; ++i) r.v[i] = std::fabs(a.v[i]);
  return r;
}
// |mag| with the sign of each lane of `sign` (std::copysign).
template <int W>
DISC_LANES_INLINE Lanes<W> CopySign(double mag, const Lanes<W>& sign) {
  Lanes<W> r;
  for (int i = 0; i < W; ++i) r.v[i] = std::copysign(mag, sign.v[i]);
  return r;
}
template <int W>
DISC_LANES_INLINE Lanes<W> Max(const Lanes<W>& a, const Lanes<W>& b) {
  Lanes<W> r;
  for (int i = 0; i < W; ++i) r.v[i] = a.v[i] > b.v[i] ? a.v[i] : b.v[i];
  return r;
}

}  // namespace disc
