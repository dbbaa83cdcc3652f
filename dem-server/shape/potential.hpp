// The normalised inside-outside potential of a super-ellipsoid (MODEL.md section 1), the
// function the contact solver iterates on. Plain data and inline code: it is the innermost
// loop of the DEM (two evaluations per Newton iteration per contact).
//
// Body frame, axis z the particle axis. MODEL.md Eq. 1 writes the shape as F(x) = 1 with
//     F(x) = (|x/a|^s2 + |y/b|^s2)^(s1/s2) + |z/c|^s1.
// F grows like |x|^s1 (degree s1 = 20 for the cylinders), so Newton on F itself is badly
// scaled: its gradient spans twenty orders of magnitude between the centre and twice the size.
// We iterate instead on the gauge (Minkowski functional) of the body,
//     h(x) = F(x)^(1/s1),
// which is positively homogeneous of degree 1 (h(t x) = t h(x)) and convex, and on
//     G(x) = R (h(x) - 1),      R = radius of the equal-volume sphere (m).
// For a sphere G is exactly the signed distance to the surface; for any shape |grad G| is of
// order 1 and G is convex, so min_X max(G_A, G_B) is a convex problem whose optimality
// conditions are the midway-point conditions of Podlozhnyuk, Pirker & Kloss (2017, Comp. Part.
// Mech. 4:101-118, Eq. 29-30) with G in place of F (see docs/contact.md).
//
// The gauge is a nested p-norm of the scaled coordinates (u, v, w) = (x/a, y/b, z/c):
//     r = ||(u, v)||_s2,   h = ||(r, |w|)||_s1,
// and its derivatives are written in the normalised ratios r/h, |w|/h, |u|/r, |v|/r (all in
// [0, 1]), so nothing overflows or underflows for any exponent up to the accepted 100.
// Integer exponents take integer powers (binary exponentiation); the only transcendental call
// per evaluation is one root (1 + q)^(1/s1) (and a square root for s2 = 2), from the tables of
// fixed_power.hpp for integer blockiness (std::pow otherwise).
#pragma once

#include <cmath>

#include <Eigen/Dense>

#include "shape/fixed_power.hpp"

namespace bedsim::dem {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// x^n for an integer n >= 0 by binary exponentiation (exact for the small n we use, and
/// ~6x cheaper than std::pow: the prototype measured 30 ns against 180 ns per potential).
inline double ipow(double x, int n) {
  double r = 1.0;
  while (n > 0) {
    if (n & 1) r *= x;
    x *= x;
    n >>= 1;
  }
  return r;
}

/// Intermediate scalars of one gradient evaluation, from which the Hessian is completed
/// without evaluating the potential again (the contact solver needs the Hessian only at the
/// points where it takes a Newton step, not at its trial points).
struct PotentialCache {
  double ih;             ///< 1/h
  double hrr, hww, hrw;  ///< second derivatives of the outer norm (times h)
  double c2;             ///< (s2-1) t_r^(s1-2) (times 1/h)
  double bu, bv;         ///< dr/du, dr/dv
  double tu2, tv2;       ///< (|u|/r)^(s2-2), (|v|/r)^(s2-2)
};

/// The normalised potential G(x) = R (F(x)^(1/s1) - 1) of one super-ellipsoid in its body
/// frame. Plain data; copied freely (the homotopy of the contact solver builds modified ones).
struct SuperellipsoidPotential {
  double a = 1.0, b = 1.0, c = 1.0;              ///< semi-axes, m
  double inv_a = 1.0, inv_b = 1.0, inv_c = 1.0;  ///< reciprocal semi-axes, 1/m
  double s1 = 2.0, s2 = 2.0;                     ///< axial and cross-section blockiness, -
  int n1 = 2, n2 = 2;                 ///< s1, s2 when they are integers (fast path), otherwise 0
  double inv_s1 = 0.5, inv_s2 = 0.5;  ///< 1/s1, 1/s2
  /// The fixed-exponent powers of s1, s1 - 1, s2, s2 - 1 when they are integers in 2..100
  /// (shared tables, fixed_power.hpp), otherwise null (std::pow).
  const FixedRoots *roots1 = nullptr, *roots1m = nullptr, *roots2 = nullptr, *roots2m = nullptr;
  double scale = 1.0;                 ///< R, m: G is the signed distance for a sphere of radius R
  /// Taylor coefficients of (1+q)^(1/s1) and (1+q)^(-1/s1) in q (orders 1-3): for q < 1e-4
  /// (every point not near the rim of a blocky shape) they replace std::pow and a division.
  double root_c[3] = {0.25, -0.03125, 0.0078125}, inv_root_c[3] = {-0.25, 0.078125, -0.0234375};

