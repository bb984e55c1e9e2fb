// SPDX-License-Identifier: Apache-2.0
// The two circular functions the solver's per-frame loop needs (solver.cpp), as inline double
// polynomials instead of libm calls: atan2 (to report each joint angle from its half-angle pair)
// and sincos (to turn a half-angle pair by a Gauss-Newton step or a heading offset). libm's
// atan2 was a quarter of BM_SkeletonSolveBothSides (90 calls a frame, ~23 ns each); these inline
// into the loop, need no call and no errno, and cost a division or a rounding plus a dozen
// multiply-adds.
//
// Accuracy (absolute, radians for atan2 and plain numbers for sincos), from fits whose own error
// is below double rounding, so what is left is rounding; tests/skeleton/fast_trig_test.cpp sweeps
// each function's whole domain against long-double libm and checks these bounds:
//   atan2(y, x): |error| <= kAtan2MaxError = 1e-15 for every finite (x, y) with |x| + |y| finite
//                (std::atan2 itself is within 0.5-1 ulp, 2.2e-16 near pi).
//   sincos(x):   |error| <= kSinCosMaxError = 1e-15 for |x| <= kSinCosMaxArg = 1e6.
// Either is a thousand times below the solver's own Gauss-Newton tolerances and 1e11 times below
// the 0.01 deg the joint angles are promised to keep (docs/joint-angles.md).
//
// The coefficients are Chebyshev fits (mpmath.chebyfit, 40 digits, rounded to double) of
//   atan(sqrt(u)) / sqrt(u) on u in [0, tan^2(pi/8)], 11 terms, fit error 3.5e-17,
//   sin(sqrt(u)) / sqrt(u) and cos(sqrt(u)) on u in [0, (pi/4)^2], 7 terms each, fit errors
//   3.2e-18 and 4.8e-17;
// tests/skeleton/fit_fast_trig.py prints them again. turn_sincos() (the solver's Gauss-Newton
// turn) keeps its short Taylor series for small arguments, bounds below.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

