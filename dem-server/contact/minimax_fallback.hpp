// The narrow phase's fallback when Newton fails: minimise the convex function
//     Phi(X) = max(G_A(X), G_B(X))
// by the deep-cut ellipsoid method (Shor 1977; Bland, Goldfarb & Todd, Oper. Res. 29 (1981)
// 1039-1091, Eq. 3.1-3.3). Slow (a few hundred cheap iterations) but it converges for every
// convex pair from any start and brackets the minimum: min Phi < 0 exactly when the particles
// overlap (a point inside both), > 0 exactly when they are apart. Internal to the contact room.
#pragma once

#include "contact/pair_potential.hpp"

namespace bedsim::dem {

struct MinimaxResult {
  Vec3 x = Vec3::Zero();  ///< best point found, A's body frame, m
  double upper = 0.0;     ///< Phi(x) >= min Phi, m
  double lower = 0.0;     ///< certified lower bound on min Phi, m
  int iterations = 0;
  bool bracketed = false;  ///< upper - lower <= tolerance
};

/// Minimises max(G_A, G_B) over the ball |X - center| <= radius, which must contain the
/// minimiser (narrow_phase.cpp builds it from the bounding radii).
/// Each iteration evaluates both potentials at the ellipsoid's centre x and cuts with the
/// gradient g of the larger: every point with Phi <= best lies in g . (y - x) <= best - Phi(x).
/// The minimiser stays inside the ellipsoid E, so Phi(x) - sqrt(g^T P g) is a lower bound.
/// Stops when the bracket is narrower than tolerance (m) or after max_iterations.
/// [in] P; [in] center, radius: the initial ball (A's frame, m); [in] tolerance: m;
/// [in] max_iterations; [out] out.
void minimise_max_potential(const PairPotential& P, const Vec3& center, double radius,
                            double tolerance, int max_iterations, MinimaxResult& out);

}  // namespace bedsim::dem
