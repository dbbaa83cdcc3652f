// Fluid forces on a particle (MODEL.md section 5, Eq. 12-18).
//
//   F_d = 1/2 rho eps^(1 - gamma) C_d A_ref |u - v| (u - v)            = beta (u - v)
//   gamma = 3.7 - 0.65 exp(-(1.5 - log10 Re_p)^2 / 2)     (Di Felice, Int. J. Multiphase Flow
//                                                            20 (1994) 153)
//   Re_p = rho d_p eps |u - v| / mu                        (u interstitial: eps |u - v| is the
//                                                            superficial slip velocity)
//   C_d = 8/(Re_p sqrt(phi_perp)) + 16/(Re_p sqrt(phi)) + 3/(sqrt(Re_p) phi^(3/4))
//         + 0.42 10^(0.4 (-log10 phi)^0.2) / phi_perp      (Holzer & Sommerfeld, Powder
//                                                            Technol. 184 (2008) 361)
//   F_b = -V_p rho g                                       (buoyancy)
// A_ref is the projected area normal to u - v (the paper; orientation then enters twice, via
// A_perp and via phi_perp in C_d) or the equal-volume sphere's cross-section pi d_p^2 / 4
// (Holzer & Sommerfeld's own definition). docs/drag.md derives the "model B" consistency:
// the gas momentum equation carries -grad p, and the particle feels F_d + F_b.
#pragma once

#include <cmath>

namespace bedsim::dem {

enum class DragReferenceArea : unsigned char { Projected, EquivalentSphere };

/// Di Felice exponent gamma(Re_p); Re_p -> 0 gives 3.7.
inline double di_felice_gamma(double Re_p) {
  if (!(Re_p > 1e-300)) return 3.7;
  const double s = 1.5 - std::log10(Re_p);
  return 3.7 - 0.65 * std::exp(-0.5 * s * s);
}

/// The Newton-regime term 0.42 10^(0.4 (-log10 phi)^0.2) of Holzer & Sommerfeld (phi <= 1;
/// a sphericity a rounding error above 1 counts as 1).
inline double holzer_sommerfeld_newton(double phi) {
  const double minus_log = phi < 1.0 ? -std::log10(phi) : 0.0;
  return 0.42 * std::pow(10.0, 0.4 * std::pow(minus_log, 0.2));
}

/// Holzer-Sommerfeld drag coefficient C_d(Re_p, phi, phi_perp), -. Re_p > 0.
inline double holzer_sommerfeld_cd(double Re_p, double phi, double phi_perp) {
  return 8.0 / (Re_p * std::sqrt(phi_perp)) + 16.0 / (Re_p * std::sqrt(phi)) +
         3.0 / (std::sqrt(Re_p) * std::pow(phi, 0.75)) + holzer_sommerfeld_newton(phi) / phi_perp;
}

/// The factors of Holzer & Sommerfeld's C_d that depend on the sphericity phi alone, taken once
/// per particle type rather than for every particle at every step (a logarithm and three
/// powers of a constant; docs/performance.md, "The drag's shape factors taken once").
struct DragShape {
  double sqrt_phi = 1.0;  ///< sqrt(phi)
  double phi_3_4 = 1.0;   ///< phi^(3/4)
  double newton = 0.42;   ///< holzer_sommerfeld_newton(phi)
  DragShape() = default;
  explicit DragShape(double phi)
      : sqrt_phi(std::sqrt(phi)), phi_3_4(std::pow(phi, 0.75)),
        newton(holzer_sommerfeld_newton(phi)) {}
};

/// The drag coefficient beta (N s/m) with F_d = beta (u - v). [in] rho (kg/m^3), mu (Pa s),
/// eps (voidage), slip = |u - v| (m/s), d_p (m), the shape's factors, phi_perp (-), A_ref
/// (m^2). Written as C_d |u - v| so that slip -> 0 is finite (Stokes-like limit).
inline double drag_beta(double rho, double mu, double eps, double slip, double d_p,
                        const DragShape& shape, double phi_perp, double A_ref) {
  const double nu_scale = mu / (rho * d_p * eps);  // |u - v| / Re_p, m/s
  const double Re_p = slip / nu_scale;
  // C_d |u - v| term by term (Holzer & Sommerfeld with Re_p = slip / nu_scale).
  const double cd_slip = (8.0 / std::sqrt(phi_perp) + 16.0 / shape.sqrt_phi) * nu_scale +
                         3.0 / shape.phi_3_4 * std::sqrt(slip * nu_scale) +
                         shape.newton / phi_perp * slip;
  const double gamma = di_felice_gamma(Re_p);
  return 0.5 * rho * std::pow(eps, 1.0 - gamma) * cd_slip * A_ref;
}

/// The same for sphericity phi (-).
inline double drag_beta(double rho, double mu, double eps, double slip, double d_p, double phi,
                        double phi_perp, double A_ref) {
  return drag_beta(rho, mu, eps, slip, d_p, DragShape(phi), phi_perp, A_ref);
}

}  // namespace bedsim::dem
