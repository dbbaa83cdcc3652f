// bedsim run / check / resume as a user runs them: real processes over the wire.
#include <gtest/gtest.h>

#include <dirent.h>
#include <signal.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <thread>

#include "support/csv.hpp"
#include "support/process_runner.hpp"

namespace bedsim::test {
namespace {

namespace fs = std::filesystem;

/// A small box scene: `count` particles of the paper's cylinder (or spheres), steel, poured
/// into a 20 x 20 mm box; `extra` is appended (more sections or keys).
std::string box_case(int count, double end_time, const std::string& extra = "",
                     bool cylinders = true) {
  const std::string shape = cylinders ? "a = 1e-3\nb = 1e-3\nc = 3e-3\ns1 = 20\ns2 = 2\n"
                                      : "a = 1.65e-3\nb = 1.65e-3\nc = 1.65e-3\n";
  return "[case]\nname = \"box\"\n\n[run]\nend_time = " + std::to_string(end_time) +
         "\noutput_interval = 0.01\nsnapshot_interval = 0.02\nthreads = 2\n\n"
         "[materials.steel]\ndensity = 7874.0\nyoungs_modulus = 194.02e9\npoisson_ratio = 0.3\n"
         "heat_capacity = 500.0\nconductivity = 16.3\n\n"
         "[particles.pins]\nmaterial = \"steel\"\n" + shape +
         "count = " + std::to_string(count) + "\ninitial_temperature = 298.15\n"
         "[particles.pins.insertion]\nlo = [0.0, 0.0, 0.0]\nhi = [0.02, 0.02, 0.06]\n\n"
         "[walls.bottom]\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\nthermal = \"isothermal\"\n"
         "temperature = 373.15\n"
         "[walls.x0]\npoint = [0, 0, 0]\nnormal = [1, 0, 0]\n"
         "[walls.x1]\npoint = [0.02, 0, 0]\nnormal = [-1, 0, 0]\n"
         "[walls.y0]\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\n"
         "[walls.y1]\npoint = [0, 0.02, 0]\nnormal = [0, -1, 0]\n\n"
         "[dem]\ndt = 2e-5\ndomain_lo = [0, 0, 0]\ndomain_hi = [0.02, 0.02, 0.08]\n"
         "[dem.particle_particle]\nk_n = 7000.0\nk_t = 2000.0\nrestitution = 0.9\nfriction = 0.3\n\n"
         "[coupling]\ndt_cfd = 1e-4\n" + extra;
}

// Scenario: a DEM-only pouring run of 60 cylinders writes series.csv with the documented
// columns, one row per output interval, orientation fractions that sum to one, and particle
// snapshots that VTK's own XML reader (python3-vtk9, the reader ParaView uses) parses with the
// right number of points and arrays.
TEST(BedsimRun, DemOnlyPourWritesSeriesAndValidVtk) {
  TempDir tmp;
  write_file(tmp.path() / "case.toml", box_case(60, 0.05));
  const ProcessResult r = run_process({bin("bedsim"), "run", tmp.str("case.toml"), "--out", tmp.str("run")}, 300);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Csv s = read_csv(tmp.path() / "run" / "series.csv");
  for (const char* c : {"time", "T_mean", "T_std", "T_min", "T_max", "T_surface_mean", "T_surface_max",
                        "Q_conduction_wall", "Q_convection", "orient_0_30", "orient_30_60", "orient_60_90"}) {
    EXPECT_TRUE(s.has(c)) << c;
  }
  ASSERT_EQ(s.rows, 6u);  // t = 0, 0.01, ..., 0.05
  for (std::size_t i = 0; i < s.rows; ++i) {
    EXPECT_NEAR(s["time"][i], 0.01 * static_cast<double>(i), 1e-12);
    // Written with 12 significant digits: three roundings of at most 5e-13 each.
    EXPECT_NEAR(s["orient_0_30"][i] + s["orient_30_60"][i] + s["orient_60_90"][i], 1.0, 2e-12);
    EXPECT_EQ(s["particles"][i], 60.0);
    EXPECT_EQ(s["escaped"][i], 0.0);
  }
  const fs::path vtp = tmp.path() / "run" / "particles" / "particles_000001.vtp";
  ASSERT_TRUE(fs::exists(vtp));
  const ProcessResult py = run_process(
      {"/usr/bin/python3", "-c",
       "import sys, vtk\n"
       "r = vtk.vtkXMLPolyDataReader(); r.SetFileName(sys.argv[1]); r.Update()\n"
       "o = r.GetOutput(); pd = o.GetPointData()\n"
       "print(o.GetNumberOfPoints(), o.GetNumberOfVerts(), pd.GetNumberOfArrays(),\n"
       "      pd.GetArray('temperature').GetRange()[0],\n"
       "      pd.GetArray('surface_temperature').GetRange()[0])\n",
       vtp.string()},
      60);
  ASSERT_EQ(py.exit_code, 0) << py.output;
  std::istringstream out(py.output);
  int points = 0, verts = 0, arrays = 0;
  double t_min = 0.0, t_surface_min = 0.0;
  out >> points >> verts >> arrays >> t_min >> t_surface_min;
  EXPECT_EQ(points, 60);
  EXPECT_EQ(verts, 60);
  EXPECT_EQ(arrays, 11);
  EXPECT_NEAR(t_min, 298.15, 1e-6);
  EXPECT_EQ(t_surface_min, t_min);  // lumped: the surface is the particle's temperature
  const std::string pvd = read_file(tmp.path() / "run" / "particles" / "particles.pvd");
  EXPECT_NE(pvd.find("particles_000003.vtp"), std::string::npos);
}

// Scenario: bedsim-dem is killed with SIGKILL in the middle of a run. bedsim exits non-zero
// within seconds, naming the process and the signal; the last checkpoint is intact and
// `bedsim resume` finishes the run with a series.csv byte-identical to an uninterrupted run's.
// (1 s of simulated time: on an idle machine a 0.2 s run could end between its first
// checkpoint and the kill.)
TEST(BedsimRun, DemKilledMidRunResumesBitIdentical) {
  TempDir tmp;
  write_file(tmp.path() / "case.toml",
             box_case(40, 1.0, "", false) + "\n");
  // Frequent checkpoints so one exists when the process is killed.
  const std::vector<std::string> sets = {"--set", "run.checkpoint_interval=0.3"};
  std::vector<std::string> ref = {bin("bedsim"), "run", tmp.str("case.toml"), "--out", tmp.str("ref")};
  ref.insert(ref.end(), sets.begin(), sets.end());
  const ProcessResult uninterrupted = run_process(ref, 300);
  ASSERT_EQ(uninterrupted.exit_code, 0) << uninterrupted.output;

  std::vector<std::string> run = {bin("bedsim"), "run", tmp.str("case.toml"), "--out", tmp.str("killed")};
  run.insert(run.end(), sets.begin(), sets.end());
  ProcessResult killed;
  std::thread runner([&] { killed = run_process(run, 300); });
  // Wait for a checkpoint, then kill the DEM server of this run.
  const fs::path latest = tmp.path() / "killed" / "checkpoints" / "latest";
  for (int i = 0; i < 3000 && !fs::exists(latest); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const std::vector<pid_t> dem = pids_of("bedsim-dem serve --endpoint ipc://" + tmp.str("killed"));
  ASSERT_EQ(dem.size(), 1u);
  const auto t_kill = std::chrono::steady_clock::now();
  ::kill(dem[0], SIGKILL);
  runner.join();
  const double reaction = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_kill).count();
  EXPECT_NE(killed.exit_code, 0);
  EXPECT_LT(reaction, 10.0);
  EXPECT_NE(killed.output.find("bedsim-dem"), std::string::npos) << killed.output;
  EXPECT_NE(killed.output.find("SIGKILL"), std::string::npos) << killed.output;
  ASSERT_TRUE(fs::exists(latest));

  const ProcessResult resumed = run_process({bin("bedsim"), "resume", tmp.str("killed")}, 300);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(read_file(tmp.path() / "killed" / "series.csv"), read_file(tmp.path() / "ref" / "series.csv"));
  // The hub's timings of the sitting leave out its first step, whose wait held the DEM's
  // loading of the checkpoint (docs/outputs.md).
  const std::string json = read_file(tmp.path() / "killed" / "run.json");
  const double sitting = json_number(json, "coupling_steps_this_sitting");
  EXPECT_GT(sitting, 1.0) << json;
  EXPECT_EQ(json_number(json, "timed_coupling_steps"), sitting - 1.0) << json;
}

struct BadInput {
  const char* what;
  std::vector<std::string> sets;  // --set overrides that break the case
  std::string must_mention;       // in the message
};

// Scenario: a case file with a mistake or a physically invalid setting (issue 12: negative
// densities, zero stiffness, restitution outside (0, 1], temperatures below 0 K, particles larger
// than the domain) is refused before anything runs: exit status 2, a message naming the file
// (and the line of the key), the key and what was expected, and no output directory created.
TEST(BedsimRun, BadInputIsRefusedWithoutWritingAnything) {
  TempDir tmp;
  write_file(tmp.path() / "case.toml", box_case(10, 0.01));
  const std::vector<BadInput> cases = {
      {"unknown key", {"dem.particle_particle.k_nn=1"}, "dem.particle_particle.k_nn"},
      {"negative stiffness", {"dem.particle_particle.k_n=-5"}, "dem.particle_particle.k_n"},
      {"time step above the critical step", {"dem.dt=5e-4", "coupling.dt_cfd=1e-3"}, "critical step"},
      {"unknown section", {"physics.g=1"}, "physics"},
      {"bad restitution", {"dem.particle_particle.restitution=1.5"}, "restitution"},
      {"zero restitution", {"dem.particle_particle.restitution=0"}, "expected a value in (0, 1]"},
      {"zero stiffness", {"dem.particle_particle.k_n=0"}, "dem.particle_particle.k_n"},
      {"zero wall stiffness", {"dem.particle_wall.k_t=0"}, "dem.particle_wall.k_t"},
      {"negative density", {"materials.steel.density=-7874.0"}, "materials.steel.density"},
      {"zero heat capacity", {"materials.steel.heat_capacity=0"}, "materials.steel.heat_capacity"},
      {"temperature below 0 K", {"particles.pins.initial_temperature=-20.0"},
       "particles.pins.initial_temperature"},
      {"wall temperature below 0 K", {"walls.bottom.temperature=-1.0"}, "walls.bottom.temperature"},
      {"particle larger than the domain (mm for m)", {"particles.pins.c=3.0"},
       "does not fit in its insertion region"},
      {"negative friction", {"dem.particle_particle.friction=-0.3"}, "dem.particle_particle.friction"},
      {"builtin backend without its table", {"fluid.backend=builtin"}, "fluid.builtin"},
      {"replay is not a run backend", {"fluid.backend=replay"}, "bedsim replay FILE --side dem"},
  };
  for (const BadInput& b : cases) {
    const fs::path out = tmp.path() / "out";
    std::vector<std::string> argv = {bin("bedsim"), "run", tmp.str("case.toml"), "--out", out.string()};
    for (const std::string& s : b.sets) {
      argv.push_back("--set");
      argv.push_back(s);
    }
    const ProcessResult r = run_process(argv, 60);
    EXPECT_EQ(r.exit_code, 2) << b.what << ": " << r.output;
    EXPECT_NE(r.output.find(b.must_mention), std::string::npos) << b.what << ": " << r.output;
    EXPECT_NE(r.output.find(tmp.str("case.toml")), std::string::npos) << b.what << ": " << r.output;
    EXPECT_FALSE(fs::exists(out)) << b.what;
  }
  // An error in the file itself names the line of the key in the user's file (the owners
  // read a resolved copy whose lines differ).
  std::string text = box_case(10, 0.01);
  const std::size_t at = text.find("density = 7874.0");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 16, "density = -7874.0");
  const long line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(at), '\n');
  write_file(tmp.path() / "dense.toml", text);
  const ProcessResult dense =
      run_process({bin("bedsim"), "run", tmp.str("dense.toml"), "--out", tmp.str("out")}, 60);
  EXPECT_EQ(dense.exit_code, 2) << dense.output;
  EXPECT_NE(dense.output.find(tmp.str("dense.toml") + ":" + std::to_string(line) +
                              ": key 'materials.steel.density'"),
            std::string::npos)
      << dense.output;
  const ProcessResult missing = run_process({bin("bedsim"), "run", tmp.str("nope.toml")}, 60);
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_NE(missing.output.find("nope.toml"), std::string::npos) << missing.output;
}

