// bedsim run --from: a run that starts from another run's checkpoint with its own settings
// (docs/orchestrator.md, "Starting from another run"). Real processes over the wire.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "support/csv.hpp"
#include "support/process_runner.hpp"

namespace bedsim::test {
namespace {

namespace fs = std::filesystem;

/// Every file under `dir` with its bytes, for "left as it was".
std::map<std::string, std::string> tree(const fs::path& dir) {
  std::map<std::string, std::string> t;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) t[fs::relative(e.path(), dir).string()] = read_file(e.path());
  }
  return t;
}

std::vector<std::string> demo(const std::string& out, const std::string& fluid, double end_time) {
  return {bin("bedsim"), "run", source("cases/demo/demo.toml"), "--out", out, "--fluid", fluid,
          "--end-time", std::to_string(end_time), "--set", "run.snapshot_interval=0"};
}

// Scenario: the demo (150 cylinders on a hot floor, the built-in gas) runs to 0.1 s; a second
// run starts --from it with the demo's own settings to 0.2 s, a third (--from its checkpoint
// directory) with the inlet gas at 423.15 K instead of 373.15 K. Expectations:
// - the source run's files are left as they were, byte for byte;
// - the started run's rows lie on its own output interval after the cut (0.11 ... 0.2 s) and
//   follow the source run's uninterrupted continuation (a copy of it resumed to 0.2 s): the
//   contact history starts afresh (no tangential springs), which lets the resting bed settle
//   anew by a fraction of a particle's elastic overlap; T_mean stays within 0.1 % of the rise
//   T_mean - 298.15 K of the continuation, the bed height within 0.1 % (measured: 0.004 % and
//   0.003 %);
// - a start with half the DEM step (dem.dt = 1e-5 s) keeps the clock: its rows fall on the
//   same times, T_mean within 1 % of the continuation's rise;
// - energy is conserved in the started run (energy_balance_error below 1e-6 of the heat that
//   came in, as in any run);
// - the hotter gas heats the started bed faster from the cut on: its T_mean rise over the
//   window is larger than the continuation's, by less than the ratio of the inlet's excess
//   temperatures over the particles' (125 / 75 K), as the column still holds the source's
//   373 K gas that the hotter gas first displaces (measured: 1.57 times);
// - the started run's own checkpoints are of its own case: `bedsim resume` takes it on to
//   0.25 s.
TEST(StartFrom, TheDemoStartsFromAnotherRunsCheckpointWithItsOwnSettings) {
  TempDir tmp;
  const ProcessResult src = run_process(demo(tmp.str("source"), "builtin", 0.1), 600);
  ASSERT_EQ(src.exit_code, 0) << src.output;
  const auto before = tree(tmp.path() / "source");

  fs::copy(tmp.path() / "source", tmp.path() / "continued", fs::copy_options::recursive);
  const ProcessResult cont =
      run_process({bin("bedsim"), "resume", tmp.str("continued"), "--end-time", "0.2"}, 600);
  ASSERT_EQ(cont.exit_code, 0) << cont.output;

  std::vector<std::string> same = demo(tmp.str("started"), "builtin", 0.2);
  same.insert(same.end(), {"--from", tmp.str("source")});
  const ProcessResult started = run_process(same, 600);
  ASSERT_EQ(started.exit_code, 0) << started.output;
  EXPECT_NE(started.output.find("starting from"), std::string::npos) << started.output;

  std::vector<std::string> fine = demo(tmp.str("fine"), "builtin", 0.2);
  fine.insert(fine.end(), {"--from", tmp.str("source"), "--set", "dem.dt=1e-5"});
  const ProcessResult finer = run_process(fine, 600);
  ASSERT_EQ(finer.exit_code, 0) << finer.output;

  std::vector<std::string> hot = demo(tmp.str("hot"), "builtin", 0.2);
  hot.insert(hot.end(), {"--from", tmp.str("source") + "/checkpoints/" +
                                       read_file(tmp.path() / "source" / "checkpoints" / "latest") + "/",
                         "--set", "fluid.builtin.inlet_temperature=423.15"});
  const ProcessResult hotter = run_process(hot, 600);
  ASSERT_EQ(hotter.exit_code, 0) << hotter.output;

  EXPECT_EQ(tree(tmp.path() / "source"), before);

  const Csv c = read_csv(tmp.path() / "continued" / "series.csv");
  const Csv s = read_csv(tmp.path() / "started" / "series.csv");
  const Csv h = read_csv(tmp.path() / "hot" / "series.csv");
  const Csv f = read_csv(tmp.path() / "fine" / "series.csv");
  ASSERT_EQ(s.rows, 10u);
  ASSERT_EQ(f.rows, 10u);
  ASSERT_EQ(h.rows, 10u);
  ASSERT_EQ(c.rows, 21u);  // 0, 0.01, ..., 0.2
  const double t0_mean = c["T_mean"][10];  // at the cut, 0.1 s
  for (std::size_t i = 0; i < s.rows; ++i) {
    const std::size_t j = i + 11;
    ASSERT_NEAR(s["time"][i], 0.11 + 0.01 * static_cast<double>(i), 1e-9);
    ASSERT_NEAR(c["time"][j], s["time"][i], 1e-9);
    EXPECT_NEAR(s["T_mean"][i], c["T_mean"][j], 1e-3 * (c["T_mean"][j] - 298.15)) << "row " << i;
    EXPECT_NEAR(s["bed_height"][i], c["bed_height"][j], 1e-3 * c["bed_height"][j]) << "row " << i;
    ASSERT_NEAR(f["time"][i], s["time"][i], 1e-9);
    EXPECT_NEAR(f["T_mean"][i], c["T_mean"][j], 1e-2 * (c["T_mean"][j] - 298.15)) << "row " << i;
    const double heat_in = std::fabs(s["E_wall"][i]) + std::fabs(s["E_convection"][i]);
    EXPECT_LT(std::fabs(s["energy_balance_error"][i]), 1e-6 * heat_in) << "row " << i;
  }
  const double rise_cont = c["T_mean"][20] - t0_mean, rise_hot = h["T_mean"][9] - t0_mean;
  EXPECT_GT(rise_hot, rise_cont);
  EXPECT_LT(rise_hot, rise_cont * 125.0 / 75.0);
  EXPECT_NE(read_file(tmp.path() / "hot" / "case.resolved.toml").find("inlet_temperature = 423.1"),
            std::string::npos);

  const ProcessResult more =
      run_process({bin("bedsim"), "resume", tmp.str("started"), "--end-time", "0.25"}, 600);
  ASSERT_EQ(more.exit_code, 0) << more.output;
  const Csv m = read_csv(tmp.path() / "started" / "series.csv");
  ASSERT_EQ(m.rows, 15u);
  EXPECT_NEAR(m["time"][14], 0.25, 1e-9);  // the clock's origin (0.1 s) came through the checkpoint
}