  /// Builds the potential of the super-ellipsoid with semi-axes a, b, c (m, > 0) and
  /// blockiness s1, s2 (>= 2), scaled by R (m). No validation here: Shape validates.
  static SuperellipsoidPotential make(double a, double b, double c, double s1, double s2, double R);

  /// G(x), m. [in] x: body-frame point, m.
  double value(const Vec3& x) const;
  /// G(x), m; [out] grad: dG/dx (-); [out] cache: for hessian(). [in] x: body frame, m.
  double value(const Vec3& x, Vec3& grad, PotentialCache& cache) const;
  /// G(x), m, and [out] grad: dG/dx (-). [in] x: body-frame point, m.
  double value(const Vec3& x, Vec3& grad) const {
    PotentialCache cache{};
    return value(x, grad, cache);
  }
  /// [out] hess: d2G/dx2 (1/m; symmetric positive semi-definite, G is convex) at the point of
  /// the value() call that filled [in] cache.
  void hessian(const PotentialCache& cache, Mat3& hess) const;
  /// G(x), m, [out] grad (-), [out] hess (1/m). [in] x: body-frame point, m.
  double value(const Vec3& x, Vec3& grad, Mat3& hess) const {
    PotentialCache cache{};
    const double g = value(x, grad, cache);
    hessian(cache, hess);
    return g;
  }

  /// The gauge h(x) = F(x)^(1/s1) (-): 1 on the surface, degree-1 homogeneous.
  double gauge(const Vec3& x) const { return value(x) / scale + 1.0; }

  /// Support map: the surface point (body frame, m) that maximises d . x. [in] d: direction
  /// (body frame, need not be unit; zero gives the centre). Closed form: the maximiser of
  /// g . y over the p-norm ball is y_i = sgn(g_i) (|g_i| / ||g||_q)^(1/(p-1)), 1/p + 1/q = 1
  /// (Hoelder), applied to the nested norm: first the cross-section, then the (r, w) norm.
  Vec3 support(const Vec3& d) const;
  /// Support function h(d) = max over the body of d . x (m for a unit d): the nested dual
  /// norm ||(||(a d_x, b d_y)||_q2, c |d_z|)||_q1. [in] d: direction (body frame).
  double support_value(const Vec3& d) const;

