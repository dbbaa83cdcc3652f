// Temperature-dependent properties of air (MODEL.md section 4, after Xia et al.), T in K, SI:
//   mu_f  = 7.21e-7 + 6.42e-8 T - 3.65e-11 T^2 + 1.61e-14 T^3             Pa s
//   c_p,f = 1002.47 + 0.0483 T + 4.49e-4 T^2 - 3.18e-7 T^3 + 6.53e-11 T^4  J/(kg K)
//   k_f   = 0.0013 + 9.04e-5 T - 1.08e-8 T^2 + 9.77e-12 T^3               W/(m K)
// (our reading of the signs the text lost; docs/gas-properties.md compares each with air data
// over 290-500 K). Density from the ideal gas at the thermodynamic pressure p0 (low Mach):
//   rho = p0 M / (R T).
// Shared by the fluid backends (prescribed, builtin; bedsimFoam uses the same coefficients).
#pragma once

namespace bedsim::fluid {

inline constexpr double kGasConstant = 8.314462618;  // J/(mol K), CODATA 2018
inline constexpr double kMolarMassAir = 0.0289647;   // kg/mol

/// Dynamic viscosity of air, Pa s. [in] T (K).
inline double air_viscosity(double T) { return 7.21e-7 + T * (6.42e-8 + T * (-3.65e-11 + T * 1.61e-14)); }

/// Specific heat of air at constant pressure, J/(kg K). [in] T (K).
inline double air_heat_capacity(double T) {
  return 1002.47 + T * (0.0483 + T * (4.49e-4 + T * (-3.18e-7 + T * 6.53e-11)));
}

/// Thermal conductivity of air, W/(m K). [in] T (K).
inline double air_conductivity(double T) { return 0.0013 + T * (9.04e-5 + T * (-1.08e-8 + T * 9.77e-12)); }

/// Ideal-gas density, kg/m^3. [in] p0 (Pa), T (K), M (kg/mol).
inline double ideal_gas_density(double p0, double T, double M = kMolarMassAir) {
  return p0 * M / (kGasConstant * T);
}

}  // namespace bedsim::fluid