// Scenario: starts that cannot work are refused before anything is written: a case with
// another particle count (the state has 150 particles), an end time not after the checkpoint,
// a directory that holds no checkpoint, and --out the source run itself. Expectations: exit
// status 2, a message naming the key or the file and what was expected, no run directory.
TEST(StartFrom, AStateThatDoesNotFitIsRefusedWithoutWritingAnything) {
  TempDir tmp;
  const ProcessResult src = run_process(demo(tmp.str("source"), "builtin", 0.02), 600);
  ASSERT_EQ(src.exit_code, 0) << src.output;
  const auto before = tree(tmp.path() / "source");
  struct Bad {
    std::vector<std::string> extra;
    double end_time;
    std::string from, must_mention;
  };
  const std::vector<Bad> bad = {
      {{"--set", "particles.pins.count=100"}, 0.04, tmp.str("source"),
       "particles.pins.count: 150 in the source, 100 here"},
      {{}, 0.02, tmp.str("source"), "the checkpoint is at t = 0.02 s"},
      {{}, 0.04, tmp.str("source") + "/logs", "neither a run directory with a checkpoint"},
  };
  for (const Bad& b : bad) {
    std::vector<std::string> argv = demo(tmp.str("out"), "builtin", b.end_time);
    argv.insert(argv.end(), b.extra.begin(), b.extra.end());
    argv.insert(argv.end(), {"--from", b.from});
    const ProcessResult r = run_process(argv, 120);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(b.must_mention), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(tmp.path() / "out")) << b.must_mention;
  }
  std::vector<std::string> self = demo(tmp.str("source"), "builtin", 0.04);
  self.insert(self.end(), {"--from", tmp.str("source"), "--force"});
  const ProcessResult r = run_process(self, 120);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("are the same run"), std::string::npos) << r.output;
  EXPECT_EQ(tree(tmp.path() / "source"), before);
}

