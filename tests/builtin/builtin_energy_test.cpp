// bedsim-fluid's energy balance: hot gas crosses a bed whose particles are held at a fixed
// temperature with a prescribed heat exchange, q = sum(hA)/V (T_p - T). At steady state what
// the gas brings in minus what it carries out is what it gave the particles; during the
// transient, inflow - outflow + particle heat is the gas's storage, step by step, to round-off.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "../fluid/sphere_bed.hpp"
#include "builtin_harness.hpp"

namespace bedsim::test {
namespace {

constexpr double kVoidage = 0.4;
constexpr double kDiameter = 0.003;         // m, spheres
constexpr double kParticleT = 298.15;       // K, held fixed by the DEM side
constexpr double kHeatCoefficient = 3.2e4;  // W/(m^3 K), sum(hA)/V of the bed

// Outlet temperature of plug flow through the bed, dT/dz = -hA_v (T - T_p) / (G cp(T)),
// integrated with RK4 (G = rho u_s, constant): the continuous expectation for T_out.
double plug_flow_outlet_temperature(double T_in, double G, double height) {
  const auto slope = [G](double T) {
    return -kHeatCoefficient * (T - kParticleT) / (G * ReferenceAir::cp(T));
  };
  const int n = 10000;
  const double dz = height / n;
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

// The steady state of first-order upwind on `cells` cells of `dz`: per unit area,
// G (h(T_k) - h(T_{k-1})) = hA_v dz (T_p - T_k), solved cell by cell with Newton's method on
// the Simpson enthalpy of gas_reference.hpp (independent of the backend's closed form).
double upwind_outlet_temperature(double T_in, double G, int cells, double dz) {
  double T_up = T_in;
  for (int k = 0; k < cells; ++k) {
    const double h_up = ReferenceAir::enthalpy(T_up);
    double T = T_up;
    for (int it = 0; it < 30; ++it) {
      const double r =
          G * (ReferenceAir::enthalpy(T) - h_up) - kHeatCoefficient * dz * (kParticleT - T);
      T -= r / (G * ReferenceAir::cp(T) + kHeatCoefficient * dz);
    }
    T_up = T;
  }
  return T_up;
}

struct BedRun {
  std::vector<pb::FluidToParticle> answers;
  pb::Ack output;
  std::vector<double> volumes;
};

// Heated bed for `steps` steps of `dt`; the last OUTPUT's Ack is kept.
BedRun run_heated_bed(const BuiltinCase& settings, int steps, double dt) {
  ScratchDir scratch;
  const fs::path case_file = settings.write(scratch.path());
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_fluid(case_file, dem);
  dem.handshake();
  const SphereBed bed{kDiameter, kHeatCoefficient, kParticleT};
  BedRun run;
  run.volumes.assign(dem.mesh().volumes().begin(), dem.mesh().volumes().end());
  run.answers.push_back(dem.step(uniform_input(dem.cells(), 0, 0.0, kVoidage)));
  for (int k = 1; k <= steps; ++k) {
    pb::ParticleToFluid input = uniform_input(dem.cells(), k, k * dt, kVoidage);
    bed.fill_exchange(run.answers.back(), input);
    run.answers.push_back(dem.step(input));
  }
  run.output = dem.control(pb::Control::KIND_OUTPUT);
  dem.control(pb::Control::KIND_STOP);
  EXPECT_EQ(fluid->wait(milliseconds(30000)), std::optional<int>(0)) << fluid->log();
  return run;
}

TEST(BuiltinEnergy, EnthalpyFlowDifferenceIsTheHeatGivenToTheParticles) {
  // Scenario: air at 373 K flows at 2 m/s through a fixed bed of 3 mm spheres (voidage 0.4,
  // drag of MODEL.md section 5) held at 298 K, sum(hA)/V = 3.2e4 W/(m^3 K) (about one
  // transfer unit over the 60 mm bed), 300 steps of 1 ms (25 thermal time constants). At steady
  // state H_out - H_in must equal Q_particles (heat the gas takes up, here negative) within
  // 0.5 % (bedsimFoam's test), Q_particles must be -sum hA (T - T_p) V from the temperatures
  // sent (1e-9), and H_in the inlet mass flow's enthalpy (1e-9). T_out must be the steady state
  // of the first-order upwind scheme (computed independently, 1e-6 K) and, against continuous
  // plug flow, within 3 % of the temperature drop: the scheme's exponent error,
  // N ln(1 + NTU/N) against NTU with N = 12 cells and NTU ~ 1, is 4 % of the exponent, 2.3 %
  // of the drop (bedsimFoam's second-order scheme meets 2 %).
  const BuiltinCase settings;
  const BedRun run = run_heated_bed(settings, 300, 1e-3);
  const pb::FluidToParticle& out = run.answers.back();
  double q_given = 0.0;
  for (int c = 0; c < out.temperature_size(); ++c) {
    q_given += kHeatCoefficient * (out.temperature(c) - kParticleT) *
               run.volumes[static_cast<std::size_t>(c)];
  }
  const double H_in = diagnostic(out, "H_in");
  const double H_out = diagnostic(out, "H_out");
  const double Q_particles = diagnostic(out, "Q_particles");
  const double T_out = diagnostic(out, "T_out");
  const ReferenceAir air = builtin_air();
  const double G = air.rho(settings.inlet_temperature) * settings.inlet_velocity;
  const double area = settings.width * settings.width;
  const double T_plug =
      plug_flow_outlet_temperature(settings.inlet_temperature, G, settings.height);
  const double T_upwind = upwind_outlet_temperature(settings.inlet_temperature, G, settings.nz,
                                                    settings.height / settings.nz);
  std::printf(
      "energy: H_out - H_in = %.6f W, Q_particles = %.6f W (%+.2e %%), storage %.2e W; T_out %.6f "
      "K, "
      "upwind steady %.6f K, plug flow %.3f K (%.2f %% of the drop)\n",
      H_out - H_in, Q_particles, 100.0 * ((H_out - H_in) / Q_particles - 1.0),
      diagnostic(out, "storage_rate"), T_out, T_upwind, T_plug,
      100.0 * (T_out - T_plug) / (settings.inlet_temperature - T_plug));

  EXPECT_NEAR(Q_particles, -q_given, 1e-9 * q_given);
  EXPECT_NEAR(H_out - H_in, Q_particles, 0.005 * std::fabs(Q_particles));
  EXPECT_NEAR(H_in, G * area * ReferenceAir::enthalpy(settings.inlet_temperature), 1e-9 * H_in);
  EXPECT_NEAR(T_out, T_upwind, 1e-6);
  EXPECT_NEAR(T_out, T_plug, 0.03 * (settings.inlet_temperature - T_plug));
}

TEST(BuiltinEnergy, TransientBalanceClosesToRoundOffEveryStep) {
  // Scenario: the same bed, but the gas in it starts at 298 K, so the hot front fills the bed
  // over the first steps and the gas stores heat. At every step after the first,
  // H_in - H_out + Q_particles = storage_rate (the discrete balance of the conservative
  // upwind scheme) to round-off: 1e-11 of H_in. The totals in the OUTPUT's Ack close the same
  // way over the run (1e-11 of the energy brought in), and the storage did happen: it starts
  // at more than 10 % of H_in and decays below 1e-6 of it.
  BuiltinCase settings;
  settings.initial_temperature = 298.15;
  const BedRun run = run_heated_bed(settings, 200, 1e-3);
  double worst = 0.0, first_storage = 0.0;
  for (std::size_t k = 1; k < run.answers.size(); ++k) {
    const pb::FluidToParticle& a = run.answers[k];
    const double residual = diagnostic(a, "H_in") - diagnostic(a, "H_out") +
                            diagnostic(a, "Q_particles") - diagnostic(a, "storage_rate");
    worst = std::max(worst, std::fabs(residual) / diagnostic(a, "H_in"));
    if (k == 1) first_storage = diagnostic(a, "storage_rate");
  }
  const double H_in = diagnostic(run.answers.back(), "H_in");
  const double last_storage = diagnostic(run.answers.back(), "storage_rate");
  const auto& d = run.output.diagnostics();
  const double total_residual =
      d.at("energy_in") - d.at("energy_out") + d.at("heat_gain") - d.at("energy_stored");
  std::printf(
      "transient balance: worst step residual %.2e of H_in; storage %.4f W at step 1, "
      "%.2e W at the end; run totals residual %.2e of the energy in\n",
      worst, first_storage, last_storage, std::fabs(total_residual) / d.at("energy_in"));
  EXPECT_LT(worst, 1e-11);
  EXPECT_LT(std::fabs(total_residual), 1e-11 * d.at("energy_in"));
  EXPECT_GT(first_storage, 0.1 * H_in);
  EXPECT_LT(std::fabs(last_storage), 1e-6 * H_in);
  // Step 0 is the initial state: no time step, no storage.
  EXPECT_EQ(diagnostic(run.answers.front(), "storage_rate"), 0.0);
}

}  // namespace
}  // namespace bedsim::test
