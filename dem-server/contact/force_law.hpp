// Linear spring-dashpot contact law with Coulomb friction (MODEL.md section 2), the law of the
// paper and of LIGGGHTS' hooke/stiffness model.
//
//   normal, on B:      F_n = (k_n delta - c_n v_rel.n) n,    c_n = 2 zeta sqrt(m_eff k_n)
//   tangential, on B:  F_t = -k_t xi - c_t v_t,               c_t = 2 zeta sqrt(m_eff k_t)
//   |F_t| <= mu |F_n|: when exceeded F_t is scaled onto the cone and the spring xi truncated
//   so that k_t xi = -(F_t + c_t v_t) (Luding, Granular Matter 10 (2008) 235, section 2.2).
//   zeta = -ln e / sqrt(pi^2 + ln^2 e) makes the normal coefficient of restitution e exact for
//   the linear oscillator (contact ending at zero overlap).
// The tangential spring xi is carried from step to step and rotated into the current tangent
// plane (its length kept) before the tangential displacement v_t dt is added.
// v_rel is the velocity of B's material point relative to A's at the contact point; n points
// from A into B; delta > 0 is the overlap.
#pragma once

#include <cmath>

#include "engine/math.hpp"

namespace bedsim::dem {

/// Parameters of one contact pairing (particle-particle or particle-wall).
struct ContactLaw {
  double k_n = 0.0;          // normal stiffness, N/m
  double k_t = 0.0;          // tangential stiffness, N/m
  double restitution = 1.0;  // normal coefficient of restitution e, -
  double friction = 0.0;     // Coulomb friction coefficient mu, -
  double zeta = 0.0;         // damping ratio derived from e, -

  /// Fills zeta from the restitution (e in (0, 1]).
  void derive() {
    const double ln_e = std::log(restitution);
    zeta = restitution >= 1.0 ? 0.0 : -ln_e / std::sqrt(M_PI * M_PI + ln_e * ln_e);
  }
};

/// The dashpots of a pairing: c_n = 2 zeta sqrt(m_eff k_n), c_t = 2 zeta sqrt(m_eff k_t), N s/m.
/// They depend on the law and the two masses only: the engine keeps them per pair of types.
struct Dashpot {
  double c_n = 0.0, c_t = 0.0;
};
inline Dashpot dashpot(const ContactLaw& law, double m_eff) {
  const double damping = 2.0 * law.zeta * std::sqrt(m_eff);
  return Dashpot{damping * std::sqrt(law.k_n), damping * std::sqrt(law.k_t)};
}

/// Contact force on B. [in] law, d: the pairing's dashpots (dashpot(law, m_eff)), n (unit,
/// A -> B), delta (m, > 0), v_rel (m/s), dt (s); [in,out] xi: tangential spring (m).
/// [out] normal_force: |F_n| clamped at zero (N), for friction and conduction.
/// Returns the total force on B (N); A receives its opposite. Always inlined: out of line,
/// GCC passed its arguments through memory (spheres 1.05x, docs/performance.md).
__attribute__((always_inline)) inline Vec3 spring_dashpot(const ContactLaw& law, const Dashpot& d,
                                                          const Vec3& n, double delta,
                                                          const Vec3& v_rel, double dt, Vec3& xi,
                                                          double& normal_force) {
  const double c_n = d.c_n, c_t = d.c_t;
  const double v_n = v_rel.dot(n);
  const double f_n = law.k_n * delta - c_n * v_n;
  normal_force = f_n > 0.0 ? f_n : 0.0;

  const Vec3 v_t = v_rel - v_n * n;
  // Rotate the stored spring into the current tangent plane, keeping its length.
  const double xi_len2 = xi.squaredNorm();
  if (xi_len2 > 0.0) {
    xi -= xi.dot(n) * n;
    const double new_len2 = xi.squaredNorm();
    if (new_len2 > 0.0) xi *= std::sqrt(xi_len2 / new_len2);
  }
  xi += dt * v_t;
  Vec3 f_t = -law.k_t * xi - c_t * v_t;
  const double f_t_max = law.friction * normal_force;
  const double f_t_len2 = f_t.squaredNorm();
  if (f_t_len2 > f_t_max * f_t_max) {
    if (f_t_len2 > 0.0) {
      f_t *= f_t_max / std::sqrt(f_t_len2);
    }
    xi = law.k_t > 0.0 ? Vec3(-(f_t + c_t * v_t) / law.k_t) : Vec3::Zero();
  }
  return f_n * n + f_t;
}

/// The same with m_eff (kg: m_A m_B/(m_A+m_B), or m_A for a wall): bit for bit the same force.
inline Vec3 spring_dashpot(const ContactLaw& law, double m_eff, const Vec3& n, double delta,
                           const Vec3& v_rel, double dt, Vec3& xi, double& normal_force) {
  return spring_dashpot(law, dashpot(law, m_eff), n, delta, v_rel, dt, xi, normal_force);
}

}  // namespace bedsim::dem
