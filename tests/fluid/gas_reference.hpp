// Independent reference formulae for the bedsimFoam tests, written from MODEL.md and the
// published correlations (not from the solver's code): the gas properties of section 4, the
// drag law of section 5 and Ergun's equation.
#pragma once

#include <cmath>

namespace bedsim::test {

/// Air as MODEL.md section 4 defines it (Xia et al. polynomials, ideal gas at p0).
struct ReferenceAir {
  double p0 = 101325.0;                     // Pa
  double M = 0.028965;                      // kg/mol
  static constexpr double R = 8.314462618;  // J/(mol K)

  double rho(double T) const { return p0 * M / (R * T); }
  static double mu(double T) {
    return 7.21e-7 + 6.42e-8 * T - 3.65e-11 * T * T + 1.61e-14 * T * T * T;
  }
  static double cp(double T) {
    return 1002.47 + 0.0483 * T + 4.49e-4 * T * T - 3.18e-7 * T * T * T + 6.53e-11 * T * T * T * T;
  }
  static double kappa(double T) {
    return 0.0013 + 9.04e-5 * T - 1.08e-8 * T * T + 9.77e-12 * T * T * T;
  }
  /// int_Tref^T cp dT by Simpson's rule on 2000 intervals (exact for the quartic).
  static double enthalpy(double T, double Tref = 298.15) {
    const int n = 2000;
    const double h = (T - Tref) / n;
    double sum = cp(Tref) + cp(T);
    for (int i = 1; i < n; ++i) sum += (i % 2 ? 4.0 : 2.0) * cp(Tref + i * h);
    return sum * h / 3.0;
  }
};

constexpr double kPi = 3.14159265358979323846;

/// Di Felice (1994) voidage exponent, MODEL.md Eq. (section 5); log base 10.
inline double di_felice_gamma(double Re_p) {
  const double x = 1.5 - std::log10(Re_p);
  return 3.7 - 0.65 * std::exp(-x * x / 2.0);
}

/// Holzer & Sommerfeld (2008) drag coefficient of a non-spherical particle.
inline double holzer_sommerfeld_cd(double Re_p, double phi, double phi_perp) {
  return 8.0 / (Re_p * std::sqrt(phi_perp)) + 16.0 / (Re_p * std::sqrt(phi)) +
         3.0 / (std::sqrt(Re_p) * std::pow(phi, 0.75)) +
         0.42 * std::pow(10.0, 0.4 * std::pow(-std::log10(phi), 0.2)) / phi_perp;
}

/// The drag coefficient beta per particle (N s/m): F_d = beta (u - v), with
/// beta = 1/2 rho eps^(1-gamma) C_d A |u - v| (MODEL.md section 5, the paper's projected-area
/// form), Re_p = rho d_p eps |u - v| / mu with u interstitial.
inline double particle_beta(double rho, double mu, double eps, double speed, double d_p, double phi,
                            double phi_perp, double area) {
  const double Re_p = rho * d_p * eps * speed / mu;
  const double gamma = di_felice_gamma(Re_p);
  return 0.5 * rho * std::pow(eps, 1.0 - gamma) * holzer_sommerfeld_cd(Re_p, phi, phi_perp) * area *
         speed;
}

/// Ergun (1952) pressure gradient of a packed bed (Pa/m), superficial velocity u_s and the
/// diameter d = d_p phi (MODEL.md section 8).
inline double ergun_gradient(double u_s, double eps, double d, double mu, double rho) {
  const double one_minus = 1.0 - eps;
  return 150.0 * mu * one_minus * one_minus * u_s / (eps * eps * eps * d * d) +
         1.75 * rho * one_minus * u_s * u_s / (eps * eps * eps * d);
}

}  // namespace bedsim::test
