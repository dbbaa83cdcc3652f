// bedsimFoam in parallel: the same bed run serially and decomposed on two ranks under mpirun
// (rank 0 holds the socket, gathers and scatters the fields) must reach the same steady
// state within solver tolerance.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <thread>

#include <gtest/gtest.h>

#include "foam_harness.hpp"
#include "gas_reference.hpp"
#include "server/mesh_message.hpp"
#include "sphere_bed.hpp"

namespace bedsim::test {
namespace {

constexpr double kVoidage = 0.4;
constexpr double kDiameter = 0.003;         // m, spheres
constexpr double kParticleT = 298.15;       // K
constexpr double kHeatCoefficient = 3.2e4;  // W/(m^3 K)

struct BedResult {
  pb::MeshDescription mesh;
  pb::FluidToParticle last;
};

// The heated bed of the energy test, `ranks` ranks, `steps` steps of 1 ms.
BedResult run_heated_bed(int ranks, int steps) {
  ScratchDir scratch;
  FoamCase foam_case(scratch.path(), "demo", CaseSettings{});
  foam_case.block_mesh();
  if (ranks > 1) foam_case.decompose();
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_foam(foam_case, dem, ranks);
  BedResult result;
  result.mesh = dem.handshake();

  const SphereBed bed{kDiameter, kHeatCoefficient, kParticleT};
  pb::FluidToParticle out = dem.step(uniform_input(dem.cells(), 0, 0.0, kVoidage));
  for (int k = 1; k <= steps; ++k) {
    pb::ParticleToFluid input = uniform_input(dem.cells(), k, k * 1e-3, kVoidage);
    bed.fill_exchange(out, input);
    out = dem.step(input);
  }
  dem.control(pb::Control::KIND_STOP);
  EXPECT_EQ(fluid->wait(milliseconds(60000)), std::optional<int>(0)) << fluid->log();
  result.last = out;
  return result;
}

TEST(FluidParallel, TwoRanksReachTheSerialSteadyState) {
  // Scenario: the heated fixed bed of the energy test (drag and heat exchange recomputed by
  // the DEM side every step) is run serially and on two ranks (decomposePar, simple 1 x 1 x
  // 2, mpirun). After 120 steps of 1 ms, both at steady state, the pressure drop and the
  // outlet temperature agree to 1e-6 relative; so do the mesh the DEM is told about and the
  // mass flows.
  BEDSIM_REQUIRE_FOAM();
  const BedResult serial = run_heated_bed(1, 120);
  const BedResult parallel = run_heated_bed(2, 120);

  ASSERT_EQ(serial.mesh.cell_count(), parallel.mesh.cell_count());
  double volume_serial = 0.0, volume_parallel = 0.0;
  for (int c = 0; c < serial.mesh.volumes_size(); ++c) {
    volume_serial += serial.mesh.volumes(c);
    volume_parallel += parallel.mesh.volumes(c);
  }
  EXPECT_NEAR(volume_parallel, volume_serial, 1e-12 * volume_serial);
  ASSERT_EQ(serial.mesh.patches_size(), parallel.mesh.patches_size());
  for (int p = 0; p < serial.mesh.patches_size(); ++p) {
    EXPECT_EQ(parallel.mesh.patches(p).name(), serial.mesh.patches(p).name());
    EXPECT_EQ(parallel.mesh.patches(p).face_count(), serial.mesh.patches(p).face_count());
    EXPECT_NEAR(parallel.mesh.patches(p).area(), serial.mesh.patches(p).area(), 1e-12);
  }
  // Every voxel of the box lies in a cell, in both numberings.
  for (int v = 0; v < parallel.mesh.lattice().cell_size(); ++v) {
    ASSERT_GE(parallel.mesh.lattice().cell(v), 0) << "voxel " << v;
    ASSERT_GE(serial.mesh.lattice().cell(v), 0) << "voxel " << v;
  }

  // The cells' faces in both numberings: a walk from cell 0 to random points (across the
  // ranks' boundary at z = 30 mm in the decomposed numbering, whose faces name the other
  // rank's cells by their global index) ends in the cell of the same centre, which is the
  // cell the box's voxels name.
  const dem::FluidMesh faces_serial = dem::to_fluid_mesh(serial.mesh);
  const dem::FluidMesh faces_parallel = dem::to_fluid_mesh(parallel.mesh);
  ASSERT_EQ(faces_serial.validate(), "");
  ASSERT_EQ(faces_parallel.validate(), "");
  ASSERT_TRUE(faces_parallel.has_faces());
  std::uint64_t state = 7;
  auto uniform = [&state]() {  // SplitMix64
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  };
  for (int n = 0; n < 2000; ++n) {
    dem::Vec3 x;
    for (int d = 0; d < 3; ++d) {
      x[d] = serial.mesh.bounds_min(d) +
             (0.001 + 0.998 * uniform()) * (serial.mesh.bounds_max(d) - serial.mesh.bounds_min(d));
    }
    const std::int32_t a = faces_serial.walk(0, x), b = faces_parallel.walk(0, x);
    ASSERT_GE(a, 0) << n;
    ASSERT_GE(b, 0) << n;
    ASSERT_LT((faces_serial.centres[a] - faces_parallel.centres[b]).norm(), 1e-12) << n;
    ASSERT_EQ(faces_parallel.lattice_cell_of(x), b) << n;
  }

  for (const char* key : {"dp_inlet_outlet", "T_out", "mass_flow_out", "H_out"}) {
    const double s = diagnostic(serial.last, key);
    const double p = diagnostic(parallel.last, key);
    std::printf("%-16s serial %.12g, 2 ranks %.12g, relative difference %.2e\n", key, s, p,
                std::fabs(p / s - 1.0));
    EXPECT_NEAR(p, s, 1e-6 * std::fabs(s)) << key;
  }
}

TEST(FluidParallel, OtherRanksSleepWhileTheDemSteps) {
  // Scenario: bedsimFoam on two ranks has answered a coupling step and waits for the next,
  // which the DEM (here the dummy) takes 1.5 s to send. Only the master waits on the hub;
  // the other rank would wait in the master's next scatter, where Open MPI polls (with
  // mpi_yield_when_idle, a sched_yield loop: about a core's time, the core the DEM's threads
  // want). It must sleep instead (rankWake.H): the job's processes (mpirun, its daemon, both
  // ranks) take under a tenth of a core over the wait, against about one spinning. Then
  // the next step is answered as usual.
  BEDSIM_REQUIRE_FOAM();
  ScratchDir scratch;
  FoamCase foam_case(scratch.path(), "demo", CaseSettings{});
  foam_case.block_mesh();
  foam_case.decompose();
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_foam(foam_case, dem, 2);
  dem.handshake();
  dem.step(uniform_input(dem.cells(), 0, 0.0, kVoidage));
  dem.step(uniform_input(dem.cells(), 1, 1e-3, kVoidage));

  constexpr double kWait = 1.5;  // s
  const double cpu_before = tree_cpu_seconds(fluid->pid());
  std::this_thread::sleep_for(std::chrono::duration<double>(kWait));
  const double cpu = tree_cpu_seconds(fluid->pid()) - cpu_before;
  std::printf("CPU of the 2-rank job over a %.1f s wait: %.3f s\n", kWait, cpu);
  EXPECT_LT(cpu, 0.1 * kWait) << "the ranks spin while the DEM steps";

  const pb::FluidToParticle out = dem.step(uniform_input(dem.cells(), 2, 2e-3, kVoidage));
  EXPECT_EQ(out.step(), 2U);
  EXPECT_EQ(static_cast<std::size_t>(out.velocity_size()), 3 * dem.cells());
  dem.control(pb::Control::KIND_STOP);
  EXPECT_EQ(fluid->wait(milliseconds(60000)), std::optional<int>(0)) << fluid->log();
}

}  // namespace
}  // namespace bedsim::test