// Scenario: a DEM step 2.5 times the critical one (docs/stability.md), forced past the check:
// `bedsim check --force` tags the limit FORCED and passes (exit 0); `bedsim run --force` starts,
// the first contacts blow up, and the energy watch stops the run within the pour (exit 3):
// the message names bedsim-dem, the particle, its speed and the energy bound; the checkpoints
// written before (every coupling step here) are kept, the last one named by `latest`, and the
// run directory says it was forced (case.forced, which `bedsim resume` reads).
TEST(BedsimRun, DemStepAboveTheCriticalOneIsCaughtByTheEnergyWatch) {
  TempDir tmp;
  write_file(tmp.path() / "case.toml", box_case(60, 0.3));
  const std::vector<std::string> sets = {"--set", "dem.dt=5e-4", "--set", "coupling.dt_cfd=1e-3"};
  std::vector<std::string> check = {bin("bedsim"), "check", tmp.str("case.toml"), "--force"};
  check.insert(check.end(), sets.begin(), sets.end());
  const ProcessResult c = run_process(check, 60);
  EXPECT_EQ(c.exit_code, 0) << c.output;
  EXPECT_NE(c.output.find("[FORCED] dem.dt against the critical step"), std::string::npos) << c.output;
  std::vector<std::string> run = {bin("bedsim"), "run", tmp.str("case.toml"), "--out", tmp.str("run"),
                                  "--force", "--set", "run.checkpoint_interval=1e-6"};
  run.insert(run.end(), sets.begin(), sets.end());
  const ProcessResult r = run_process(run, 120);
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("bedsim-dem"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("beyond the energy bound"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("the integration is unstable"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(tmp.path() / "run" / "case.forced"));
  const fs::path latest = tmp.path() / "run" / "checkpoints" / "latest";
  ASSERT_TRUE(fs::exists(latest)) << r.output;
  EXPECT_TRUE(fs::exists(tmp.path() / "run" / "checkpoints" / read_file(latest) / "dem.state"));
}

// Scenario: contacts far too soft for the load (k_n = 1 N/m: a pin's weight alone would press
// 1.4 mm into its neighbour, 85 % of its equal-volume radius) pass every step limit of the
// check (the contact time grows with softness) but not the overlap watch: the pour is stopped
// once a pair interpenetrates past 30 % of the radius (exit 3), the message names bedsim-dem,
// the particles, the overlap and the key to raise.
TEST(BedsimRun, TooSoftContactsAreStoppedByTheOverlapWatch) {
  TempDir tmp;
  write_file(tmp.path() / "case.toml", box_case(60, 0.5));
  const ProcessResult r = run_process({bin("bedsim"), "run", tmp.str("case.toml"), "--out",
                                       tmp.str("run"), "--set", "dem.particle_particle.k_n=1",
                                       "--set", "dem.particle_particle.k_t=0.3"},
                                      120);
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("bedsim-dem"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("of the smaller equal-volume radius"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("the particles interpenetrate"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("dem.particle_particle.k_n"), std::string::npos) << r.output;
}

// Scenario: the voidage watch (docs/stability.md). 150 of the paper's 6 mm cylinders poured
// into the 20 mm box under a prescribed gas on 4 mm cells: with whole-particle voidage (one
// sub-particle: 18.6 mm^3 in 64 mm^3 cells, which the check lets pass, V_sub / V_cell = 0.29 <
// 1) the packing bunches centroids until a cell holds more solid than its volume, and
// bedsim-dem stops the run (exit 3) naming the cell, its centre and the voidage; with 6 slabs
// the same pour runs through (every cell's voidage stays in (0, 1]: bedsim-fluid-prescribed
// would refuse it otherwise).
TEST(BedsimRun, OverfullCellIsStoppedByTheVoidageWatchAndSlabsAvoidIt) {
  TempDir tmp;
  write_file(tmp.path() / "case.toml",
             box_case(150, 0.12,
                      "\n[fluid]\nbackend = \"prescribed\"\n[fluid.prescribed]\nlo = [0.0, 0.0, 0.0]\n"
                      "hi = [0.02, 0.02, 0.08]\ncells = [5, 5, 20]\nvelocity = [0.0, 0.0, 0.1]\n"
                      "temperature = 300.0\n"));
  for (int sub : {1, 6}) {
    const std::string out = tmp.str("run" + std::to_string(sub));
    const ProcessResult r = run_process({bin("bedsim"), "run", tmp.str("case.toml"), "--out", out,
                                         "--set", "particles.pins.subparticles=" + std::to_string(sub),
                                         "--set", "run.snapshot_interval=0"},
                                        300);
    if (sub == 1) {
      EXPECT_EQ(r.exit_code, 3) << r.output;
      EXPECT_NE(r.output.find("bedsim-dem"), std::string::npos) << r.output;
      EXPECT_NE(r.output.find("holds more solid than its volume"), std::string::npos) << r.output;
      EXPECT_NE(r.output.find("fluid cell "), std::string::npos) << r.output;
      EXPECT_NE(r.output.find("voidage -"), std::string::npos) << r.output;
    } else {
      EXPECT_EQ(r.exit_code, 0) << r.output;
    }
  }
}

// Scenario: Ctrl-C during the settling (the demo made to settle for several seconds, as below).
// Before the first coupling step there is no state to checkpoint, so the first SIGINT stops
// the run at once (it used to wait for the settling to end, minutes on the fixed bed, and a
// user saw nothing happen): exit status 130 within 3 s of the signal, a message that says what
// was interrupted and that there is nothing to resume, run.json "interrupted", and no
// bedsim-dem left running.
TEST(BedsimRun, InterruptDuringTheSettlingStopsAtOnce) {
  TempDir tmp;
  ProcessResult r;
  std::thread runner([&] {
    r = run_process({bin("bedsim"), "run", source("cases/demo/demo.toml"), "--fluid", "none",
                     "--end-time", "0.001", "--out", tmp.str("run"), "--set",
                     "settle.max_speed=0.005", "--set", "settle.hold_time=0.3"},
                    120);
  });
  // The hub by its own run directory (other tests run the same demo at the same time).
  const std::string needle = "--end-time 0.001 --out " + tmp.str("run");
  // Exactly one: while bedsim forks bedsim-dem, the child shares its command line until exec.
  std::vector<pid_t> hub;
  for (int i = 0; i < 300 && hub.size() != 1; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    hub = pids_of(needle);
  }
  if (hub.size() != 1) {
    runner.join();
    FAIL() << hub.size() << " processes run " << needle;
  }
  std::this_thread::sleep_for(std::chrono::seconds(2));  // inserted, settling
  const auto t_int = std::chrono::steady_clock::now();
  ::kill(hub[0], SIGINT);
  runner.join();
  const double reaction = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_int).count();
  EXPECT_EQ(r.exit_code, 130) << r.output;
  EXPECT_LT(reaction, 3.0) << r.output;
  EXPECT_NE(r.output.find("before the first coupling step"), std::string::npos) << r.output;
  EXPECT_NE(read_file(tmp.path() / "run" / "run.json").find("\"interrupted\""), std::string::npos);
  EXPECT_TRUE(pids_of("bedsim-dem serve --endpoint ipc://" + tmp.str("run")).empty());
}

// Scenario: run.step_timeout bounds a peer's silence, not its work. The demo's bed is made to
// settle for several seconds of wall time (a stricter settle.max_speed and a longer hold) with
// run.step_timeout = 3 s; bedsim-dem reports its settling every 2 s, and each report must
// start the wait afresh: the run completes. The test counts the reports bedsim relayed, so it
// knows the settling outlasted the time-out (at least 2 reports: 4 s; the hold of 0.3 s makes
// the settling about 0.54 s of simulated time, 8-10 s of wall time here: a machine twice as
// fast still gives the reports).
// The fluid peers wait run.step_timeout between steps too, but for the first step (which
// follows the settling) as long as the hub lives: with the prescribed gas and with bedsimFoam
// the run completes as well (a fluidized bed's settling of more than an hour once ended the
// run: the peers waited at most 3600 s for the first step).
TEST(BedsimRun, ProgressReportsKeepALongSettlingAlivePastTheStepTimeout) {
  std::vector<std::string> backends = {"none", "prescribed"};
  if (fs::exists(bin("bedsimFoam"))) backends.push_back("openfoam");
  for (const std::string& fluid : backends) {
    TempDir tmp;
    const ProcessResult r = run_process(
        {bin("bedsim"), "run", source("cases/demo/demo.toml"), "--fluid", fluid, "--end-time", "0.001",
         "--out", tmp.str("run"), "--set", "run.step_timeout=3", "--set", "settle.max_speed=0.005",
         "--set", "settle.hold_time=0.3", "--set", "run.snapshot_interval=0"},
        300);
    ASSERT_EQ(r.exit_code, 0) << fluid << "\n" << r.output;
    std::size_t reports = 0;
    for (std::size_t at = r.output.find("settling: t ="); at != std::string::npos;
         at = r.output.find("settling: t =", at + 1)) {
      ++reports;
    }
    EXPECT_GE(reports, 2u) << fluid << ": the settling was too short to test the time-out:\n" << r.output;
  }
}

// Scenario: a run directory that holds an earlier run is never overwritten without --force.
TEST(BedsimRun, ExistingRunDirectoryIsKeptWithoutForce) {
  TempDir tmp;
  write_file(tmp.path() / "case.toml", box_case(5, 0.01));
  fs::create_directories(tmp.path() / "out");
  write_file(tmp.path() / "out" / "series.csv", "earlier results\n");
  const ProcessResult r = run_process({bin("bedsim"), "run", tmp.str("case.toml"), "--out", tmp.str("out")}, 60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--force"), std::string::npos) << r.output;
  EXPECT_EQ(read_file(tmp.path() / "out" / "series.csv"), "earlier results\n");
  const ProcessResult f = run_process({bin("bedsim"), "run", tmp.str("case.toml"), "--out", tmp.str("out"), "--force"}, 120);
  EXPECT_EQ(f.exit_code, 0) << f.output;
  EXPECT_NE(read_file(tmp.path() / "out" / "series.csv"), "earlier results\n");
}

}  // namespace
}  // namespace bedsim::test
