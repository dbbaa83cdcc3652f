// Powers with a fixed exponent 1/n or -1/n (n an integer blockiness, 2 to 100), the only
// transcendental calls of the contact solver's inner loop (docs/contact.md, "Powers"):
//   (1 + q)^(+-1/n) for q in [0, 1]   the gauge's root and the support map's scale,
//   x^(1/n) for x in [0, 1]           the support map's cross ratio (n = s - 1).
// std::pow was 13-15 % of the settled fixed bed's DEM step (docs/performance.md); these take a
// table lookup and one short polynomial.
//
// Method (our own; the reduction is the textbook one, e.g. Muller, "Elementary Functions",
// 3rd ed., 2016, ch. 6 and 11). [0, 1] is cut into 32 intervals of width 1/32 with centres c_j;
// there (1 + q)^e = (1 + c_j)^e (1 + z)^e with z = (q - c_j) / (1 + c_j), |z| <= 1/65, and
// (1 + z)^e is its binomial series to z^8 (truncation below 1e-17 relative for |e| <= 1/2).
// (1 + c_j)^e is tabulated once from long-double powl, so the relative error stays below
// 2^-52 (1 DBL_EPSILON, 2 for x^(1/n), which also multiplies by a tabulated 2^(b/n)); std::pow
// is within 1 ulp. tests/dem/fixed_power_test.cpp checks 2 DBL_EPSILON against powl.
// Inputs outside the ranges (or NaN) go to std::pow.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace bedsim::dem {

/// (1 + q)^e for q in [0, 1] and a fixed e; std::pow outside.
class UnitPower {
 public:
  UnitPower() = default;
  explicit UnitPower(double e);

  double operator()(double q) const {
    if (!(q > 0.0 && q <= 1.0)) return q == 0.0 ? 1.0 : std::pow(1.0 + q, e_);
    const int j = q < 1.0 ? static_cast<int>(q * kIntervals) : kIntervals - 1;
    const Node& node = nodes_[j];
    const double z = (q - node.centre) * node.inverse;
    const double z2 = z * z, z4 = z2 * z2;
    const double* k = series_;  // k[0] = e, ..., k[7] = binom(e, 8)
    const double p = (k[0] + k[1] * z) + z2 * (k[2] + k[3] * z) +
                     z4 * ((k[4] + k[5] * z) + z2 * (k[6] + k[7] * z));
    return node.value + node.value * (z * p);
  }

  static constexpr int kIntervals = 32;

 private:
  struct Node {
    double centre = 0.0;   // c_j
    double inverse = 1.0;  // 1 / (1 + c_j)
    double value = 1.0;    // (1 + c_j)^e
  };
  double e_ = 1.0;
  double series_[8] = {};  // binom(e, k), k = 1..8
  Node nodes_[kIntervals] = {};
};

/// The exponents of one integer blockiness n: (1 + q)^(1/n), (1 + q)^(-1/n) and x^(1/n).
class FixedRoots {
 public:
  /// The tables of n, shared and built once for every n (thread-safe, about 0.3 MB); nullptr
  /// unless 2 <= n <= kMaxN.
  static const FixedRoots* of(int n);

  int n() const { return n_; }
  /// (1 + q)^(1/n), q in [0, 1].
  double root(double q) const { return up_(q); }
  /// (1 + q)^(-1/n), q in [0, 1].
  double inverse_root(double q) const { return down_(q); }
  /// x^(1/n), x in [0, 1]: x = m 2^k with m in [1, 2), k = a n + b (0 <= b < n), so that
  /// x^(1/n) = 2^a 2^(b/n) (1 + (m - 1))^(1/n). 0 gives 0.
  double nth_root(double x) const {
    if (!(x > 0.0 && x <= 1.0)) return x == 0.0 ? 0.0 : std::pow(x, 1.0 / n_);
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    const int biased = static_cast<int>(bits >> 52);
    if (biased == 0) return std::pow(x, 1.0 / n_);  // subnormal
    const int k = biased - 1023;                    // <= 0
    const std::uint64_t mantissa =
        (bits & ((std::uint64_t{1} << 52) - 1)) | (std::uint64_t{1023} << 52);
    double m;
    std::memcpy(&m, &mantissa, sizeof m);
    // a = floor(k / n), b = k - a n in [0, n): the quotient from the reciprocal (within 1 of
    // the true one for |k| <= 1074) and corrected, so exact, without an integer division
    // (measured only together with another change: docs/performance.md, 1.02x).
    int a = static_cast<int>(static_cast<double>(k) * inv_n_);
    int b = k - a * n_;
    if (b < 0) {
      b += n_;
      a -= 1;
    } else if (b >= n_) {
      b -= n_;
      a += 1;
    }
    const std::uint64_t scale_bits = static_cast<std::uint64_t>(a + 1023) << 52;
    double scale;
    std::memcpy(&scale, &scale_bits, sizeof scale);
    return scale * (fraction_[b] * up_(m - 1.0));
  }

  static constexpr int kMaxN = 100;

  FixedRoots() = default;
  explicit FixedRoots(int n);

 private:
  int n_ = 0;
  double inv_n_ = 0.0;  // 1 / n
  UnitPower up_, down_;
  double fraction_[kMaxN] = {};  // 2^(b/n), b = 0..n-1
};

}  // namespace bedsim::dem
