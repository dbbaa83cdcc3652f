// The prescribed gas: a uniform state, constant or tabulated in time, on a structured box mesh
// ([fluid.prescribed] of the case). It answers the DEM like a fluid solver would but does not
// respond to the particles: for single-particle scenes and beds in a known stream. It reports
// what a gas would gain from the exchange fields it receives, so the momentum and heat
// balance of the coupling can be checked across the wire.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "bedsim/config/reader.hpp"

namespace bedsim::fluid {

struct PrescribedGas {
  std::array<double, 3> lo{}, hi{};    // mesh box, m
  std::array<int, 3> cells{1, 1, 1};   // nx ny nz
  std::array<double, 3> velocity{};    // m/s, interstitial
  double temperature = 0.0;            // K
  double pressure = 101325.0;          // Pa
  bool air = true;                     // properties from the air polynomials at temperature
  double density = 0.0, viscosity = 0.0, conductivity = 0.0, heat_capacity = 0.0;
  // Optional table in time: the vertical velocity and the temperature, linear in between.
  std::vector<double> table_time, table_velocity_z, table_temperature;

  /// The state at time t (s): velocity (m/s), T (K), rho, mu, k, cp (SI).
  void at(double t, std::array<double, 3>& u, double& T, double& rho, double& mu, double& k,
          double& cp) const;
};

const std::vector<config::KeySpec>& prescribed_keys();

/// Reads [fluid.prescribed]; throws config::CaseError.
PrescribedGas read_prescribed(const toml::table& root, const std::string& file);

}  // namespace bedsim::fluid
