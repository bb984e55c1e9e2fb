// SPDX-License-Identifier: Apache-2.0
// The solver's polynomial atan2 and sincos (sdk/src/skeleton/fast_trig.hpp) swept over their whole
// documented domains against long-double libm: the documented maximum errors hold everywhere,
// the branch seams and special values (signed zeros, axes, NaN, the end of sincos's domain)
// included.
#include "skeleton/fast_trig.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>

namespace {

namespace ft = gk::skeleton::fast_trig;

// The absolute error of ft::atan2(y, x), both sides on the same branch of the cut at +-pi.
double atan2_error(double y, double x) {
  const long double ref = std::atan2(static_cast<long double>(y), static_cast<long double>(x));
  return static_cast<double>(std::fabs(static_cast<long double>(ft::atan2(y, x)) - ref));
}

TEST(FastTrig, Atan2WithinItsBoundAroundTheWholeCircleAtEveryScale) {
  // 2^16 directions over the full circle, on circles from near the smallest normal to near the
  // largest double (|x| + |y| must stay finite), the points rounded to double.
  constexpr int kSteps = 1 << 16;
  const std::array<long double, 7> radii = {1e-300L, 1e-150L, 1e-8L, 1.0L, 3.7L, 1e150L, 1e300L};
  for (const long double r : radii) {
    double worst = 0.0;
    for (int i = 0; i <= kSteps; ++i) {
      const long double a =
          -std::numbers::pi_v<long double> + 2.0L * std::numbers::pi_v<long double> * i / kSteps;
      const double x = static_cast<double>(r * std::cos(a));
      const double y = static_cast<double>(r * std::sin(a));
      worst = std::max(worst, atan2_error(y, x));
    }
    EXPECT_LE(worst, ft::kAtan2MaxError) << "radius " << static_cast<double>(r);
  }
}

TEST(FastTrig, Atan2WithinItsBoundForRandomPointsOfTheWholeFiniteDomain) {
  // x and y with independent random exponents: ratios from 2^-1000 to 2^1000, every octant.
  std::mt19937_64 rng(26);
  std::uniform_real_distribution<double> mantissa(1.0, 2.0);
  std::uniform_int_distribution<int> exponent(-1000, 1000);
  std::uniform_int_distribution<int> sign(0, 1);
  double worst = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const double x = (sign(rng) ? -1.0 : 1.0) * std::ldexp(mantissa(rng), exponent(rng));
    const double y = (sign(rng) ? -1.0 : 1.0) * std::ldexp(mantissa(rng), exponent(rng));
    worst = std::max(worst, atan2_error(y, x));
  }
  EXPECT_LE(worst, ft::kAtan2MaxError);
}

TEST(FastTrig, Atan2WithinItsBoundAtTheBranchSeams) {
  // The reduction switches at |y| = tan(pi/8) |x| and |x| = tan(pi/8) |y|: a thousand ulps
  // either side of each seam in every octant.
  const double k = std::numbers::sqrt2 - 1.0;
  double worst = 0.0;
  for (const double sx : {1.0, -1.0}) {
    for (const double sy : {1.0, -1.0}) {
      double y = k;
      double x = 1.0;
      for (int i = 0; i < 1000; ++i) {
        y = std::nextafter(y, 0.0);
      }
      for (int i = 0; i < 2000; ++i) {
        worst = std::max(worst, atan2_error(sy * y, sx * x));
        worst = std::max(worst, atan2_error(sy * x, sx * y));  // the other seam, mirrored
        y = std::nextafter(y, 1.0);
      }
    }
  }
  EXPECT_LE(worst, ft::kAtan2MaxError);
}

TEST(FastTrig, Atan2KeepsStdAtan2sSpecialValues) {
  constexpr double kPi = std::numbers::pi;
  EXPECT_EQ(ft::atan2(0.0, 1.0), 0.0);
  EXPECT_EQ(ft::atan2(0.0, 0.0), 0.0);
  EXPECT_TRUE(std::signbit(ft::atan2(-0.0, 0.0)));
  EXPECT_EQ(ft::atan2(0.0, -0.0), kPi);
  EXPECT_EQ(ft::atan2(-0.0, -1.0), -kPi);
  EXPECT_EQ(ft::atan2(0.0, -1.0), kPi);
  EXPECT_NEAR(ft::atan2(1.0, 0.0), kPi / 2.0, 1e-16);
  EXPECT_NEAR(ft::atan2(-1.0, 0.0), -kPi / 2.0, 1e-16);
  EXPECT_NEAR(ft::atan2(1.0, 1.0), kPi / 4.0, 1e-16);
  EXPECT_NEAR(ft::atan2(-1.0, -1.0), -3.0 * kPi / 4.0, 1e-15);
  EXPECT_EQ(ft::atan2(1.0, std::numeric_limits<double>::infinity()), 0.0);
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(std::isnan(ft::atan2(nan, 1.0)));
  EXPECT_TRUE(std::isnan(ft::atan2(1.0, nan)));
  // Subnormals: the ratio is still formed exactly enough.
  EXPECT_LE(atan2_error(4.9e-324, 1e-310), ft::kAtan2MaxError);
  EXPECT_LE(atan2_error(-1e-310, -4.9e-324), ft::kAtan2MaxError);
}

