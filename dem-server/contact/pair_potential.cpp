#include "contact/pair_potential.hpp"

#include <cmath>

namespace bedsim::dem {

double ray_to_surface(const SuperellipsoidPotential& p, const Vec3& x, const Vec3& d, double g0,
                      double s0, double curv, double tol, double* cosine) {
  if (cosine) *cosine = 0.0;
  if (!(g0 < 0.0)) return 0.0;  // on or outside the surface
  if (s0 > 0.0) {
    // Smaller positive root of g0 + s0 t + curv t^2 / 2, in the cancellation-free form.
    const double disc = s0 * s0 - 2.0 * curv * g0;
    double t = -2.0 * g0 / (s0 + std::sqrt(disc > 0.0 ? disc : 0.0));
    double t_prev = 0.0, s_prev = s0;
    for (int it = 0; it < 30; ++it) {
      Vec3 grad;
      const double g = p.value(x + t * d, grad);
      const double s = grad.dot(d);
      if (!(s > 0.0)) break;
      // Newton's next error is ~ g'' dt^2 / (2 s); g'' from the model or the secant of the
      // slopes, whichever is larger (g is convex: both are lower estimates near the root).
      const double secant = (s - s_prev) / (t - t_prev);
      const double g2 = secant > curv ? secant : curv;
      const double dt = g / s;
      t_prev = t;
      s_prev = s;
      t -= dt;
      if (!(t > 0.0)) break;
      if (0.5 * g2 * dt * dt <= tol * s) {
        if (cosine) *cosine = s / grad.norm();
        return t;
      }
    }
  }
  // Bracketing bisection: G(x) < 0 (inside) and G grows at least linearly far out along d
  // (degree-1 homogeneous), so double the reach until it is outside, then bisect.
  double lo = 0.0, hi = p.scale;
  while (p.value(x + hi * d) < 0.0 && hi < 1e6 * p.scale) hi *= 2.0;
  for (int it = 0; it < 200 && hi - lo > tol; ++it) {
    const double mid = 0.5 * (lo + hi);
    (p.value(x + mid * d) < 0.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace bedsim::dem
