// bedsim-fluid on an empty column (voidage 1, no exchange with particles): plug flow at the
// inlet velocity, mass conservation, the hydrostatic pressure drop only, gas properties that
// follow MODEL.md section 4, and a thermal front carried at the gas velocity.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "builtin_harness.hpp"

namespace bedsim::test {
namespace {

// Runs the column with eps = 1 for `steps` steps of `dt` and returns every answer.
std::vector<pb::FluidToParticle> run_empty_column(const BuiltinCase& settings, int steps, double dt,
                                                  pb::MeshDescription* mesh = nullptr) {
  ScratchDir scratch;
  const fs::path case_file = settings.write(scratch.path());
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_fluid(case_file, dem);
  const pb::MeshDescription m = dem.handshake();
  if (mesh != nullptr) *mesh = m;
  std::vector<pb::FluidToParticle> answers;
  for (int k = 0; k <= steps; ++k)
    answers.push_back(dem.step(uniform_input(dem.cells(), k, k * dt, 1.0)));
  dem.control(pb::Control::KIND_STOP);
  EXPECT_EQ(fluid->wait(milliseconds(30000)), std::optional<int>(0)) << fluid->log();
  return answers;
}

TEST(BuiltinColumn, EmptyColumnIsPlugFlowWithOnlyTheHydrostaticPressureDrop) {
  // Scenario: air at 373 K enters an empty 20 x 20 x 60 mm column (4 x 4 x 12 cells) at 2 m/s
  // and the column is at the inlet temperature. Nothing retards the gas: every cell carries the
  // inlet's plug flow, what enters leaves, and the pressure drop is the weight of the gas
  // column, rho g H. The model has no wall friction, so the tolerances are round-off: 1e-12 of
  // the mass flow, 1e-9 m/s, 1e-9 K and 1e-6 of the dynamic pressure (as bedsimFoam's test).
  const BuiltinCase settings;
  pb::MeshDescription mesh;
  const pb::FluidToParticle last = run_empty_column(settings, 50, 1e-3, &mesh).back();
  const ReferenceAir air = builtin_air();
  const double rho = air.rho(settings.inlet_temperature);
  const double area = settings.width * settings.width;

  const double m_in = diagnostic(last, "mass_flow_in");
  EXPECT_NEAR(m_in, rho * settings.inlet_velocity * area, 1e-12 * m_in);
  EXPECT_NEAR(diagnostic(last, "mass_flow_out"), m_in, 1e-12 * m_in);
  for (int c = 0; c < static_cast<int>(mesh.cell_count()); ++c) {
    EXPECT_NEAR(last.velocity(3 * c + 2), settings.inlet_velocity, 1e-9) << "cell " << c;
    EXPECT_EQ(last.velocity(3 * c), 0.0) << "cell " << c;
    EXPECT_EQ(last.velocity(3 * c + 1), 0.0) << "cell " << c;
    EXPECT_NEAR(last.temperature(c), settings.inlet_temperature, 1e-9) << "cell " << c;
    // The steady momentum balance of the empty column: dp/dz = rho g_z.
    EXPECT_NEAR(last.pressure_gradient(3 * c + 2), rho * settings.gravity_z, 1e-9) << "cell " << c;
  }
  const double q_dyn = 0.5 * rho * settings.inlet_velocity * settings.inlet_velocity;
  const double hydrostatic = rho * -settings.gravity_z * settings.height;
  const double dp = diagnostic(last, "dp_inlet_outlet");
  std::printf("empty column: dp = %.9f Pa, rho g H = %.9f Pa (%.2e of q_dyn)\n", dp, hydrostatic,
              std::fabs(dp - hydrostatic) / q_dyn);
  EXPECT_NEAR(dp, hydrostatic, 1e-6 * q_dyn);
  EXPECT_NEAR(diagnostic(last, "T_out"), settings.inlet_temperature, 1e-9);
  // Courant number u dt / dz of the last step.
  EXPECT_NEAR(diagnostic(last, "courant_max"), settings.inlet_velocity * 1e-3 / 0.005, 1e-9);
}

TEST(BuiltinColumn, ReportedGasPropertiesFollowModelPolynomials) {
  // Scenario: hot gas at 373 K enters a column of gas at 298 K, so the cells span a range of
  // temperatures; every cell's density, viscosity, conductivity and heat capacity must be
  // those of MODEL.md section 4 at the cell's temperature (rho = p0 M / (R T), the Xia et al.
  // polynomials) to round-off (1e-12), and the interstitial velocity that of the constant
  // mass flux, u = rho_in U_in / rho(T).
  BuiltinCase settings;
  settings.initial_temperature = 298.15;
  const pb::FluidToParticle last = run_empty_column(settings, 5, 1e-3).back();
  const ReferenceAir air = builtin_air();
  const double G = air.rho(settings.inlet_temperature) * settings.inlet_velocity;
  bool some_cell_warmed = false, some_cell_cold = false;
  for (int c = 0; c < last.temperature_size(); ++c) {
    const double T = last.temperature(c);
    some_cell_warmed = some_cell_warmed || T > 330.0;
    some_cell_cold = some_cell_cold || T < 300.0;
    EXPECT_NEAR(last.density(c), air.rho(T), 1e-12 * air.rho(T)) << "cell " << c;
    EXPECT_NEAR(last.viscosity(c), ReferenceAir::mu(T), 1e-12 * ReferenceAir::mu(T));
    EXPECT_NEAR(last.conductivity(c), ReferenceAir::kappa(T), 1e-12 * ReferenceAir::kappa(T));
    EXPECT_NEAR(last.heat_capacity(c), ReferenceAir::cp(T), 1e-12 * ReferenceAir::cp(T));
    EXPECT_NEAR(last.velocity(3 * c + 2), G / air.rho(T), 1e-12 * G / air.rho(T));
  }
  EXPECT_TRUE(some_cell_warmed);
  EXPECT_TRUE(some_cell_cold);
}

TEST(BuiltinColumn, ThermalFrontTravelsAtTheGasVelocity) {
  // Scenario: the inlet gas is 1 K warmer than the column (373.15 K into 372.15 K: properties
  // nearly constant), no exchange. The front must cross the 60 mm column in the residence
  // time tau = H / u = 30 ms. First-order upwind on N = 12 cells is a chain of N stirred
  // tanks, whose step response at the outlet is the Erlang CDF,
  //   F(t) = 1 - exp(-N t/tau) sum_{k<N} (N t/tau)^k / k!,
  // (Levenspiel, Chemical Reaction Engineering, ch. 14: the tanks-in-series model). The
  // outlet's temperature rise fraction at t = tau/2, tau and 2 tau must follow it within
  // 0.01 (implicit Euler with dt = tau_cell/250 adds ~0.5 % of lag; rho(T) varies by 0.3 %).
  BuiltinCase settings;
  settings.initial_temperature = 372.15;
  const double tau = settings.height / settings.inlet_velocity;
  const double dt = 1e-5;
  const int steps = static_cast<int>(std::lround(2.0 * tau / dt));
  const std::vector<pb::FluidToParticle> answers = run_empty_column(settings, steps, dt);
  const int N = settings.nz;
  const auto erlang_cdf = [N](double theta) {
    double term = 1.0, sum = 0.0;
    for (int k = 0; k < N; ++k) {
      sum += term;
      term *= N * theta / (k + 1);
    }
    return 1.0 - std::exp(-N * theta) * sum;
  };
  for (const double theta : {0.5, 1.0, 2.0}) {
    const pb::FluidToParticle& at =
        answers[static_cast<std::size_t>(std::lround(theta * tau / dt))];
    const double fraction = (diagnostic(at, "T_out") - settings.initial_temperature) /
                            (settings.inlet_temperature - settings.initial_temperature);
    std::printf("thermal front: t/tau = %.1f: outlet rise %.4f, tanks in series %.4f\n", theta,
                fraction, erlang_cdf(theta));
    EXPECT_NEAR(fraction, erlang_cdf(theta), 0.01) << "t/tau = " << theta;
  }
}

}  // namespace
}  // namespace bedsim::test
