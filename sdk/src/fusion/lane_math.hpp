// SPDX-License-Identifier: Apache-2.0
// SIMD lanes for the batched QEKF (fusion/qekf_batch.hpp, docs/fusion.md "The batch"): a float
// vector of kLaneWidth lanes with its operators, a lane mask, select (branches as masks), and the
// short polynomials the batch's hot path uses instead of libm (sin/cos of a half rotation angle,
// asin of the dip, atan2 of the heading), each with its measured maximum error.
//
// GCC and Clang (the project's g++ 12 and the mingw-w64 cross compiler) get the generic vector
// extensions, which compile to SSE2 at the x86-64 baseline (no -march, no intrinsics headers);
// any other compiler (MSVC) gets the same interface on plain arrays, which it may vectorise
// (GK_LANES_PORTABLE selects them with GCC too).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

// The batch's small helpers take lanes by pointer; inlined, they stay in registers.
#if defined(__GNUC__) || defined(__clang__)
#define GK_LANES_INLINE inline __attribute__((always_inline))
#else
#define GK_LANES_INLINE inline
#endif

namespace gk::fusion::lanes {

/// Units processed together: one SSE register of floats.
#define GK_LANES_WIDTH 4
inline constexpr int kLaneWidth = GK_LANES_WIDTH;

// GK_LANES_PORTABLE forces the plain arrays (to check that form with GCC).
#if (defined(__GNUC__) || defined(__clang__)) && !defined(GK_LANES_PORTABLE)
#define GK_LANES_VECTOR_EXT 1
using RawF = float __attribute__((vector_size(4 * kLaneWidth)));
using RawI = std::int32_t __attribute__((vector_size(4 * kLaneWidth)));
#else
#define GK_LANES_VECTOR_EXT 0
#endif

/// A lane mask: all bits set (true) or clear (false) per lane.
struct M {
#if GK_LANES_VECTOR_EXT
  RawI v;
#else
  std::int32_t v[kLaneWidth];
#endif
  static M all(bool b) {
    M m;
    for (int i = 0; i < kLaneWidth; ++i) m.v[i] = b ? -1 : 0;
    return m;
  }
  /// kLaneWidth lanes from @p p (0: false, anything else as it is).
  static M load(const std::int32_t *p) {
    M m;
    std::memcpy(&m.v, p, sizeof m.v);
    return m;
  }
  bool lane(int i) const { return v[i] != 0; }
  void set_lane(int i, bool b) { v[i] = b ? -1 : 0; }
  /// True when any lane is set (the hot path skips an update no lane needs).
  bool any() const {
    std::int32_t acc = 0;
    for (int i = 0; i < kLaneWidth; ++i) acc |= v[i];
    return acc != 0;
  }
};

#if GK_LANES_VECTOR_EXT
inline M operator&(M a, M b) { return M{a.v & b.v}; }
inline M operator|(M a, M b) { return M{a.v | b.v}; }
inline M operator~(M a) { return M{~a.v}; }
/// Integer lanes (status bits) use M too: @p b in every lane, and the mask of the non-zero lanes.
inline M splat(std::uint32_t b) { return M{RawI{} + static_cast<std::int32_t>(b)}; }
inline M nonzero(M a) { return M{a.v != 0}; }
#else
inline M splat(std::uint32_t b) {
  M r;
  for (int i = 0; i < kLaneWidth; ++i) r.v[i] = static_cast<std::int32_t>(b);
  return r;
}
inline M nonzero(M a) {
  M r;
  for (int i = 0; i < kLaneWidth; ++i) r.v[i] = a.v[i] != 0 ? -1 : 0;
  return r;
}
inline M operator&(M a, M b) {
  M r;
  for (int i = 0; i < kLaneWidth; ++i) r.v[i] = a.v[i] & b.v[i];
  return r;
}
inline M operator|(M a, M b) {
  M r;
  for (int i = 0; i < kLaneWidth; ++i) r.v[i] = a.v[i] | b.v[i];
  return r;
}
inline M operator~(M a) {
  M r;
  for (int i = 0; i < kLaneWidth; ++i) r.v[i] = ~a.v[i];
  return r;
}
#endif

/// kLaneWidth floats.
struct F {
#if GK_LANES_VECTOR_EXT
  RawF v;
  F() : v(RawF{} + 0.0f) {}
  F(float x) : v(RawF{} + x) {}  // NOLINT: broadcast, as a scalar in an expression
  explicit F(RawF r) : v(r) {}
#else
  float v[kLaneWidth];
  F() {
    for (float &x : v) x = 0.0f;
  }
  F(float x) {  // NOLINT: broadcast
    for (float &y : v) y = x;
  }
#endif
  float lane(int i) const { return v[i]; }
  void set_lane(int i, float x) { v[i] = x; }
  /// kLaneWidth floats from @p p, one per lane (no alignment needed).
  static F load(const float *p) {
    F r;
    std::memcpy(&r.v, p, sizeof r.v);
    return r;
  }
};

#if GK_LANES_VECTOR_EXT
inline F operator+(F a, F b) { return F(a.v + b.v); }
inline F operator-(F a, F b) { return F(a.v - b.v); }
inline F operator*(F a, F b) { return F(a.v * b.v); }
inline F operator/(F a, F b) { return F(a.v / b.v); }
inline F operator-(F a) { return F(-a.v); }
inline M operator<(F a, F b) { return M{a.v < b.v}; }
inline M operator>(F a, F b) { return M{a.v > b.v}; }
inline M operator<=(F a, F b) { return M{a.v <= b.v}; }
inline M operator>=(F a, F b) { return M{a.v >= b.v}; }
inline M operator==(F a, F b) { return M{a.v == b.v}; }
/// Lane by lane: m ? a : b.
inline F select(M m, F a, F b) {
  return F(reinterpret_cast<RawF>((m.v & reinterpret_cast<RawI>(a.v)) |
                                  (~m.v & reinterpret_cast<RawI>(b.v))));
}
inline M select(M m, M a, M b) { return M{(m.v & a.v) | (~m.v & b.v)}; }
inline F abs(F a) { return F(reinterpret_cast<RawF>(reinterpret_cast<RawI>(a.v) & 0x7fffffff)); }
/// Finite (not inf, not NaN), from the exponent bits: immune to -ffinite-math-only.
inline M isfinite(F a) { return M{(reinterpret_cast<RawI>(a.v) & 0x7f800000) != 0x7f800000}; }
// SSE's sqrtps where the compiler offers it (std::sqrt on a lane sets errno and is not
// vectorised at -O2); correctly rounded either way.
#if defined(__SSE__) && defined(__has_builtin)
#if __has_builtin(__builtin_ia32_sqrtps) && GK_LANES_WIDTH == 4
#define GK_LANES_SQRTPS 1
#endif
#endif
inline F sqrt(F a) {
#ifdef GK_LANES_SQRTPS
  return F(__builtin_ia32_sqrtps(a.v));
#else
  F r;
  for (int i = 0; i < kLaneWidth; ++i) r.v[i] = std::sqrt(a.v[i]);
  return r;
#endif
}
#else
#define GK_LANES_BINOP(op)                                          \
  inline F operator op(F a, F b) {                                  \
    F r;                                                            \
    for (int i = 0; i < kLaneWidth; ++i) r.v[i] = a.v[i] op b.v[i]; \
    return r;                                                       \
  }
GK_LANES_BINOP(+)
GK_LANES_BINOP(-)
GK_LANES_BINOP(*)
GK_LANES_BINOP(/)
#undef GK_LANES_BINOP
inline F operator-(F a) {
  F r;
  for (int i = 0; i < kLaneWidth; ++i) r.v[i] = -a.v[i];
  return r;
}
#define GK_LANES_CMP(op)                                                     \
  inline M operator op(F a, F b) {                                           \
    M r;                                                                     \
    for (int i = 0; i < kLaneWidth; ++i) r.v[i] = a.v[i] op b.v[i] ? -1 : 0; \
    return r;                                                                \
  }
GK_LANES_CMP(<)
GK_LANES_CMP(>)
GK_LANES_CMP(<=)
GK_LANES_CMP(>=)
GK_LANES_CMP(==)
#undef GK_LANES_CMP
inline F select(M m, F a, F b) {
  F r;
  for (int i = 0; i < kLaneWidth; ++i) r.v[i] = m.v[i] ? a.v[i] : b.v[i];
  return r;
}
inline M select(M m, M a, M b) { return (m & a) | (~m & b); }
inline F abs(F a) {
  F r;
  for (int i = 0; i < kLaneWidth; ++i) r.v[i] = std::fabs(a.v[i]);
  return r;
}
inline M isfinite(F a) {
  M r;
  for (int i = 0; i < kLaneWidth; ++i) {
    std::uint32_t bits;
    std::memcpy(&bits, &a.v[i], sizeof bits);
    r.v[i] = (bits & 0x7f800000u) != 0x7f800000u ? -1 : 0;
  }
  return r;
}
inline F sqrt(F a) {
  F r;
  for (int i = 0; i < kLaneWidth; ++i) r.v[i] = std::sqrt(a.v[i]);
  return r;
}
#endif

inline F &operator+=(F &a, F b) { return a = a + b; }
inline F &operator-=(F &a, F b) { return a = a - b; }
inline F &operator*=(F &a, F b) { return a = a * b; }
inline M &operator|=(M &a, M b) { return a = a | b; }
inline M &operator&=(M &a, M b) { return a = a & b; }
/// std::min/std::max's choice (a NaN in b is passed on only where a is NaN too).
inline F min(F a, F b) { return select(b < a, b, a); }
inline F max(F a, F b) { return select(a < b, b, a); }
/// a = m ? b : a.
inline void assign(M m, F &a, F b) { a = select(m, b, a); }

// ----- polynomials -----
// Coefficients are Cephes' single-precision minimax fits (S. L. Moshier, Cephes Math Library,
// sinf.c, asinf.c, atanf.c); the ranges are reduced here without branches (select). The errors
// stated are the maxima measured against double libm by tests/fusion/qekf_batch_test.cpp
// (PolynomialErrors), on dense grids of the whole stated range.

/// Half-angle polynomials of quat_exp for z = (angle / 2)^2 with angle / 2 in [0, pi/4]:
/// sin(h) / h and cos(h). Max error: sinc 5.0e-8 relative, cos 7.3e-8 absolute (bound tested:
/// 1e-7 each, under one float ulp of 1).
/// The caller falls back to libm where h > pi/4 (a per-sample rotation above 90 deg).
inline constexpr float kHalfAnglePolyMax = 0.785398163f;  // pi/4
inline F sinc_of_sq(F z) {
  return F(1.0f) +
         z * (F(-1.6666654611e-1f) + z * (F(8.3321608736e-3f) + z * F(-1.9515295891e-4f)));
}
inline F cos_of_sq(F z) {
  return F(1.0f) - F(0.5f) * z +
         z * z *
             (F(4.166664568298827e-2f) +
              z * (F(-1.388731625493765e-3f) + z * F(2.443315711809948e-5f)));
}

/// asin on [-1, 1] (inputs clamped there). Max error 1.7e-7 rad absolute (tested: 2e-7). |x| > 0.5
/// uses asin(x) = pi/2 - 2 asin(sqrt((1 - |x|) / 2)).
inline F asin(F x) {
  const F ax = min(abs(x), F(1.0f));
  const M big = ax > F(0.5f);
  const F z = select(big, F(0.5f) * (F(1.0f) - ax), ax * ax);
  const F s = select(big, sqrt(z), ax);
  const F p = ((((F(4.2163199048e-2f) * z + F(2.4181311049e-2f)) * z + F(4.5470025998e-2f)) * z +
                F(7.4953002686e-2f)) *
                   z +
               F(1.6666752422e-1f)) *
                  z * s +
              s;
  const F r = select(big, F(1.5707963267948966f) - (p + p), p);
  return select(x < F(0.0f), -r, r);
}

/// atan2(y, x) in [-pi, pi]; 0 where both are 0 (as libm's atan2(+0, +0)); the sign of a zero y
/// is not told apart (-pi and pi are one heading). Max error 2.7e-7 rad absolute, about one float
/// ulp at pi (tested: 3e-7). The ratio min/max of |x|, |y| in [0, 1] is reduced once more at
/// tan(pi/8).
inline F atan2(F y, F x) {
  const F ax = abs(x);
  const F ay = abs(y);
  const M swap = ay > ax;
  const F num = select(swap, ax, ay);
  const F den = select(swap, ay, ax);
  F t = select(den > F(0.0f), num / den, F(0.0f));
  const M mid = t > F(0.4142135623730950f);  // tan(pi/8)
  t = select(mid, (t - F(1.0f)) / (t + F(1.0f)), t);
  const F z = t * t;
  F r = (((F(8.05374449538e-2f) * z - F(1.38776856032e-1f)) * z + F(1.99777106478e-1f)) * z -
         F(3.33329491539e-1f)) *
            z * t +
        t;
  r = select(mid, r + F(0.7853981633974483f), r);
  r = select(swap, F(1.5707963267948966f) - r, r);
  r = select(x < F(0.0f), F(3.14159265358979323846f) - r, r);
  return select(y < F(0.0f), -r, r);
}

}  // namespace gk::fusion::lanes
