// bedsimFoam's energy balance: hot gas crosses a bed whose particles are held at a fixed
// temperature with a prescribed heat exchange, q = sum(hA)/V (T_p - T). What the gas brings
// in minus what it carries out must be what it gave the particles.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "foam_harness.hpp"
#include "gas_reference.hpp"
#include "sphere_bed.hpp"

namespace bedsim::test {
namespace {

constexpr double kHeight = 0.060;  // m, demo box 20 x 20 x 60 mm
constexpr double kArea = 0.020 * 0.020;
constexpr double kVoidage = 0.4;
constexpr double kDiameter = 0.003;         // m, spheres
constexpr double kParticleT = 298.15;       // K, held fixed by the DEM side
constexpr double kHeatCoefficient = 3.2e4;  // W/(m^3 K), sum(hA)/V of the bed

// Outlet temperature of plug flow through the bed, dT/dz = -hA_v (T - T_p) / (G cp(T)),
// integrated with RK4 (G = rho u_s, constant): the independent expectation for T_out.
double plug_flow_outlet_temperature(double T_in, double G) {
  const auto slope = [G](double T) {
    return -kHeatCoefficient * (T - kParticleT) / (G * ReferenceAir::cp(T));
  };
  const int n = 10000;
  const double dz = kHeight / n;
  double T = T_in;
  for (int i = 0; i < n; ++i) {
    const double k1 = slope(T);
    const double k2 = slope(T + 0.5 * dz * k1);
    const double k3 = slope(T + 0.5 * dz * k2);
    const double k4 = slope(T + dz * k3);
    T += dz * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0;
  }
  return T;
}

TEST(FluidEnergy, EnthalpyFlowDifferenceIsTheHeatGivenToTheParticles) {
  // Scenario: air at 373 K flows at 2 m/s through a fixed bed of 3 mm spheres (voidage 0.4,
  // drag of MODEL.md section 5) held at 298 K, sum(hA)/V = 3.2e4 W/(m^3 K) (about one
  // transfer unit over the 60 mm bed). At steady state H_in - H_out + Q_conduction (the
  // conduction through the inlet) must equal the heat given to the particles,
  // sum hA (T - T_p), within 0.5 %; the outlet temperature must be close to plug flow's.
  BEDSIM_REQUIRE_FOAM();
  CaseSettings settings;
  ScratchDir scratch;
  FoamCase foam_case(scratch.path(), "demo", settings);
  foam_case.block_mesh();
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_foam(foam_case, dem);
  dem.handshake();

  const SphereBed bed{kDiameter, kHeatCoefficient, kParticleT};
  const int n = static_cast<int>(dem.cells());
  const double dt = 1e-3;
  const int steps = 200;

  pb::FluidToParticle out = dem.step(uniform_input(dem.cells(), 0, 0.0, kVoidage));
  for (int k = 1; k <= steps; ++k) {
    pb::ParticleToFluid input = uniform_input(dem.cells(), k, k * dt, kVoidage);
    bed.fill_exchange(out, input);
    out = dem.step(input);
  }

  // The heat given to the particles, from the gas temperatures the fluid reported.
  double q_given = 0.0;
  for (int c = 0; c < n; ++c) {
    q_given += kHeatCoefficient * (out.temperature(c) - kParticleT) * dem.mesh().volumes(c);
  }
  dem.control(pb::Control::KIND_STOP);
  EXPECT_EQ(fluid->wait(milliseconds(30000)), std::optional<int>(0)) << fluid->log();

  const double H_in = diagnostic(out, "H_in");
  const double H_out = diagnostic(out, "H_out");
  const double Q_conduction = diagnostic(out, "Q_conduction");
  const double T_out = diagnostic(out, "T_out");
  const ReferenceAir air;
  const double G = air.rho(settings.inlet_temperature) * settings.inlet_velocity;
  const double T_plug = plug_flow_outlet_temperature(settings.inlet_temperature, G);
  std::printf(
      "energy: H_in - H_out = %.5f W, conduction in %.5f W, given to particles %.5f W "
      "(%+.4f %%); T_out %.3f K, plug flow %.3f K\n",
      H_in - H_out, Q_conduction, q_given, 100.0 * ((H_in - H_out + Q_conduction) / q_given - 1.0),
      T_out, T_plug);

  EXPECT_NEAR(diagnostic(out, "Q_particles"), -q_given, 1e-9 * q_given);
  EXPECT_NEAR(H_in - H_out + Q_conduction, q_given, 0.005 * q_given);
  // The enthalpy flow in is that of the inlet mass flow at the inlet temperature.
  EXPECT_NEAR(H_in, G * kArea * ReferenceAir::enthalpy(settings.inlet_temperature), 1e-9 * H_in);
  // Plug flow ignores the numerical diffusion of 12 cells and the wall layer: 2 % of the
  // temperature drop.
  EXPECT_NEAR(T_out, T_plug, 0.02 * (settings.inlet_temperature - T_plug));
}

}  // namespace
}  // namespace bedsim::test
