// The fixed-exponent powers of shape/fixed_power.hpp against long-double powl (an independent
// implementation, 64-bit mantissa): within 2 ulp of the double nearest the exact power, at a
// million random points per exponent and at the interval ends; outside their ranges they
// agree with std::pow exactly.
#include "shape/fixed_power.hpp"

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

namespace bedsim::dem {
namespace {

// Relative error in units of the double epsilon 2^-52 (2.2e-16): one ulp of a double is 0.5
// to 1 of these.
double ulps(double value, long double exact) {
  return static_cast<double>(std::fabs((static_cast<long double>(value) - exact) / exact) /
                             static_cast<long double>(DBL_EPSILON));
}

// Scenario: (1 + q)^(1/n) and (1 + q)^(-1/n) for q uniform in [0, 1], and x^(1/n) for x
// log-uniform over [1e-300, 1] (every binary exponent) and uniform in [0, 1], for the
// blockiness of the paper's cylinders (20, and 19 for the support's 1/(s-1)) and others.
TEST(FixedPower, WithinTwoUlpOfTheExactPower) {
  std::mt19937_64 rng(20);
  std::uniform_real_distribution<double> unit(0.0, 1.0), decades(-300.0, 0.0);
  for (const int n : {2, 3, 8, 19, 20, 40, 100}) {
    const FixedRoots* r = FixedRoots::of(n);
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(r->n(), n);
    const long double e = 1.0L / n;
    double worst_root = 0.0, worst_inverse = 0.0, worst_nth = 0.0;
    for (int i = 0; i < 200000; ++i) {
      const double q = unit(rng);
      worst_root = std::max(worst_root, ulps(r->root(q), powl(1.0L + q, e)));
      worst_inverse = std::max(worst_inverse, ulps(r->inverse_root(q), powl(1.0L + q, -e)));
      const double x = i % 2 == 0 ? std::pow(10.0, decades(rng)) : unit(rng);
      if (x > 0.0) worst_nth = std::max(worst_nth, ulps(r->nth_root(x), powl(x, e)));
    }
    for (const double q : {0.0, 1e-300, 1e-4, 0.5 / 32, 1.0 / 32, 0.5, 1.0 - 1e-16, 1.0}) {
      worst_root = std::max(worst_root, ulps(r->root(q), powl(1.0L + q, e)));
      worst_inverse = std::max(worst_inverse, ulps(r->inverse_root(q), powl(1.0L + q, -e)));
      if (q > 0.0) worst_nth = std::max(worst_nth, ulps(r->nth_root(q), powl(q, e)));
    }
    std::printf("n = %3d: worst %.2f / %.2f / %.2f eps\n", n, worst_root, worst_inverse, worst_nth);
    EXPECT_LE(worst_root, 2.0) << "n = " << n;
    EXPECT_LE(worst_inverse, 2.0) << "n = " << n;
    EXPECT_LE(worst_nth, 2.0) << "n = " << n;
    EXPECT_EQ(r->root(0.0), 1.0);
    EXPECT_EQ(r->nth_root(0.0), 0.0);
    EXPECT_EQ(r->nth_root(1.0), 1.0) << "n = " << n;
  }
}

// Scenario: x^(1/n) splits x's binary exponent k into a n + b (0 <= b < n) without an integer
// division; at every normal exponent k = -1022..0, for every tabulated n, the powers of two
// 2^k and their neighbours 2^k (1 + 2^-52) and 2^k (2 - 2^-52) are within 2 ulp of powl.
TEST(FixedPower, EveryBinaryExponentOfEveryBlockiness) {
  for (int n = 2; n <= FixedRoots::kMaxN; ++n) {
    const FixedRoots* r = FixedRoots::of(n);
    ASSERT_NE(r, nullptr);
    const long double e = 1.0L / n;
    double worst = 0.0;
    for (int k = -1022; k <= 0; ++k) {
      for (const double m : {1.0, 1.0 + 0x1.0p-52, 2.0 - 0x1.0p-52}) {
        const double x = std::ldexp(m, k);
        if (x > 1.0) continue;
        worst = std::max(worst, ulps(r->nth_root(x), powl(x, e)));
      }
    }
    EXPECT_LE(worst, 2.0) << "n = " << n;
  }
}

// Scenario: beyond the tabulated ranges (q < 0, q > 1, x > 1, subnormal x, NaN) the result is
// std::pow's, bit for bit; blockiness outside 2..100 has no table.
TEST(FixedPower, OutsideItsRangesItIsStdPow) {
  const FixedRoots* r = FixedRoots::of(20);
  ASSERT_NE(r, nullptr);
  for (const double q : {-0.5, 1.5, 7.0}) {
    EXPECT_EQ(r->root(q), std::pow(1.0 + q, 1.0 / 20));
    EXPECT_EQ(r->inverse_root(q), std::pow(1.0 + q, -1.0 / 20));
  }
  for (const double x : {2.0, 1e-310, 4.9e-324}) EXPECT_EQ(r->nth_root(x), std::pow(x, 1.0 / 20));
  EXPECT_TRUE(std::isnan(r->root(NAN)));
  EXPECT_TRUE(std::isnan(r->nth_root(NAN)));
  EXPECT_EQ(FixedRoots::of(1), nullptr);
  EXPECT_EQ(FixedRoots::of(101), nullptr);
}

}  // namespace
}  // namespace bedsim::dem