namespace gk::skeleton::fast_trig {

inline constexpr double kAtan2MaxError = 1e-15;
inline constexpr double kSinCosMaxError = 1e-15;
/// sincos() is accurate for |x| up to this; beyond it (and for NaN or infinity) it returns NaN.
inline constexpr double kSinCosMaxArg = 1e6;

/// atan(t) for |t| <= tan(pi/8): t P(t^2).
[[gnu::always_inline]] inline double atan_reduced(double t) {
  // Estrin's scheme in u = t^2 (pairs, then u^2, u^4, u^8): a third of Horner's latency, which
  // the solver's loop would wait for.
  const double u = t * t;
  const double u2 = u * u;
  const double u4 = u2 * u2;
  const double p01 = -0x1.55555555551e4p-2 * u;  // c0 = 1 is added last, as t + t (...)
  const double p23 = 0x1.9999999934e50p-3 - 0x1.2492490095732p-3 * u;
  const double p45 = 0x1.c71c648aca6a2p-4 - 0x1.745baa2843f92p-4 * u;
  const double p67 = 0x1.3afb01bbe7601p-4 - 0x1.0ffbe63b09941p-4 * u;
  const double p89 = 0x1.d1fd545f28ae3p-5 - 0x1.64314395b2626p-5 * u;
  const double p10 = 0x1.5a482e20112ecp-6;
  const double p0_3 = p01 + p23 * u2;
  const double p4_7 = p45 + p67 * u2;
  const double p8_10 = p89 + p10 * u2;
  const double p = p0_3 + u4 * (p4_7 + u4 * p8_10);
  return t + t * p;  // the leading coefficient rounds to exactly 1
}

/// The angle of the point (x, y) in [-pi, pi], as std::atan2(y, x) (signed zeros included:
/// atan2(-0, -1) = -pi). (0, 0) gives 0 with y's sign; NaN in, NaN out. One division: the ratio
/// is reduced to |t| <= tan(pi/8) by atan(r) = pi/4 + atan((r - 1) / (r + 1)) and
/// atan(r) = pi/2 - atan(1 / r) without forming r.
[[gnu::always_inline]] inline double atan2(double y, double x) {
  constexpr double kTanPi8 = 0.41421356237309504880;  // sqrt(2) - 1
  constexpr double kPi = std::numbers::pi;
  const double ax = std::fabs(x);
  const double ay = std::fabs(y);
  double num = ay;
  double den = ax;
  double base = 0.0;
  if (ay <= kTanPi8 * ax) {
    // |angle| in [0, pi/8]: t = ay / ax.
  } else if (ax <= kTanPi8 * ay) {
    num = -ax;  // pi/2 - atan(ax / ay)
    den = ay;
    base = kPi / 2.0;
  } else {
    num = ay - ax;  // pi/4 + atan((ay - ax) / (ay + ax)), both terms exact or one rounding
    den = ay + ax;
    base = kPi / 4.0;
  }
  const double t = den > 0.0 ? num / den : (den == 0.0 ? 0.0 : den);  // (0, 0); NaN stays NaN
  double r = base + atan_reduced(t);
  if (std::signbit(x)) r = kPi - r;
  return std::copysign(r, y);
}

/// cos and sin of one angle.
struct CosSin {
  double c;
  double s;
};

/// cos(r) and sin(r) for |r| <= pi/4.
[[gnu::always_inline]] inline CosSin sincos_reduced(double r) {
  // Estrin's scheme in u = r^2, as atan_reduced().
  const double u = r * r;
  const double u2 = u * u;
  const double s12 = -0x1.5555555555543p-3 + 0x1.111111110f3dcp-7 * u;
  const double s34 = -0x1.a01a019ba956dp-13 + 0x1.71de3530aa14dp-19 * u;
  const double s56 = -0x1.ae5e37e850d20p-26 + 0x1.5d87699eb6a31p-33 * u;
  const double c12 = -0x1.fffffffffff79p-2 + 0x1.555555554e7ebp-5 * u;
  const double c34 = -0x1.6c16c163c5a72p-10 + 0x1.a019f7fd878ecp-16 * u;
  const double c56 = -0x1.27df400a3c797p-22 + 0x1.1b8af554d31b3p-29 * u;
  const double s = u * (s12 + u2 * (s34 + u2 * s56));
  const double c = u * (c12 + u2 * (c34 + u2 * c56));
  return {1.0 + c, r + r * s};  // both leading coefficients round to exactly 1
}

/// sincos() beyond |x| = pi/4: x is reduced by the nearest multiple k of pi/2 in three parts
/// (Cody-Waite: the first two have 33 significant bits, so k times either is exact for
/// |k| < 2^20) and the quadrant k mod 4 swaps and negates the pair. Inlined: the solver's large
/// turns wait on a Gauss-Newton step in its chain, and the call kept the processor from
/// overlapping them with the rest (out of line: 4 % of BM_PipelineFrameNoFilter's time, 2 % of
/// its instructions; inlined, the frame took 2 % less; docs/joint-angles.md "Cost of a solve").
[[gnu::always_inline]] inline CosSin sincos_large(double x) {
  if (!(std::fabs(x) <= kSinCosMaxArg)) {
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    return {nan, nan};
  }
  constexpr double k2OverPi = 0.63661977236758134308;
  constexpr double kRound = 0x1.8p52;  // adding it rounds a double below 2^51 to an integer
  constexpr double kPiOver2Hi = 0x1.921fb544p0;
  constexpr double kPiOver2Mid = 0x1.0b4611a6p-34;
  constexpr double kPiOver2Lo = 0x1.3198a2e037073p-69;
  const double k = (x * k2OverPi + kRound) - kRound;
  const double r = ((x - k * kPiOver2Hi) - k * kPiOver2Mid) - k * kPiOver2Lo;
  const CosSin p = sincos_reduced(r);
  switch (static_cast<std::int64_t>(k) & 3) {
    case 0:
      return p;
    case 1:
      return {-p.s, p.c};
    case 2:
      return {-p.c, -p.s};
    default:
      return {p.s, -p.c};
  }
}

/// cos(x) and sin(x) for |x| <= kSinCosMaxArg (NaN for both beyond, and for NaN or infinity).
[[gnu::always_inline]] inline CosSin sincos(double x) {
  if (std::fabs(x) <= std::numbers::pi / 4.0) return sincos_reduced(x);
  return sincos_large(x);
}

/// Largest |angle(turn_sincos(x)) - x| (rad) for |x| < kTurnTaylorMax, at its end; the pair's norm
/// is within kTurnNormMaxError of 1 there (1e-15 both beyond, as sincos()).
inline constexpr double kTurnTaylorMax = 0.3;
inline constexpr double kTurnAngleMaxError = 2.6e-7;
inline constexpr double kTurnNormMaxError = 1e-6;

/// cos(x) and sin(x) as the solver turns a half-angle pair by half a Gauss-Newton step (or a
/// heading offset) and then renormalises it: for |x| < 0.3 the Taylor series to x^4 and x^5
/// (the angle of the pair within 2.6e-7 rad of x at |x| = 0.3, 1.2e-10 at 0.1, 9.3e-13 at 0.05),
/// else sincos(x). Why not sincos() throughout: these are the turns the solver has always made,
/// and the heading offsets integrate the solved orientations from frame to frame where
/// the joints cannot observe the heading: the exact turn, though closer by up to 2.6e-7 rad a
/// step, moved the joint angles by up to 0.04 deg over 30 s of the benchmark's motion, beyond the
/// 0.01 deg they are to keep (docs/joint-angles.md). Only the libm fallback is replaced. Beyond
/// the series, sincos() inlines its polynomial up to |x| = pi/4 and calls sincos_large() only past
/// it (sincos_large() reduces such an x by k = 0 to itself: the same pair); with the fused
/// orientations of BM_PipelineFrameNoFilter that left 2 of its 15 calls a solve.
[[gnu::always_inline]] inline CosSin turn_sincos(double x) {
  if (std::fabs(x) < kTurnTaylorMax) {
    const double x2 = x * x;
    return {1.0 - x2 * (0.5 - x2 * (1.0 / 24.0)),
            x * (1.0 - x2 * ((1.0 / 6.0) - x2 * (1.0 / 120.0)))};
  }
  return sincos(x);
}

}  // namespace gk::skeleton::fast_trig
