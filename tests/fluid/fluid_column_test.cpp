// bedsimFoam on an empty column (voidage 1, no exchange with particles): plug flow, mass
// conservation, the pressure drop of gravity and wall friction only, and gas properties that
// follow MODEL.md section 4.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "foam_harness.hpp"
#include "server/mesh_message.hpp"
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

  // The DEM's point location on this mesh (the lattice and the cells' faces bedsimFoam sends):
  // uniform random points must fall into each cell in proportion to its volume (OpenFOAM's
  // own), which is what makes the voidage unbiased. 1e7 points over the 1260 cells, 5900 to
  // 8700 each (1.1 to 1.3 % counting noise): every cell within 7 % (5 sigma) of its share and
  // the rms within 2 %. The lattice alone fails this where cell faces pass through voxel centres
  // (the four core cells on the axis take 1.3 times their share): asserted too, so that the
  // test shows what the faces are for.
  const dem::FluidMesh exact = dem::to_fluid_mesh(mesh);
  ASSERT_TRUE(exact.has_faces());
  ASSERT_EQ(exact.validate(), "");
  dem::FluidMesh coarse = exact;
  coarse.face_offset.clear();
  std::vector<double> hits(exact.cell_count, 0.0), coarse_hits(exact.cell_count, 0.0);
  std::uint64_t state = 2025;
  auto uniform = [&state]() {  // SplitMix64: reproducible, no library dependence
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  };
  double located = 0.0, coarse_located = 0.0;
  constexpr int kPoints = 10000000;
  for (int n = 0; n < kPoints; ++n) {
    const dem::Vec3 x(mesh.bounds_min(0) + uniform() * (mesh.bounds_max(0) - mesh.bounds_min(0)),
                      mesh.bounds_min(1) + uniform() * (mesh.bounds_max(1) - mesh.bounds_min(1)),
                      mesh.bounds_min(2) + uniform() * (mesh.bounds_max(2) - mesh.bounds_min(2)));
    const std::int32_t c = exact.cell_of(x);
    if (c >= 0) {
      hits[static_cast<std::size_t>(c)] += 1.0;
      located += 1.0;
    }
    const std::int32_t l = coarse.cell_of(x);
    if (l >= 0) {
      coarse_hits[static_cast<std::size_t>(l)] += 1.0;
      coarse_located += 1.0;
    }
  }
  // Points that find a cell: those inside the mesh (its faceted wall), V / V_box of them.
  EXPECT_NEAR(located / kPoints, volume / box, 0.005 * volume / box);
  double worst = 0.0, sum2 = 0.0, coarse_worst = 0.0;
  for (std::size_t c = 0; c < exact.cell_count; ++c) {
    const double share = exact.volumes[c] / volume;
    const double d = hits[c] / (located * share) - 1.0;
    worst = std::max(worst, std::abs(d));
    sum2 += d * d;
    coarse_worst = std::max(coarse_worst, std::abs(coarse_hits[c] / (coarse_located * share) - 1.0));
  }
  const double rms = std::sqrt(sum2 / static_cast<double>(exact.cell_count));
  std::printf("O-grid point location: cells within %.1f %% of their volume share (rms %.1f %%); "
              "the lattice alone %.1f %%\n", 100.0 * worst, 100.0 * rms, 100.0 * coarse_worst);
  EXPECT_LT(worst, 0.07);
  EXPECT_LT(rms, 0.02);
  EXPECT_GT(coarse_worst, 0.2);
}

}  // namespace
}  // namespace bedsim::test
