// bedsimFoam on an empty column (voidage 1, no exchange with particles): plug flow, mass
// conservation, the pressure drop of gravity and wall friction only, and gas properties that
// follow MODEL.md section 4.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "foam_harness.hpp"
#include "gas_reference.hpp"

namespace bedsim::test {
namespace {

constexpr double kHeight = 0.060;  // m, demo box 20 x 20 x 60 mm
constexpr double kWidth = 0.020;   // m
constexpr double kArea = kWidth * kWidth;

struct ColumnRun {
  pb::MeshDescription mesh;
  pb::FluidToParticle last;
};

// Runs the demo column with eps = 1 for `steps` steps of `dt` and returns the last answer.
ColumnRun run_empty_column(const CaseSettings& settings, bool slip_walls, int steps, double dt) {
  ScratchDir scratch;
  FoamCase foam_case(scratch.path(), "demo", settings);
  if (slip_walls) {
    replace_in_file(foam_case.dir() / "0" / "U", "type            noSlip;", "type            slip;");
  }
  foam_case.block_mesh();
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_foam(foam_case, dem);

  ColumnRun run;
  run.mesh = dem.handshake();
  for (int k = 0; k <= steps; ++k) {
    run.last = dem.step(uniform_input(dem.cells(), k, k * dt, 1.0));
  }
  dem.control(pb::Control::KIND_STOP);
  const std::optional<int> rc = fluid->wait(milliseconds(30000));
  EXPECT_EQ(rc, std::optional<int>(0)) << fluid->log();
  return run;
}

TEST(FluidColumn, SlipWallsGivePlugFlowAndOnlyTheHydrostaticPressureDrop) {
  // Scenario: hot air enters an empty 20 x 20 x 60 mm column at 2 m/s; with slip walls
  // nothing retards it, so the outlet sees the inlet's plug flow and the pressure drop is the
  // weight of the gas column, rho g H.
  BEDSIM_REQUIRE_FOAM();
  const CaseSettings settings;
  const ColumnRun run = run_empty_column(settings, true, 300, 1e-3);
  const ReferenceAir air;
  const double rho = air.rho(settings.inlet_temperature);

  // Mass conservation: what enters is rho u A, and it all leaves.
  const double m_in = diagnostic(run.last, "mass_flow_in");
  EXPECT_NEAR(m_in, rho * settings.inlet_velocity * kArea, 1e-12 * m_in);
  EXPECT_NEAR(diagnostic(run.last, "mass_flow_out"), m_in, 1e-8 * m_in);

  // Plug flow in every cell (the outlet layer included): u = (0, 0, u_in) to 1e-6 m/s.
  for (int c = 0; c < static_cast<int>(run.mesh.cell_count()); ++c) {
    EXPECT_NEAR(run.last.velocity(3 * c + 2), settings.inlet_velocity, 1e-6) << "cell " << c;
    EXPECT_NEAR(run.last.velocity(3 * c), 0.0, 1e-6) << "cell " << c;
  }

  // Pressure drop: hydrostatic only, to 1e-6 of the dynamic pressure.
  const double q_dyn = 0.5 * rho * settings.inlet_velocity * settings.inlet_velocity;
  EXPECT_NEAR(diagnostic(run.last, "dp_inlet_outlet"), rho * -settings.gravity_z * kHeight,
              1e-6 * q_dyn);
}

TEST(FluidColumn, NoSlipWallFrictionLiesBetweenDevelopedAndDevelopingDuctFlow) {
  // Scenario: the same column with no-slip walls. The wall friction adds to the hydrostatic
  // drop; it must exceed that of fully developed laminar flow in a square duct over the
  // column (f Re = 14.23, Fanning) and stay below the developing-flow bound, the developed
  // friction plus the incremental pressure drop K(inf) = 1.43 dynamic heads (Shah & London,
  // "Laminar flow forced convection in ducts", 1978, square duct). Mass is still conserved.
  BEDSIM_REQUIRE_FOAM();
  const CaseSettings settings;
  const ColumnRun run = run_empty_column(settings, false, 80, 1e-3);
  const ReferenceAir air;
  const double T = settings.inlet_temperature;
  const double rho = air.rho(T);
  const double u = settings.inlet_velocity;

  const double m_in = diagnostic(run.last, "mass_flow_in");
  EXPECT_NEAR(diagnostic(run.last, "mass_flow_out"), m_in, 1e-8 * m_in);

  const double q_dyn = 0.5 * rho * u * u;
  const double Re = rho * u * kWidth / ReferenceAir::mu(T);
  const double developed = 4.0 * (14.23 / Re) * (kHeight / kWidth) * q_dyn;
  const double developing = developed + 1.43 * q_dyn;
  const double friction =
      diagnostic(run.last, "dp_inlet_outlet") - rho * -settings.gravity_z * kHeight;
  std::printf("no-slip column: Re = %.0f, wall friction %.4f Pa (developed %.4f, bound %.4f)\n",
              Re, friction, developed, developing);
  EXPECT_GT(friction, developed);
  EXPECT_LT(friction, developing);
}

TEST(FluidColumn, ReportedGasPropertiesFollowModelPolynomials) {
  // Scenario: hot gas at 373 K enters a column of gas at 298 K, so the cells span a range of
  // temperatures; every cell's density, viscosity, conductivity and heat capacity must be
  // those of MODEL.md section 4 at the cell's temperature (rho = p0 M / (R T), the Xia et al.
  // polynomials), to round-off.
  BEDSIM_REQUIRE_FOAM();
  CaseSettings settings;
  settings.initial_temperature = 298.15;
  const ColumnRun run = run_empty_column(settings, true, 5, 1e-3);
  const ReferenceAir air;
  bool some_cell_warmed = false;
  for (int c = 0; c < run.last.temperature_size(); ++c) {
    const double T = run.last.temperature(c);
    some_cell_warmed = some_cell_warmed || T > 300.0;
    EXPECT_NEAR(run.last.density(c), air.rho(T), 1e-12 * air.rho(T)) << "cell " << c;
    EXPECT_NEAR(run.last.viscosity(c), ReferenceAir::mu(T), 1e-12 * ReferenceAir::mu(T));
    EXPECT_NEAR(run.last.conductivity(c), ReferenceAir::kappa(T), 1e-12 * ReferenceAir::kappa(T));
    EXPECT_NEAR(run.last.heat_capacity(c), ReferenceAir::cp(T), 1e-12 * ReferenceAir::cp(T));
  }
  EXPECT_TRUE(some_cell_warmed);
}

}  // namespace
}  // namespace bedsim::test
