// Contact conduction between particles and with walls (MODEL.md section 3, Eq. 19-22).
//
//   Q_pp,ij = 4 k_i k_j / (k_i + k_j) * R_c,ij * (T_j - T_i)          (heat into i, Eq. 19)
//
// The contact radius R_c comes from one of three models (HeatSettings::contact_radius):
//  - HertzEquivalentSphere (the paper, Eq. 20-22): Hertz theory on the equal-volume spheres
//    r_i, r_j under the DEM normal force F_n with the REAL moduli:
//      R_c = (3/4 * r* * (C_i + C_j) * F_n)^(1/3),  r* = r_i r_j / (r_i + r_j),
//      C = (1 - v^2) / E.  A wall is a particle of infinite radius: r* = r_i.
//  - GeometricOverlap: the radius of the circle where the equal-volume spheres, moved to the
//    DEM overlap delta, intersect (LIGGGHTS' heat/gran/conduction does this; the paper notes
//    it overestimates conduction with soft springs). Wall: sqrt(2 r_i delta - delta^2).
//  - ZhouYuZulli: the Hertz radius at the simulated overlap, sqrt(r* delta), scaled by
//    (E*_sim / E*_real)^(1/5) (Zhou, Yu, Zulli, AIChE J. 56 (2010) 1230), where E*_sim is the
//    modulus that gives the DEM force at the DEM overlap under Hertz:
//      F_n = 4/3 E*_sim sqrt(r*) delta^(3/2).
// Room for a shape-resolved model: the contact point, normal and overlap of the actual
// super-ellipsoid contact are passed along (ContactGeometryInput) though no model reads the
// curvature yet.
#pragma once

#include <cmath>

#include "engine/scene.hpp"

namespace bedsim::dem {

/// Harmonic conductance factor 4 k_i k_j / (k_i + k_j), W/(m K).
inline double conduction_factor(double k_i, double k_j) {
  return 4.0 * k_i * k_j / (k_i + k_j);
}

/// Contact radius R_c, m. [in] model; r_i, r_j: equal-volume radii (m; r_j <= 0 means a wall
/// of infinite radius); compliance_sum: (1 - v_i^2)/E_i + (1 - v_j^2)/E_j (1/Pa); F_n: DEM
/// normal force (N, >= 0); delta: DEM overlap (m, >= 0).
inline double contact_radius(ContactRadiusModel model, double r_i, double r_j,
                             double compliance_sum, double F_n, double delta) {
  const bool wall = r_j <= 0.0;
  const double r_star = wall ? r_i : r_i * r_j / (r_i + r_j);
  switch (model) {
    case ContactRadiusModel::HertzEquivalentSphere:
      return F_n > 0.0 ? std::cbrt(0.75 * r_star * compliance_sum * F_n) : 0.0;
    case ContactRadiusModel::GeometricOverlap: {
      if (delta <= 0.0) return 0.0;
      if (wall) return std::sqrt(std::max(2.0 * r_i * delta - delta * delta, 0.0));
      // Intersection circle of spheres r_i, r_j with centre distance d = r_i + r_j - delta.
      const double d = r_i + r_j - delta;
      const double x = (d * d + r_i * r_i - r_j * r_j) / (2.0 * d);
      return std::sqrt(std::max(r_i * r_i - x * x, 0.0));
    }
    case ContactRadiusModel::ZhouYuZulli: {
      if (delta <= 0.0 || F_n <= 0.0) return 0.0;
      const double a_sim = std::sqrt(r_star * delta);
      const double E_sim = 0.75 * F_n / (std::sqrt(r_star) * delta * std::sqrt(delta));
      const double E_real = 1.0 / compliance_sum;
      return a_sim * std::pow(E_sim / E_real, 0.2);
    }
  }
  return 0.0;
}

}  // namespace bedsim::dem