// max(|cos error|, |sin error|) of ft::sincos(x).
double sincos_error(double x) {
  const ft::CosSin p = ft::sincos(x);
  const long double xl = x;
  return static_cast<double>(std::max(std::fabs(static_cast<long double>(p.c) - std::cos(xl)),
                                      std::fabs(static_cast<long double>(p.s) - std::sin(xl))));
}

TEST(FastTrig, SinCosWithinItsBoundOverTheWholeDomain) {
  // Dense over four turns (every quadrant and the reduction's seams at odd multiples of pi/4),
  // then log-spaced magnitudes up to the end of the domain, then random arguments.
  double worst = 0.0;
  constexpr int kSteps = 1 << 17;
  for (int i = 0; i <= kSteps; ++i) {
    const double x = -4.0 * std::numbers::pi + 8.0 * std::numbers::pi * i / kSteps;
    worst = std::max(worst, sincos_error(x));
  }
  for (int i = 0; i <= 50000; ++i) {
    const double m = std::pow(10.0, -300.0 + 306.0 * i / 50000.0);  // 1e-300 .. 1e6
    const double x = std::min(m, ft::kSinCosMaxArg);
    worst = std::max({worst, sincos_error(x), sincos_error(-x)});
  }
  std::mt19937_64 rng(26);
  std::uniform_real_distribution<double> any(-ft::kSinCosMaxArg, ft::kSinCosMaxArg);
  for (int i = 0; i < 50000; ++i) worst = std::max(worst, sincos_error(any(rng)));
  // Around each seam |x| = pi/4 (polynomial straight / reduced by k = +-1).
  double x = std::numbers::pi / 4.0;
  for (int i = 0; i < 1000; ++i) x = std::nextafter(x, 0.0);
  for (int i = 0; i < 2000; ++i) {
    worst = std::max({worst, sincos_error(x), sincos_error(-x)});
    x = std::nextafter(x, 1.0);
  }
  EXPECT_LE(worst, ft::kSinCosMaxError);
  EXPECT_EQ(ft::sincos(0.0).c, 1.0);
  EXPECT_EQ(ft::sincos(0.0).s, 0.0);
}

TEST(FastTrig, SinCosOutsideItsDomainIsNaN) {
  const double beyond = std::nextafter(ft::kSinCosMaxArg, 2e6);
  EXPECT_FALSE(std::isnan(ft::sincos(ft::kSinCosMaxArg).c));
  for (const double x : {beyond, -beyond, 1e300, std::numeric_limits<double>::infinity(),
                         std::numeric_limits<double>::quiet_NaN()}) {
    const ft::CosSin p = ft::sincos(x);
    EXPECT_TRUE(std::isnan(p.c) && std::isnan(p.s)) << x;
  }
}

TEST(FastTrig, TurnSinCosWithinItsBoundsOverTheWholeDomain) {
  // The Taylor part, |x| < 0.3: the angle of the pair and its norm; beyond, sincos()'s bound.
  double worst_angle = 0.0;
  double worst_norm = 0.0;
  constexpr int kSteps = 1 << 17;
  for (int i = 0; i <= kSteps; ++i) {
    const double x = std::nextafter(ft::kTurnTaylorMax, 0.0) * (-1.0 + 2.0 * i / kSteps);
    const ft::CosSin p = ft::turn_sincos(x);
    const long double angle =
        std::atan2(static_cast<long double>(p.s), static_cast<long double>(p.c));
    worst_angle = std::max(worst_angle, static_cast<double>(std::fabs(angle - x)));
    worst_norm = std::max(worst_norm, std::fabs(std::hypot(p.c, p.s) - 1.0));
  }
  EXPECT_LE(worst_angle, ft::kTurnAngleMaxError);
  EXPECT_LE(worst_norm, ft::kTurnNormMaxError);
  // Small steps are far better than the bound at the end: 9.3e-13 rad at 0.05.
  const ft::CosSin small = ft::turn_sincos(0.05);
  EXPECT_LE(std::fabs(std::atan2(small.s, small.c) - 0.05), 1e-12);
  double worst = 0.0;
  for (int i = 0; i <= 100000; ++i) {
    const double m = ft::kTurnTaylorMax * std::pow(ft::kSinCosMaxArg / ft::kTurnTaylorMax, i / 1e5);
    for (const double x : {m, -m}) {
      const ft::CosSin p = ft::turn_sincos(x);
      const long double xl = x;
      worst = std::max({worst, static_cast<double>(std::fabs(p.c - std::cos(xl))),
                        static_cast<double>(std::fabs(p.s - std::sin(xl)))});
    }
  }
  EXPECT_LE(worst, ft::kSinCosMaxError);
  EXPECT_TRUE(std::isnan(ft::turn_sincos(2e6).c));
}

}  // namespace