 private:
  static constexpr double kSeriesLimit = 1e-4;
  // t^(s - 2) for t in [0, 1]; pow(0, 0) = 1 as s = 2 requires.
  static double pow_m2(double t, int n, double s) {
    return n > 0 ? ipow(t, n - 2) : std::pow(t, s - 2.0);
  }
  // The cross-section norm r = ||(u, v)||_s2 and (|u|/r)^(s2-2), (|v|/r)^(s2-2).
  double cross_section(double au, double av, double& tu2, double& tv2) const;
  // (1 + q)^(1/s1).
  double root1(double q) const {
    if (n1 == 2) return std::sqrt(1.0 + q);
    return roots1 != nullptr ? roots1->root(q) : std::pow(1.0 + q, inv_s1);
  }
};

inline double SuperellipsoidPotential::cross_section(double au, double av, double& tu2,
                                                     double& tv2) const {
  if (n2 == 2) {
    tu2 = tv2 = 1.0;
    return std::sqrt(au * au + av * av);
  }
  // r = m (1 + (min/m)^s2)^(1/s2) with m = max.
  const double m = au > av ? au : av;
  if (!(m > 0.0)) {
    tu2 = tv2 = 0.0;  // on the axis: the s2 > 2 cross-section Hessian has no limit; use 0
    return 0.0;
  }
  const double ratio = (au > av ? av : au) / m;
  const double rho = pow_m2(ratio, n2, s2);  // ratio^(s2-2)
  const double q = rho * ratio * ratio;      // ratio^s2
  const double root = roots2 != nullptr ? roots2->root(q) : std::pow(1.0 + q, inv_s2);
  // (m/r)^(s2-2) = (1+q)^(-(s2-2)/s2) = root^2 / (1+q)
  const double tm2 = root * root / (1.0 + q);
  tu2 = au > av ? tm2 : rho * tm2;
  tv2 = au > av ? rho * tm2 : tm2;
  return m * root;
}

inline double SuperellipsoidPotential::value(const Vec3& x) const {
  const double u = x[0] * inv_a, v = x[1] * inv_b, aw = std::fabs(x[2] * inv_c);
  double tu2, tv2;
  const double r = cross_section(std::fabs(u), std::fabs(v), tu2, tv2);
  const double m = r > aw ? r : aw;
  if (!(m > 0.0)) return -scale;  // the centre
  const double ratio = (r > aw ? aw : r) / m;
  const double q = pow_m2(ratio, n1, s1) * ratio * ratio;  // ratio^s1
  const double root =
      q < kSeriesLimit ? 1.0 + q * (root_c[0] + q * (root_c[1] + q * root_c[2])) : root1(q);
  return scale * (m * root - 1.0);
}

inline double SuperellipsoidPotential::value(const Vec3& x, Vec3& grad, PotentialCache& k) const {
  const double u = x[0] * inv_a, v = x[1] * inv_b, w = x[2] * inv_c;
  const double aw = std::fabs(w);
  const double r = cross_section(std::fabs(u), std::fabs(v), k.tu2, k.tv2);

  // Gauge h = ||(r, |w|)||_s1 = m (1 + (min/m)^s1)^(1/s1).
  const double m = r > aw ? r : aw;
  if (!(m > 0.0)) {  // the centre: G = -R, no direction
    grad.setZero();
    k = PotentialCache{0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    return -scale;
  }
  const bool r_big = r > aw;
  const double im = 1.0 / m;
  const double ratio = (r_big ? aw : r) * im;
  const double rho = pow_m2(ratio, n1, s1);  // ratio^(s1-2)
  const double q = rho * ratio * ratio;      // ratio^s1
  // root = (1+q)^(1/s1), tmax = 1/root, inv_1q = 1/(1+q): series below kSeriesLimit
  // (truncation < 1e-16 relative), otherwise std::pow and two divisions.
  double root, tmax, inv_1q;
  if (q < kSeriesLimit) {
    root = 1.0 + q * (root_c[0] + q * (root_c[1] + q * root_c[2]));
    tmax = 1.0 + q * (inv_root_c[0] + q * (inv_root_c[1] + q * inv_root_c[2]));
    inv_1q = 1.0 + q * (-1.0 + q * (1.0 - q));
  } else {
    root = root1(q);
    tmax = 1.0 / root;
    inv_1q = 1.0 / (1.0 + q);
  }
  const double h = m * root;

  // Normalised ratios t_r = r/h, t_w = |w|/h and their powers. With t_max = m/h = 1/root:
  // t_max^s1 = 1/(1+q), t_max^(s1-2) = root^2/(1+q), t_min^k = ratio^k t_max^k.
  const double pmax2 = root * root * inv_1q;  // t_max^(s1-2)
  const double pmax1 = pmax2 * tmax;          // t_max^(s1-1)
  const double pmin2 = rho * pmax2;
  const double pmin1 = pmin2 * ratio * tmax;
  const double pmax0 = inv_1q, pmin0 = q * inv_1q;  // t^s1
  const double pr2 = r_big ? pmax2 : pmin2, pr1 = r_big ? pmax1 : pmin1;
  const double pr0 = r_big ? pmax0 : pmin0;
  const double pw2 = r_big ? pmin2 : pmax2, pw1 = r_big ? pmin1 : pmax1;
  const double pw0 = r_big ? pmin0 : pmax0;
  const double sw = w < 0.0 ? -1.0 : 1.0;

  // dh/dr = t_r^(s1-1), dh/dw = sgn(w) t_w^(s1-1); dr/du = sgn(u) (|u|/r)^(s2-1).
  double bu = 0.0, bv = 0.0;
  if (r > 0.0) {
    const double ir = 1.0 / r;
    bu = k.tu2 * u * ir;  // sgn(u) (|u|/r)^(s2-2) (|u|/r)
    bv = k.tv2 * v * ir;
  }
  grad[0] = scale * pr1 * bu * inv_a;
  grad[1] = scale * pr1 * bv * inv_b;
  grad[2] = scale * sw * pw1 * inv_c;

  // Second derivatives of the nested norm (with t_r^s1 + t_w^s1 = 1), kept for hessian():
  //   h_rr = (s1-1)/h t_r^(s1-2) t_w^s1,   h_ww = (s1-1)/h t_w^(s1-2) t_r^s1,
  //   h_rw = -(s1-1)/h t_r^(s1-1) t_w^(s1-1) sgn(w),
  //   h_r r_ij = (s2-1)/h t_r^(s1-2) [ (|u_i|/r)^(s2-2) delta_ij - b_i b_j ].
  const double ih = tmax * im;  // 1/h
  const double c1 = (s1 - 1.0) * ih;
  k.ih = ih;
  k.hrr = c1 * pr2 * pw0;
  k.hww = c1 * pw2 * pr0;
  k.hrw = -c1 * pr1 * pw1 * sw;
  k.c2 = (s2 - 1.0) * ih * pr2;
  k.bu = bu;
  k.bv = bv;
  return scale * (h - 1.0);
}

inline void SuperellipsoidPotential::hessian(const PotentialCache& k, Mat3& H) const {
  // H_ij = h_rr b_i b_j + h_r r_ij (i, j in u, v),  H_iw = h_rw b_i,  H_ww = h_ww, then the
  // chain rule through (u, v, w) = (x/a, y/b, z/c).
  const double huu = k.hrr * k.bu * k.bu + k.c2 * (k.tu2 - k.bu * k.bu);
  const double hvv = k.hrr * k.bv * k.bv + k.c2 * (k.tv2 - k.bv * k.bv);
  const double huv = (k.hrr - k.c2) * k.bu * k.bv;
  const double gs = scale;
  H(0, 0) = gs * huu * inv_a * inv_a;
  H(1, 1) = gs * hvv * inv_b * inv_b;
  H(2, 2) = gs * k.hww * inv_c * inv_c;
  H(0, 1) = H(1, 0) = gs * huv * inv_a * inv_b;
  H(0, 2) = H(2, 0) = gs * k.hrw * k.bu * inv_a * inv_c;
  H(1, 2) = H(2, 1) = gs * k.hrw * k.bv * inv_b * inv_c;
}

inline SuperellipsoidPotential SuperellipsoidPotential::make(double a, double b, double c,
                                                             double s1_, double s2_, double R) {
  SuperellipsoidPotential p;
  p.a = a;
  p.b = b;
  p.c = c;
  p.inv_a = 1.0 / a;
  p.inv_b = 1.0 / b;
  p.inv_c = 1.0 / c;
  p.s1 = s1_;
  p.s2 = s2_;
  // Integer fast path only for exact integers (the blockiness of a case file is an integer
  // like 20; a homotopy stage like 6.5 takes std::pow).
  p.n1 = (s1_ == std::floor(s1_)) ? static_cast<int>(s1_) : 0;
  p.n2 = (s2_ == std::floor(s2_)) ? static_cast<int>(s2_) : 0;
  p.inv_s1 = 1.0 / s1_;
  p.inv_s2 = 1.0 / s2_;
  if (p.n1 > 2) {
    p.roots1 = FixedRoots::of(p.n1);
    p.roots1m = FixedRoots::of(p.n1 - 1);
  }
  if (p.n2 > 2) {
    p.roots2 = FixedRoots::of(p.n2);
    p.roots2m = FixedRoots::of(p.n2 - 1);
  }
  p.scale = R;
  // Binomial series (1+q)^e = 1 + e q + e(e-1)/2 q^2 + e(e-1)(e-2)/6 q^3 + O(q^4).
  for (int sign = 0; sign < 2; ++sign) {
    const double e = sign == 0 ? p.inv_s1 : -p.inv_s1;
    double* coef = sign == 0 ? p.root_c : p.inv_root_c;
    coef[0] = e;
    coef[1] = e * (e - 1.0) / 2.0;
    coef[2] = e * (e - 1.0) * (e - 2.0) / 6.0;
  }
  return p;
}

}  // namespace bedsim::dem
