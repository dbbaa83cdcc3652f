// The DEM side of the fluid tests: a fixed bed of spheres whose exchange fields a test sends
// each step, computed as a DEM would from the gas state it received (MODEL.md section 5 drag,
// a prescribed heat exchange with particles held at a fixed temperature).
#pragma once

#include <cmath>

#include "foam_harness.hpp"
#include "gas_reference.hpp"

namespace bedsim::test {

struct SphereBed {
  double diameter = 0.003;               // m, d_p (spheres: phi = phi_perp = 1)
  double heat_coefficient = 0.0;         // W/(m^3 K), sum(hA)/V of the bed; 0: no heat exchange
  double particle_temperature = 298.15;  // K

  double volume() const { return kPi * diameter * diameter * diameter / 6.0; }
  double area() const { return kPi * diameter * diameter / 4.0; }

  /// Drag coefficient of a cell, Kd = n beta / V_cell = (1 - eps) beta / V_p (kg/(m^3 s)),
  /// for interstitial gas speed `speed` (m/s), particles at rest.
  double drag_coefficient(double rho, double mu, double eps, double speed) const {
    return (1.0 - eps) * particle_beta(rho, mu, eps, speed, diameter, 1.0, 1.0, area()) / volume();
  }

  /// Fills the drag and heat exchange of every cell of `input` (whose voidage is set) from
  /// the gas state `last` of the previous step.
  void fill_exchange(const pb::FluidToParticle& last, pb::ParticleToFluid& input) const {
    for (int c = 0; c < input.voidage_size(); ++c) {
      const double speed =
          std::hypot(last.velocity(3 * c), last.velocity(3 * c + 1), last.velocity(3 * c + 2));
      input.set_drag_coefficient(
          c, drag_coefficient(last.density(c), last.viscosity(c), input.voidage(c), speed));
      input.set_heat_coefficient(c, heat_coefficient);
      input.set_heat_coefficient_temperature(c, heat_coefficient * particle_temperature);
    }
  }
};

}  // namespace bedsim::test
