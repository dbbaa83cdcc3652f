// bedsim run with the OpenFOAM backend, end to end: bedsim, bedsim-dem and bedsimFoam as real
// processes over the wire, on the README's small case (cases/demo). Skipped when bedsimFoam
// was not built (BEDSIM_OPENFOAM=OFF).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "support/csv.hpp"
#include "support/process_runner.hpp"

namespace bedsim::test {
namespace {

namespace fs = std::filesystem;

bool have_openfoam() { return fs::exists(bin("bedsimFoam")); }

// Scenario: the demo (150 steel cylinders settle, then 373 K gas at 2 m/s and a 373 K floor
// heat them) run for 0.05 s of heating with `--fluid openfoam` completes, and its series shows
// the bed heating: T_mean rises from row to row, stays between the particles' initial 298.15 K
// and the gas and floor temperature 373.15 K (second law: nothing in the scene is hotter), and
// the gas gives heat to the particles (Q_convection > 0). The run directory is given relative
// to the working directory, as users do (the default is runs/<name>): blockMesh, which runs in
// the OpenFOAM case folder, still finds its log (it did not, before 2026-12-16).
TEST(BedsimRunOpenFoam, DemoCompletesAndTheBedHeats) {
  if (!have_openfoam()) GTEST_SKIP() << "bedsimFoam not built";
  TempDir tmp;
  const ProcessResult r = run_process({bin("bedsim"), "run", source("cases/demo/demo.toml"), "--out",
                                       "run", "--fluid", "openfoam", "--set",
                                       "run.end_time=0.05", "--set", "run.snapshot_interval=0.05"},
                                      600, tmp.str());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Csv s = read_csv(tmp.path() / "run" / "series.csv");
  ASSERT_GE(s.rows, 5u);
  for (std::size_t i = 1; i < s.rows; ++i) {
    EXPECT_GT(s["T_mean"][i], s["T_mean"][i - 1]) << "row " << i;
    EXPECT_GT(s["Q_convection"][i], 0.0) << "row " << i;
  }
  EXPECT_GE(s["T_min"][s.rows - 1], 298.15 - 1e-9);
  EXPECT_LT(s["T_max"][s.rows - 1], 373.15);
  // The hub's timings: every coupling step is timed (0.05 s / dt_cfd 1e-4 s = 500 steps; the
  // initial ParticleToFluid after the settling is not a step), each side took some time, and
  // the fluid's share is a fraction.
  const std::string run_json = read_file(tmp.path() / "run" / "run.json");
  const double steps = json_number(run_json, "coupling_steps");
  EXPECT_EQ(steps, 500.0) << run_json;
  EXPECT_EQ(json_number(run_json, "timed_coupling_steps"), steps) << run_json;
  EXPECT_GT(json_number(run_json, "dem_ms_per_step"), 0.0) << run_json;
  EXPECT_GT(json_number(run_json, "fluid_ms_per_step"), 0.0) << run_json;
  const double share = json_number(run_json, "fluid_share");
  EXPECT_GT(share, 0.0) << run_json;
  EXPECT_LT(share, 1.0) << run_json;
}

// Scenario: the demo with a coupling step of 1.5e-3 s (15 times its own) on its 5 mm OpenFOAM
// cells: the gas Courant number (U / eps) dt / dx in the packed bed is 1.5, above the limit 1
// of bedsimFoam's PISO loop (docs/stability.md). bedsim-dem says so at run start, on the mesh
// bedsimFoam sent (the check cannot: the OpenFOAM mesh is not known before), naming the key;
// the fluid's own courant_max passes 1 too (it is reported with each output) and bedsim warns
// once, naming bedsimFoam, the quantity and the step.
TEST(BedsimRunOpenFoam, CourantNumberAboveOneIsWarnedAtStartAndDuringTheRun) {
  if (!have_openfoam()) GTEST_SKIP() << "bedsimFoam not built";
  TempDir tmp;
  const ProcessResult r = run_process({bin("bedsim"), "run", source("cases/demo/demo.toml"), "--out",
                                       tmp.str("run"), "--fluid", "openfoam", "--set",
                                       "coupling.dt_cfd=1.5e-3", "--set", "run.end_time=0.015",
                                       "--set", "run.output_interval=3e-3", "--set",
                                       "run.snapshot_interval=0"},
                                      300);
  EXPECT_NE(r.output.find("[WARNING] gas Courant number (U / eps) dt / dx in the packed bed, "
                          "coupling step: 1.5"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("(key coupling.dt_cfd)"), std::string::npos) << r.output;
  const std::string warned = "WARNING: bedsimFoam reports courant_max = ";
  const std::size_t fluid = r.output.find(warned);
  ASSERT_NE(fluid, std::string::npos) << r.output;
  EXPECT_EQ(r.output.find(warned, fluid + warned.size()), std::string::npos) << "warned once:\n"
                                                                             << r.output;
}

// Scenario: an insertion region that reaches above the OpenFOAM mesh (the demo's mesh is
// 60 mm tall; the region is raised to 70 mm) is refused at the handshake: bedsim exits
// non-zero within the test's deadline (no hang) with a message that names the particles, the
// point outside and the mesh bounds.
TEST(BedsimRunOpenFoam, MeshThatDoesNotCoverTheDemDomainIsRefused) {
  if (!have_openfoam()) GTEST_SKIP() << "bedsimFoam not built";
  TempDir tmp;
  const ProcessResult r = run_process({bin("bedsim"), "run", source("cases/demo/demo.toml"), "--out",
                                       tmp.str("run"), "--fluid", "openfoam", "--set",
                                       "particles.pins.insertion.hi=[0.02, 0.02, 0.07]"},
                                      300);
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_FALSE(r.timed_out) << r.output;
  EXPECT_NE(r.output.find("outside the fluid mesh"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("pins"), std::string::npos) << r.output;
}

// Scenario: fluid.openfoam.cells, the cell-size knob: the demo's one-block box mesh (4 x 4 x 12
// cells in its template) run with cells = [2, 3, 7]; the fluidized bed's five-block O-grid with
// any cells. Expectations: the run's mesh has 2 x 3 x 7 = 42 cells (the DEM accepts a mesh of
// 42 cells; blockMesh's own dictionary in the run says so); the O-grid is refused naming the
// key and the number of blocks.
TEST(BedsimRunOpenFoam, CellsKeyRewritesAOneBlockMeshAndRefusesOthers) {
  if (!have_openfoam()) GTEST_SKIP() << "bedsimFoam not built";
  TempDir tmp;
  const ProcessResult r = run_process({bin("bedsim"), "run", source("cases/demo/demo.toml"), "--out",
                                       tmp.str("run"), "--fluid", "openfoam", "--set",
                                       "fluid.openfoam.cells=[2, 3, 7]", "--set", "run.end_time=0.002"},
                                      300);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("mesh of 42 cells"), std::string::npos) << r.output;
  const std::string dict = read_file(tmp.path() / "run" / "fluid" / "openfoam" / "system" / "blockMeshDict");
  EXPECT_NE(dict.find("(2 3 7)"), std::string::npos) << dict;

  const ProcessResult bad = run_process({bin("bedsim"), "run", source("cases/fluidized-bed/fluidized-bed.toml"),
                                         "--out", tmp.str("bad"), "--set", "fluid.openfoam.cells=[4, 4, 10]",
                                         "--set", "particles.pellets.count=10"},
                                        300);
  EXPECT_NE(bad.exit_code, 0) << bad.output;
  EXPECT_NE(bad.output.find("fluid.openfoam.cells"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("5 hex blocks"), std::string::npos) << bad.output;
}

// Scenario: fluid.openfoam.processes, the demo's gas on MPI ranks under the orchestrator
// (decomposePar, mpirun, bedsimFoam -parallel) against the same case serially, 0.01 s of
// heating (100 coupling steps). With 2 ranks the template's decomposeParDict (2 subdomains) is
// used as it is; with 3 the prepared case gets one of 3 slabs along z. Expectations: both finish,
// with as many processor directories as ranks, and their series agree with the serial run's to
// the solvers' tolerances: the mean particle temperature to 1e-9 relative, the convective heat
// rate to 1e-6 and the gas's pressure drop to 1e-4 (GAMG's smoothing and agglomeration depend on
// the cut, and the first PISO corrector solves the pressure only to relTol 0.01: the drop, some
// 215 Pa, differed by up to 3.5e-6 relative on 3 ranks, the heat rate by 7e-8, the mean
// temperature by 1e-11, when this test was written).
TEST(BedsimRunOpenFoam, GasOnSeveralRanksAgreesWithTheSerialRun) {
  if (!have_openfoam()) GTEST_SKIP() << "bedsimFoam not built";
  TempDir tmp;
  const auto run = [&](int processes) {
    const std::string out = tmp.str("run" + std::to_string(processes));
    const ProcessResult r = run_process(
        {bin("bedsim"), "run", source("cases/demo/demo.toml"), "--out", out, "--fluid", "openfoam",
         "--set", "run.end_time=0.01", "--set", "run.output_interval=0.002", "--set",
         "run.snapshot_interval=0", "--set",
         "fluid.openfoam.processes=" + std::to_string(processes)},
        600);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return read_csv(fs::path(out) / "series.csv");
  };
  const Csv serial = run(1);
  const Csv two = run(2);
  const Csv three = run(3);
  const fs::path foam2 = tmp.path() / "run2" / "fluid" / "openfoam";
  const fs::path foam3 = tmp.path() / "run3" / "fluid" / "openfoam";
  EXPECT_EQ(read_file(foam2 / "system" / "decomposeParDict"),
            read_file(fs::path(source("cases/demo/openfoam/system/decomposeParDict"))));
  const std::string dict3 = read_file(foam3 / "system" / "decomposeParDict");
  EXPECT_NE(dict3.find("numberOfSubdomains  3;"), std::string::npos) << dict3;
  EXPECT_NE(dict3.find("(1 1 3)"), std::string::npos) << dict3;
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(fs::is_directory(foam3 / ("processor" + std::to_string(k)))) << k;
  }
  EXPECT_FALSE(fs::exists(foam3 / "processor3"));
  EXPECT_FALSE(fs::exists(foam2 / "processor2"));

  ASSERT_GE(serial.rows, 5u);
  for (const Csv* ranks : {&two, &three}) {
    ASSERT_EQ(ranks->rows, serial.rows);
    for (std::size_t i = 0; i < serial.rows; ++i) {
      const auto near = [&](const char* key, double rel) {
        const double a = serial[key][i], b = (*ranks)[key][i];
        EXPECT_NEAR(b, a, rel * std::fabs(a)) << key << ", row " << i;
      };
      near("T_mean", 1e-9);
      near("Q_convection", 1e-6);
      near("fluid_dp_inlet_outlet", 1e-4);
    }
  }
}

}  // namespace
}  // namespace bedsim::test
