#include "contact/minimax_fallback.hpp"

#include <cmath>

namespace bedsim::dem {

void minimise_max_potential(const PairPotential& P, const Vec3& center, double radius,
                            double tolerance, int max_iterations, MinimaxResult& out) {
  constexpr double n = 3.0;  // dimension
  Vec3 x = center;
  Mat3 E = (radius * radius) * Mat3::Identity();  // ellipsoid {y : (y-x)^T E^-1 (y-x) <= 1}
  double best = INFINITY, lower = -INFINITY;
  Vec3 best_x = x;
  int it = 0;
  for (; it < max_iterations; ++it) {
    Vec3 ga, gb;
    const double fa = P.a.value(x, ga);
    const double fb = P.b.value(P.to_b(x), gb);
    const bool a_active = fa >= fb;
    const double f = a_active ? fa : fb;
    const Vec3 g = a_active ? ga : Vec3(P.rot * gb);
    if (f < best) {
      best = f;
      best_x = x;
    }
    const Vec3 Eg = E * g;
    const double gEg = g.dot(Eg);
    if (!(gEg > 0.0)) {  // zero subgradient: x is a minimiser (a particle's centre)
      lower = f;
      break;
    }
    const double sq = std::sqrt(gEg);
    if (f - sq > lower) lower = f - sq;
    if (best - lower <= tolerance) break;
    // Deep cut g . (y - x) <= -alpha sqrt(g^T E g), alpha = (f - best) / sqrt(g^T E g) < 1.
    const double alpha = (f - best) / sq;
    const double tau = (1.0 + n * alpha) / (n + 1.0);
    const double sigma = 2.0 * (1.0 + n * alpha) / ((n + 1.0) * (1.0 + alpha));
    const double delta = n * n * (1.0 - alpha * alpha) / (n * n - 1.0);
    x -= (tau / sq) * Eg;
    E = delta * (E - (sigma / gEg) * (Eg * Eg.transpose()));
    // Keep E exactly symmetric against round-off.
    E = 0.5 * (E + E.transpose()).eval();
  }
  out.x = best_x;
  out.upper = best;
  out.lower = lower;
  out.iterations = it;
  out.bracketed = best - lower <= tolerance;
}

}  // namespace bedsim::dem
