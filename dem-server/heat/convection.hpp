// Fluid-particle convection (MODEL.md section 3, Eq. 23-26): Q_fp = h A (T_f - T_p),
// h = Nu k_f / d_p, A the particle's true surface area, Pr = mu c_p,f / k_f.
// Re is the particle Reynolds number of the drag, Re_p = rho d_p eps |u - v| / mu (superficial
// slip), for every correlation (docs/heat.md says why and what the interstitial one changes).
//
// Correlations (HeatSettings / case key heat.nusselt):
//  - NonSpherical (default; Richter & Nikrityuk, Int. J. Heat Mass Transfer 55 (2012) 1343, in
//    the form the paper uses, our reading of its text):
//      Nu = 1.76 + 0.55 phi Pr^(1/3) Re^(1/2) / phi_perp^0.075
//                + 0.014 Pr^(1/3) Re^(2/3) (phi / phi_perp)^7.2
//    For a sphere it gives 6.9 at Re = 100, Pr = 0.7 (Ranz-Marshall: 7.3). The reading with
//    (phi_perp / phi)^7.2 is rejected: along the axis of our cylinder phi_perp > 1 and it gives
//    Nu in the thousands.
//  - RanzMarshall (Chem. Eng. Prog. 48 (1952) 141): Nu = 2 + 0.6 Re^(1/2) Pr^(1/3).
//  - Gunn (Int. J. Heat Mass Transfer 21 (1978) 467), for beds with voidage eps:
//      Nu = (7 - 10 eps + 5 eps^2)(1 + 0.7 Re^0.2 Pr^(1/3)) + (1.33 - 2.4 eps + 1.2 eps^2)
//           Re^0.7 Pr^(1/3)
#pragma once

#include <cmath>

namespace bedsim::dem {

enum class NusseltCorrelation : unsigned char { NonSpherical, RanzMarshall, Gunn };

/// Nusselt number. [in] Re (>= 0), Pr (> 0), phi, phi_perp (-), eps (voidage, Gunn only).
inline double nusselt(NusseltCorrelation c, double Re, double Pr, double phi, double phi_perp,
                      double eps) {
  const double pr3 = std::cbrt(Pr);
  switch (c) {
    case NusseltCorrelation::NonSpherical:
      return 1.76 + 0.55 * phi * pr3 * std::sqrt(Re) / std::pow(phi_perp, 0.075) +
             0.014 * pr3 * std::pow(Re, 2.0 / 3.0) * std::pow(phi / phi_perp, 7.2);
    case NusseltCorrelation::RanzMarshall:
      return 2.0 + 0.6 * std::sqrt(Re) * pr3;
    case NusseltCorrelation::Gunn:
      return (7.0 - 10.0 * eps + 5.0 * eps * eps) * (1.0 + 0.7 * std::pow(Re, 0.2) * pr3) +
             (1.33 - 2.4 * eps + 1.2 * eps * eps) * std::pow(Re, 0.7) * pr3;
  }
  return 0.0;
}

}  // namespace bedsim::dem