// Scenario: the demo on bedsimFoam to 0.03 s (300 coupling steps of 1e-4 s), then a start
// --from it with 4e-5 s coupling steps to 0.05 s, and for comparison the demo run afresh with
// 4e-5 s steps to 0.03 s. Expectations: bedsimFoam restores the source's fields (its log says
// so) and steps at the new dt (the DEM's times set it): 300 + 0.02 / 4e-5 = 800 coupling steps
// in all; the gas is that of the new step from the first row on: the pressure drop at 0.04 s
// within 1 % of the fresh 4e-5 s run's at 0.03 s (measured 0.04 %; bedsimFoam's steady
// pressure drop itself depends on the step: 213 Pa at 1e-4 s, docs/speed-accuracy.md); and the
// heat the gas gives the bed carries on: Q_convection at 0.04 s within 2 % of the source's at
// 0.03 s (measured 0.7 %).
TEST(StartFromOpenFoam, TheDemoStartsFromAnotherRunsFieldsWithASmallerCouplingStep) {
  if (!fs::exists(bin("bedsimFoam"))) GTEST_SKIP() << "bedsimFoam not built";
  TempDir tmp;
  const ProcessResult src = run_process(demo(tmp.str("source"), "openfoam", 0.03), 600);
  ASSERT_EQ(src.exit_code, 0) << src.output;
  std::vector<std::string> fresh = demo(tmp.str("fresh"), "openfoam", 0.03);
  fresh.insert(fresh.end(), {"--set", "coupling.dt_cfd=4e-5"});
  const ProcessResult f = run_process(fresh, 600);
  ASSERT_EQ(f.exit_code, 0) << f.output;
  std::vector<std::string> argv = demo(tmp.str("started"), "openfoam", 0.05);
  argv.insert(argv.end(), {"--from", tmp.str("source"), "--set", "coupling.dt_cfd=4e-5"});
  const ProcessResult r = run_process(argv, 600);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(read_file(tmp.path() / "started" / "logs" / "fluid.log").find("Resuming from"),
            std::string::npos);
  EXPECT_EQ(json_number(read_file(tmp.path() / "started" / "run.json"), "coupling_steps"), 800.0);
  const Csv a = read_csv(tmp.path() / "source" / "series.csv");
  const Csv b = read_csv(tmp.path() / "started" / "series.csv");
  const Csv c = read_csv(tmp.path() / "fresh" / "series.csv");
  ASSERT_EQ(b.rows, 2u);
  EXPECT_NEAR(b["time"][0], 0.04, 1e-9);
  const double dp = c["fluid_dp_inlet_outlet"][c.rows - 1];
  EXPECT_GT(dp, 0.0);
  EXPECT_NEAR(b["fluid_dp_inlet_outlet"][0], dp, 0.01 * dp);
  const double q = a["Q_convection"][a.rows - 1];
  EXPECT_GT(q, 0.0);
  EXPECT_NEAR(b["Q_convection"][0], q, 0.02 * q);
}

}  // namespace
}  // namespace bedsim::test
