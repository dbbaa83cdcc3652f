// bedsimFoam on an empty column (voidage 1, no exchange with particles): plug flow, mass
// conservation, the pressure drop of gravity and wall friction only, and gas properties that
// follow MODEL.md section 4.
#include <algorithm>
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
    replace_in_file(foam_case.dir() / "0" / "U", "type            noSlip;",
                    "type            slip;");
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
  std::printf("no-slip column: Re = %.0f, wall friction %.4f Pa (developed %.4f, bound %.4f)\n", Re,
              friction, developed, developing);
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

TEST(FluidColumn, CylinderOGridKeepsPlugFlowAxialAndMapsItsLattice) {
  // Scenario: the fluidized bed's O-grid (80 mm cylinder; shortened here to 150 mm, 15
  // layers) with slip walls carries an isothermal plug flow at 1.2 m/s for 30 steps of
  // 0.2 ms. Plug flow is the exact solution, so lateral speeds must stay below 1e-6 of the
  // inlet's (the skewed cells at the core corners of an O-grid are where a velocity
  // reconstruction that is not robust goes unstable), and mass is conserved. The cell-lookup
  // lattice must cover the cylinder: the share of voxels inside equals the mesh volume over the
  // bounding-box volume (within the boundary voxels' 3 %), and every voxel names a cell whose
  // centre lies within a cell size.
  BEDSIM_REQUIRE_FOAM();
  CaseSettings settings;
  settings.inlet_velocity = 1.2;
  settings.inlet_temperature = 423.15;
  settings.initial_temperature = 423.15;
  ScratchDir scratch;
  FoamCase foam_case(scratch.path(), "fluidized-bed", settings);
  const fs::path block_mesh_dict = foam_case.dir() / "system" / "blockMeshDict";
  replace_in_file(block_mesh_dict, "H   1500;", "H   150;");
  replace_in_file(block_mesh_dict, " 150) simpleGrading", " 15) simpleGrading");
  // Slip walls: uniform axial flow is then the exact solution, even on skewed cells.
  replace_in_file(foam_case.dir() / "0" / "U", "type            noSlip;", "type            slip;");
  foam_case.block_mesh();
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_foam(foam_case, dem);
  const pb::MeshDescription mesh = dem.handshake();

  pb::FluidToParticle out;
  for (int k = 0; k <= 30; ++k) out = dem.step(uniform_input(dem.cells(), k, k * 2e-4, 1.0));
  dem.control(pb::Control::KIND_STOP);
  EXPECT_EQ(fluid->wait(milliseconds(30000)), std::optional<int>(0)) << fluid->log();

  double lateral = 0.0;
  for (int c = 0; c < static_cast<int>(mesh.cell_count()); ++c) {
    lateral = std::max(lateral, std::hypot(out.velocity(3 * c), out.velocity(3 * c + 1)));
  }
  std::printf("O-grid plug flow: largest lateral speed %.3g m/s\n", lateral);
  EXPECT_LT(lateral, 1e-6 * settings.inlet_velocity);
  const double m_in = diagnostic(out, "mass_flow_in");
  EXPECT_NEAR(diagnostic(out, "mass_flow_out"), m_in, 1e-8 * m_in);

  double volume = 0.0, largest = 0.0;
  for (int c = 0; c < mesh.volumes_size(); ++c) {
    volume += mesh.volumes(c);
    largest = std::max(largest, mesh.volumes(c));
  }
  const pb::Lattice& lattice = mesh.lattice();
  const int nx = static_cast<int>(lattice.dimensions(0));
  const int ny = static_cast<int>(lattice.dimensions(1));
  double box = 1.0;
  for (int d = 0; d < 3; ++d) box *= mesh.bounds_max(d) - mesh.bounds_min(d);
  int inside = 0;
  const double reach = 2.0 * std::cbrt(largest);
  for (int v = 0; v < lattice.cell_size(); ++v) {
    const int c = lattice.cell(v);
    if (c < 0) continue;
    ++inside;
    const int i = v % nx, j = (v / nx) % ny, k = v / (nx * ny);
    const double x = lattice.origin(0) + (i + 0.5) * lattice.spacing(0);
    const double y = lattice.origin(1) + (j + 0.5) * lattice.spacing(1);
    const double z = lattice.origin(2) + (k + 0.5) * lattice.spacing(2);
    ASSERT_LT(std::hypot(x - mesh.centres(3 * c), y - mesh.centres(3 * c + 1),
                         z - mesh.centres(3 * c + 2)),
              reach)
        << "voxel " << v << " names cell " << c;
  }
  EXPECT_NEAR(static_cast<double>(inside) / lattice.cell_size(), volume / box, 0.03 * volume / box);
}

}  // namespace
}  // namespace bedsim::test
