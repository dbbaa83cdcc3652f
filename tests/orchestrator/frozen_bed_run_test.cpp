// The frozen bed end to end (docs/heat.md "Frozen bed"): bedsim, bedsim-dem and bedsim-fluid
// as real processes on the README's small case, the bed frozen against the full DEM.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <regex>
#include <string>

#include "support/process_runner.hpp"

namespace bedsim::test {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> demo_run(const fs::path& out, const std::string& end_time,
                                  bool frozen) {
  std::vector<std::string> argv = {bin("bedsim"), "run", source("cases/demo/demo.toml"), "--out",
                                   out.string(), "--fluid", "builtin", "--end-time", end_time};
  if (frozen) {
    for (const char* s : {"dem.frozen_bed.mode=\"auto\"", "dem.frozen_bed.after=0.05",
                          "dem.frozen_bed.dt_cfd=0.005"}) {
      argv.push_back("--set");
      argv.push_back(s);
    }
  }
  return argv;
}

// The time (s) in "the bed froze at t = T s" of a run's output, or -1.
double freeze_time(const std::string& output) {
  std::smatch m;
  static const std::regex froze("the bed froze at t = ([0-9.eE+-]+) s");
  return std::regex_search(output, m, froze) ? std::stod(m[1].str()) : -1.0;
}

// Scenario: the demo (150 cylinders settled, 373 K gas at 2 m/s and a 373 K floor) heated for
// 0.2 s with the built-in gas, once with the full DEM and once with the bed frozen from 0.05 s
// on, at the first coupling step where its fastest particle is below 0.02 m/s (it is nearly at
// rest and the gas lifts about 0.55 of its weight; where exactly the criterion first holds
// depends on the settled packing: 0.05 s or a few ms later), then in coupling steps of 5 ms
// instead of 0.1 ms, the first of them ending on a multiple of 5 ms. At 0.2 s the frozen run's
// mean particle temperature rise agrees with the full DEM's within 0.5 % (measured < 0.1 % at
// 0.3 s), the convective heat and the gas's cooling from inlet to outlet within 0.2 % (measured
// 0.01 and 0.02 %), the floor's conduction within 5 % (the full bed's contacts flicker:
// measured 0.8 %); it ends at 0.2 s exactly, after ceil((0.2 - t_freeze) / 5 ms) coupling steps
// frozen (30 from 0.05 s instead of 1500), and series.csv and run.json report the reduction
// (frozen 1, 0.2 - t_freeze s frozen, no thaw). A frozen run stopped at 0.1 s and resumed to
// 0.2 s writes a series.csv byte-identical to the uninterrupted frozen run's (the network is
// checkpointed).
TEST(FrozenBedRun, DemoAgreesWithTheFullDemAndResumesBitIdentical) {
  TempDir tmp;
  const ProcessResult full = run_process(demo_run(tmp.path() / "full", "0.2", false), 600);
  ASSERT_EQ(full.exit_code, 0) << full.output;
  const ProcessResult frozen = run_process(demo_run(tmp.path() / "frozen", "0.2", true), 600);
  ASSERT_EQ(frozen.exit_code, 0) << frozen.output;
  const double t_freeze = freeze_time(frozen.output);
  ASSERT_GE(t_freeze, 0.05 - 1e-12) << frozen.output;
  ASSERT_LT(t_freeze, 0.1) << frozen.output;  // the split run below stops at 0.1 s, frozen
  const long frozen_steps = std::lround(std::ceil((0.2 - t_freeze) / 0.005 - 1e-9));
  const long full_steps = std::lround(t_freeze / 1e-4);

  const Csv a = read_csv(tmp.path() / "full" / "series.csv");
  const Csv b = read_csv(tmp.path() / "frozen" / "series.csv");
  ASSERT_GT(a.rows, 10u);
  ASSERT_GT(b.rows, 10u);
  ASSERT_NEAR(a["time"].back(), 0.2, 1e-9);
  ASSERT_NEAR(b["time"].back(), 0.2, 1e-9);
  EXPECT_FALSE(a.has("frozen"));
  ASSERT_TRUE(b.has("frozen"));
  EXPECT_EQ(b["frozen"].back(), 1.0);
  EXPECT_NEAR(b["frozen_seconds"].back(), 0.2 - t_freeze, 1e-9);
  EXPECT_EQ(b["thaws"].back(), 0.0);
  EXPECT_LT(b["lift_ratio"].back(), 0.9);
  const double T0 = 298.15;
  const double rise = a["T_mean"].back() - T0;
  ASSERT_GT(rise, 0.1);
  EXPECT_NEAR(b["T_mean"].back() - T0, rise, 0.005 * rise);
  EXPECT_NEAR(b["Q_convection"].back(), a["Q_convection"].back(), 0.002 * a["Q_convection"].back());
  EXPECT_NEAR(b["Q_conduction_wall"].back(), a["Q_conduction_wall"].back(),
              0.05 * a["Q_conduction_wall"].back());
  const double cooling = 373.15 - a["fluid_T_out"].back();  // the gas's, inlet to outlet
  EXPECT_NEAR(b["fluid_T_out"].back(), a["fluid_T_out"].back(), 0.002 * cooling);
  EXPECT_LT(std::abs(b["energy_balance_error"].back()), 1e-9);

  const std::string run_json = read_file(tmp.path() / "frozen" / "run.json");
  EXPECT_NE(run_json.find("\"frozen_bed\": {\"frozen\": true, \"frozen_seconds\": "),
            std::string::npos)
      << run_json;
  EXPECT_NE(run_json.find("\"coupling_steps\": " + std::to_string(full_steps + frozen_steps) + ","),
            std::string::npos)
      << "freeze at " << t_freeze << " s: " << run_json;
  EXPECT_NE(read_file(tmp.path() / "full" / "run.json").find("\"coupling_steps\": 2000,"),
            std::string::npos);

  const ProcessResult first = run_process(demo_run(tmp.path() / "split", "0.1", true), 600);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  const ProcessResult resumed =
      run_process({bin("bedsim"), "resume", tmp.str("split"), "--end-time", "0.2"}, 600);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(read_file(tmp.path() / "split" / "series.csv"),
            read_file(tmp.path() / "frozen" / "series.csv"));
}


// The demo with bedsimFoam, frozen after 0.05 s in coupling steps of 1 ms (bedsimFoam's Courant
// number about 1 there), the flow solved every step or every `flow_interval` steps.
std::vector<std::string> demo_foam(const fs::path& out, const std::string& end_time, int flow_interval) {
  std::vector<std::string> argv = {bin("bedsim"), "run", source("cases/demo/demo.toml"), "--out",
                                   out.string(), "--fluid", "openfoam", "--end-time", end_time};
  for (const std::string& s : {std::string("dem.frozen_bed.mode=\"auto\""), std::string("dem.frozen_bed.after=0.05"),
                               std::string("dem.frozen_bed.dt_cfd=1e-3"),
                               "fluid.openfoam.flow_interval=" + std::to_string(flow_interval)}) {
    argv.push_back("--set");
    argv.push_back(s);
  }
  return argv;
}

// Scenario: the frozen demo with bedsimFoam to 0.25 s, the flow solved every step and every 7
// steps (docs/fluid-openfoam.md, "The flow of a bed that holds still"). With 7 (prime to the 10
// steps between outputs): every output row of the frozen bed after the one where it froze
// reports flow_solved = 1 exactly on step numbers divisible by 7 (the voidage holds there;
// before the freeze it may change or not, and at the freeze it changed if the bed still moved
// in the step before: then the flow is solved there, whatever the step); the mean temperature
// rise agrees with the every-step run within 0.5 %, the pressure drop within 2 %, the gas
// outlet temperature within 1 % of its rise (the flow lags the gas's heating by at most 7
// steps). With 1 no flow_solved column is written (what recordings made before it hold). Stopped
// at 0.15 s and resumed to 0.25 s, the interval-7 run's series is byte-identical to the
// uninterrupted one's (the rule reads the step number and the checkpointed voidage only).
TEST(FrozenBedRun, OpenFoamFlowEverySeventhStepAgreesAndResumesBitIdentical) {
  if (!fs::exists(bin("bedsimFoam"))) GTEST_SKIP() << "bedsimFoam not built";
  TempDir tmp;
  const ProcessResult every = run_process(demo_foam(tmp.path() / "every", "0.25", 1), 600);
  ASSERT_EQ(every.exit_code, 0) << every.output;
  const ProcessResult tenth = run_process(demo_foam(tmp.path() / "tenth", "0.25", 7), 600);
  ASSERT_EQ(tenth.exit_code, 0) << tenth.output;
  const Csv a = read_csv(tmp.path() / "every" / "series.csv");
  const Csv b = read_csv(tmp.path() / "tenth" / "series.csv");
  EXPECT_FALSE(a.has("fluid_flow_solved"));
  ASSERT_TRUE(b.has("fluid_flow_solved"));
  ASSERT_EQ(a.rows, b.rows);
  int skipped = 0, solved_frozen = 0;
  for (std::size_t i = 1; i < b.rows; ++i) {
    const bool frozen = b["frozen"][i] > 0.5;
    const auto step = static_cast<long long>(b["step"][i]);
    // Before the freeze every step solves the flow (the resting bed's voidage may hold, but
    // the gas is still developing: only a frozen bed skips).
    const bool froze_here = frozen && !(b["frozen"][i - 1] > 0.5);
    if (froze_here && step % 7 != 0) continue;  // solved if the last step moved the bed
    EXPECT_EQ(b["fluid_flow_solved"][i], !frozen || step % 7 == 0 ? 1.0 : 0.0) << "row " << i << ", step " << step;
    if (!frozen) continue;
    (step % 7 == 0 ? solved_frozen : skipped) += 1;
  }
  EXPECT_GT(skipped, 5);
  EXPECT_GT(solved_frozen, 0);
  const std::size_t last = a.rows - 1;
  const double rise = a["T_mean"][last] - 298.15;
  ASSERT_GT(rise, 0.1);
  EXPECT_NEAR(b["T_mean"][last] - 298.15, rise, 0.005 * rise);
  EXPECT_NEAR(b["fluid_dp_inlet_outlet"][last], a["fluid_dp_inlet_outlet"][last],
              0.02 * a["fluid_dp_inlet_outlet"][last]);
  const double gas_rise = a["fluid_T_out"][last] - 298.15;
  EXPECT_NEAR(b["fluid_T_out"][last], a["fluid_T_out"][last], 0.01 * gas_rise);

  const ProcessResult first = run_process(demo_foam(tmp.path() / "split", "0.15", 7), 600);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  const ProcessResult resumed =
      run_process({bin("bedsim"), "resume", tmp.str("split"), "--end-time", "0.25"}, 600);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(read_file(tmp.path() / "split" / "series.csv"), read_file(tmp.path() / "tenth" / "series.csv"));
}

}  // namespace
}  // namespace bedsim::test
