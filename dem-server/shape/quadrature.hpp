// One-dimensional quadrature for the once-per-shape integrals (surface area, slab volumes).
// Not a hot path.
#pragma once

#include <cmath>

namespace bedsim::dem {

/// Double-exponential (tanh-sinh) quadrature of f over [lo, hi] (Takahasi & Mori 1974;
/// Bailey, Jeyabalan & Li, Exp. Math. 14 (2005) 317-329). Nodes cluster doubly exponentially
/// at both ends, so integrands with algebraic end-point singularities in a derivative, such as
/// the (1 - w^s1)^(2/s1) profile of a blocky super-ellipsoid or a boundary layer of width
/// 1/s1 at an edge, converge as fast as smooth ones. f must be finite at the end points.
/// The step h is halved until two successive levels agree to rel_tol (at least 4 levels, at
/// most max_level).
/// [in] f: callable double(double); [in] lo, hi: interval; [in] rel_tol: relative tolerance.
/// Returns the integral.
template <class F>
double tanh_sinh(F&& f, double lo, double hi, double rel_tol = 1e-13, int max_level = 9) {
  constexpr double kHalfPi = 1.57079632679489661923;
  // Beyond |t| = 3.5 the weights fall under 1e-22 of the central one.
  constexpr double kTMax = 3.5;
  const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
  auto pair_term = [&](double t) {
    const double u = kHalfPi * std::sinh(t);
    const double cu = std::cosh(u);
    const double weight = kHalfPi * std::cosh(t) / (cu * cu);
    const double x = half * std::tanh(u);
    return weight * (f(mid + x) + f(mid - x));
  };
  double h = 1.0;
  double sum = kHalfPi * f(mid);
  for (int k = 1; k * h <= kTMax; ++k) sum += pair_term(k * h);
  double estimate = half * h * sum;
  for (int level = 1; level <= max_level; ++level) {
    h *= 0.5;
    for (int k = 1; k * h <= kTMax; k += 2) sum += pair_term(k * h);  // the new odd nodes
    const double next = half * h * sum;
    const bool settled = std::fabs(next - estimate) <= rel_tol * std::fabs(next);
    estimate = next;
    if (level >= 4 && settled) break;
  }
  return estimate;
}

}  // namespace bedsim::dem
