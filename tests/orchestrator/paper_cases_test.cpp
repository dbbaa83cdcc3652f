// The paper's cases (MODEL.md 7.1 and 7.2) shortened for CI: the same case files and the same
// commands (bedsim run, bedsim plot, bedsim sweep) with a few hundred particles and a
// fraction of a second of heating, checked against physics: energy is conserved between the
// bed, the gas and the walls; no temperature leaves the range of the initial, inlet and wall
// temperatures (second law: nothing in the scene is hotter or colder); no particle leaves the
// domain; the orientation fractions sum to 1; the charts are written, and the numbers behind
// them agree with the series.
#include <gtest/gtest.h>

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <thread>

#include "support/process_runner.hpp"

namespace bedsim::test {
namespace {

namespace fs = std::filesystem;

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The fixed bed with 300 pins poured from at most 60 mm (instead of 3000 from 245 mm).
std::vector<std::string> fixed_bed(const fs::path& out, const std::string& fluid) {
  return {bin("bedsim"), "run", source("cases/fixed-bed/fixed-bed.toml"), "--out", out.string(),
          "--fluid", fluid, "--set", "particles.pins.count=300", "--set",
          "particles.pins.insertion.hi=[0.05, 0.05, 0.06]", "--set", "run.end_time=0.05", "--set",
          "run.output_interval=0.01", "--set", "run.snapshot_interval=0.025"};
}

// The fluidized bed with 300 pellets poured from at most 50 mm (instead of 18,000 from 0.6 m),
// sorted in space every 100 steps as the full bed is every 1000 (dem.sort_min_particles):
// the sweep's resumed points then check that sorts resume bit for bit.
std::vector<std::string> fluidized_bed_sets(double end_time) {
  return {"--set", "particles.pellets.count=300", "--set", "particles.pellets.insertion.z_max=0.05",
          "--set", "dem.sort_interval=100", "--set", "dem.sort_min_particles=0",
          "--set", "run.end_time=" + std::to_string(end_time), "--set", "run.output_interval=0.01",
          "--set", "run.snapshot_interval=0.025"};
}

bool is_png(const fs::path& p) {
  const std::string head = read_file(p).substr(0, 8);
  return head == std::string("\x89PNG\r\n\x1a\n", 8);
}

// Checks every row: temperatures within [lo, hi], no escaped particle, orientation fractions
// summing to 1, and the DEM's own balance: the particles' thermal energy change equals the
// convective plus the wall heat to 1e-9 of it.
void expect_physical_rows(const Csv& s, double lo, double hi) {
  for (std::size_t i = 0; i < s.rows; ++i) {
    EXPECT_GE(s["T_min"][i], lo - 1e-9) << "row " << i;
    EXPECT_LE(s["T_max"][i], hi + 1e-9) << "row " << i;
    EXPECT_EQ(s["escaped"][i], 0.0) << "row " << i;
    EXPECT_NEAR(s["orient_0_30"][i] + s["orient_30_60"][i] + s["orient_60_90"][i], 1.0, 1e-12) << "row " << i;
    const double gained = s["E_thermal_change"][i];
    EXPECT_NEAR(gained, s["E_convection"][i] + s["E_wall"][i], 1e-9 * std::fabs(gained) + 1e-12) << "row " << i;
    if (s.has("T_surface_mean")) {
      EXPECT_GE(s["T_surface_mean"][i], lo - 1e-9) << "row " << i;
      EXPECT_LE(s["T_surface_max"][i], hi + 1e-9) << "row " << i;
    }
  }
  EXPECT_GT(s["T_mean"][s.rows - 1], s["T_mean"][0]) << "the bed did not heat";
}

// The axial profile of a snapshot time: its particle counts add up to the bed's particles, and
// their count-weighted mean temperature is the series' T_mean at that time (the same particles
// and temperatures, reached through the snapshot instead of the DEM's reduction).
void expect_profile_matches_series(const fs::path& profile_csv, const Csv& s, double time) {
  const Csv p = read_csv(profile_csv);
  ASSERT_TRUE(p.has("time") && p.has("particles") && p.has("T_mean")) << read_file(profile_csv);
  double n = 0.0, sum = 0.0;
  for (std::size_t i = 0; i < p.rows; ++i) {
    if (std::fabs(p["time"][i] - time) > 1e-9) continue;
    n += p["particles"][i];
    if (p["particles"][i] > 0) sum += p["particles"][i] * p["T_mean"][i];
  }
  std::size_t row = 0;
  while (row + 1 < s.rows && std::fabs(s["time"][row] - time) > 1e-9) ++row;
  ASSERT_NEAR(s["time"][row], time, 1e-9);
  EXPECT_EQ(n, s["particles"][row]) << profile_csv;
  // The CSV holds T to 1e-6 K per bin.
  EXPECT_NEAR(sum / n, s["T_mean"][row], 1e-5) << profile_csv;
}

// Runs a shortened case (0.05 s of heating, rows every 0.01 s and at the snapshot at 0.025 s)
// and checks its rows (expect_physical_rows); with a solved gas also that the gas gives the
// particles what they take: the DEM's Q_convection against the gas's -Q_particles within 1 %
// once 0.02 s have passed (the two sides evaluate h A (T_g - T_p) one coupling step apart).
void run_short_case(const std::vector<std::string>& argv, double lo, double hi, Csv& s) {
  const ProcessResult r = run_process(argv, 600);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path out = argv[std::find(argv.begin(), argv.end(), "--out") - argv.begin() + 1];
  s = read_csv(out / "series.csv");
  ASSERT_EQ(s.rows, 7u) << read_file(out / "series.csv");
  expect_physical_rows(s, lo, hi);
  for (std::size_t i = 3; i < s.rows; ++i) {
    EXPECT_NEAR(s["Q_convection"][i], -s["fluid_Q_particles"][i], 0.01 * s["Q_convection"][i]) << "row " << i;
  }
}

// Scenario: the fixed bed (MODEL.md 7.1) shortened, with the built-in gas, whose energy
// totals close: the bed gains the heat the gas loses plus the wall conduction
// (E_thermal_change = E_convection + E_wall to 1e-9; E_convection = -heat_gain of the gas but
// for the one coupling step the gas leads by, to 1e-4 between outputs), the gas's own balance holds (energy_in - energy_out + heat_gain = energy_stored to
// 1e-9 of energy_in), and 298.15 K <= T <= 373.15 K (the pins start at 298.15 K; gas and floor
// are at 373.15 K).
TEST(PaperCases, FixedBedShortConservesEnergyBetweenBedGasAndFloor) {
  TempDir tmp;
  Csv s;
  run_short_case(fixed_bed(tmp.path() / "run", "builtin"), 298.15, 373.15, s);
  if (HasFatalFailure()) return;
  for (std::size_t i = 1; i < s.rows; ++i) {
    const double convection = s["E_convection"][i];
    EXPECT_GT(convection, 0.0) << "row " << i;
    EXPECT_GT(s["E_wall"][i], 0.0) << "row " << i << ": the 373 K floor heats the pins on it";
    // At an output the gas has taken one coupling step more than the DEM has applied (the
    // FluidToParticle of that step waits in the hub): the gas's total leads the bed's by about
    // one step's heat, -Q_particles dt_cfd (not exactly: the gas exchanges with its new
    // temperature, the DEM with the one it was sent). Between outputs that lead cancels, and
    // the bed takes what the gas gives to 1e-4 (the coupling's splitting error; measured 3e-6).
    const double step_heat = -s["fluid_Q_particles"][i] * 1e-4;
    const double lead = -s["fluid_heat_gain"][i] - convection;
    EXPECT_GT(lead, 0.8 * step_heat) << "row " << i;
    EXPECT_LT(lead, 1.05 * step_heat) << "row " << i;
    if (i > 1) {
      const double bed = convection - s["E_convection"][1];
      const double gas = s["fluid_heat_gain"][1] - s["fluid_heat_gain"][i];
      EXPECT_NEAR(bed, gas, 1e-4 * bed) << "rows 1 to " << i;
    }
    const double in = s["fluid_energy_in"][i];
    EXPECT_NEAR(in - s["fluid_energy_out"][i] + s["fluid_heat_gain"][i], s["fluid_energy_stored"][i], 1e-9 * in)
        << "row " << i;
  }
}

// Scenario: the fixed bed shortened with its own backend, bedsimFoam, then `bedsim plot` with
// an experimental series. Physical rows as above; the gas gives the particles what they take
// (the DEM's Q_convection against the gas's -Q_particles, 1 % once the first 0.02 s have passed:
// the two sides evaluate h A (T_g - T_p) one coupling step apart); the charts are PNGs; the
// deviation measure of MODEL.md 7.1 against a series 1 K above the simulated surface mean is
// -1 K over the experiment's rise at every point: mean |eps| = max |eps| = 100 / rise %.
TEST(PaperCases, FixedBedShortWithOpenFoamHeatsPlotsAndMeasuresTheDeviation) {
  if (!fs::exists(bin("bedsimFoam"))) GTEST_SKIP() << "bedsimFoam not built";
  TempDir tmp;
  const fs::path run = tmp.path() / "run";
  Csv s;
  run_short_case(fixed_bed(run, "openfoam"), 298.15, 373.15, s);
  if (HasFatalFailure()) return;
  std::string exp = "time,T_exp\n";
  for (std::size_t i = 0; i < s.rows; ++i) {
    char line[96];
    std::snprintf(line, sizeof(line), "%.17g,%.17g\n", s["time"][i], s["T_surface_mean"][i] + 1.0);
    exp += line;
  }
  write_file(tmp.path() / "exp.csv", exp);
  const ProcessResult p = run_process({bin("bedsim"), "plot", run.string(), "--experiment",
                                       (tmp.path() / "exp.csv").string()},
                                      300);
  ASSERT_EQ(p.exit_code, 0) << p.output;
  for (const char* png : {"temperatures.png", "surface.png", "heat_rates.png", "orientation.png",
                          "profiles.png", "deviation.png", "bed_temperature_t0.05.png", "bed_speed_t0.05.png"}) {
    EXPECT_TRUE(is_png(run / "plots" / png)) << png << "\n" << p.output;
  }
  const double rise = s["T_surface_mean"][s.rows - 1] - s["T_surface_mean"][0];
  ASSERT_GT(rise, 0.0);
  const std::string dev = read_file(run / "plots" / "deviation.json");
  const auto number = [&](const std::string& key) {
    const std::size_t at = dev.find("\"" + key + "\": ");
    return at == std::string::npos ? std::nan("") : std::strtod(dev.c_str() + at + key.size() + 4, nullptr);
  };
  EXPECT_NEAR(number("mean_abs_eps_percent"), 100.0 / rise, 1e-6 * 100.0 / rise) << dev;
  EXPECT_NEAR(number("max_abs_eps_percent"), 100.0 / rise, 1e-6 * 100.0 / rise) << dev;
  EXPECT_EQ(number("points"), static_cast<double>(s.rows)) << dev;
  expect_profile_matches_series(run / "plots" / "profiles_axial.csv", s, 0.05);
}

// Scenario: the fluidized bed (MODEL.md 7.2) shortened, with its own backend (bedsimFoam on
// the 80 mm column's O-grid): 300 K <= T <= 423.15 K, no particle lost, orientation fractions
// summing to 1, the DEM's balance, the gas giving what the particles take (1 % after 0.02 s),
// and the plots with the profiles agreeing with the series.
TEST(PaperCases, FluidizedBedShortWithOpenFoamStaysPhysicalAndPlots) {
  if (!fs::exists(bin("bedsimFoam"))) GTEST_SKIP() << "bedsimFoam not built";
  TempDir tmp;
  const fs::path run = tmp.path() / "run";
  std::vector<std::string> argv = {bin("bedsim"), "run", source("cases/fluidized-bed/fluidized-bed.toml"),
                                   "--out", run.string()};
  for (const std::string& a : fluidized_bed_sets(0.05)) argv.push_back(a);
  Csv s;
  run_short_case(argv, 300.0, 423.15, s);
  if (HasFatalFailure()) return;
  const ProcessResult p = run_process({bin("bedsim"), "plot", run.string(), "--times", "0,0.05"}, 300);
  ASSERT_EQ(p.exit_code, 0) << p.output;
  for (const char* png : {"temperatures.png", "heat_rates.png", "orientation.png", "profiles.png",
                          "bed_temperature_t0.png", "bed_speed_t0.05.png"}) {
    EXPECT_TRUE(is_png(run / "plots" / png)) << png << "\n" << p.output;
  }
  expect_profile_matches_series(run / "plots" / "profiles_axial.csv", s, 0.05);
  expect_profile_matches_series(run / "plots" / "profiles_radial.csv", s, 0.05);
}

std::vector<std::string> sweep_argv(const fs::path& out, const std::string& conductivities) {
  std::vector<std::string> argv = {bin("bedsim"), "sweep", source("cases/fluidized-bed/fluidized-bed.toml"),
                                   "--out", out.string(), "--fluid", "prescribed", "--no-plot",
                                   "--vary", "materials.biomass.conductivity=" + conductivities,
                                   "--vary", "fluid.prescribed.temperature+walls.bottom.temperature=373.15,423.15"};
  for (const std::string& a : fluidized_bed_sets(0.03)) argv.push_back(a);
  return argv;
}

const std::vector<std::string> kPoints = {"conductivity=1", "base", "conductivity=50", "temperature=373.15"};

// Scenario: `bedsim sweep` of the shortened fluidized bed (prescribed gas), one key at a time:
// conductivity 1, 5, 50 W/(m K) and the inlet temperature 373.15, 423.15 K together with the
// bottom wall's (keys joined by '+'). The case's own values (5, 423.15) are one shared run,
// `base`: four runs. Then:
// - physics across the points: the wall heat grows with the particle conductivity (the contact
//   conductance 4 k_p k_w / (k_p + k_w) R_c grows with k_p), and at 373.15 K no particle passes
//   373.15 K (both keys took the value: the floor is no hotter);
// - the plots, per varied key, overlay the points;
// - the same command again keeps every finished point (nothing rerun, series unchanged);
// - a second sweep directory, interrupted with SIGINT during its second point, exits 130 and
//   says how to continue; the same command continues it, and every point then equals the
//   uninterrupted sweep's byte for byte;
// - other values into a directory that holds a sweep are refused (exit 2), changing nothing;
// - an unknown key is refused before anything runs, naming it.
TEST(PaperCases, SweepRunsEachPointOnceKeepsFinishedOnesAndContinuesAnInterruptedOne) {
  TempDir tmp;
  const fs::path a = tmp.path() / "a";
  const ProcessResult r = run_process(sweep_argv(a, "1,5,50"), 600);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const std::string& p : kPoints) ASSERT_TRUE(fs::exists(a / p / "series.csv")) << p << "\n" << r.output;
  EXPECT_FALSE(fs::exists(a / "conductivity=5")) << "the case's own value must be the shared run `base`";
  const auto last = [](const fs::path& run, const std::string& col) {
    const Csv s = read_csv(run / "series.csv");
    return s[col][s.rows - 1];
  };
  EXPECT_LT(last(a / "conductivity=1", "E_wall"), last(a / "base", "E_wall"));
  EXPECT_LT(last(a / "base", "E_wall"), last(a / "conductivity=50", "E_wall"));
  EXPECT_LE(last(a / "temperature=373.15", "T_max"), 373.15);
  EXPECT_GT(last(a / "base", "T_max"), last(a / "temperature=373.15", "T_max"));

  const ProcessResult plot = run_process({bin("bedsim"), "plot", a.string()}, 300);
  ASSERT_EQ(plot.exit_code, 0) << plot.output;
  for (const char* group : {"conductivity", "temperature"}) {
    for (const char* png : {"temperatures.png", "heat_rates.png", "orientation.png", "comparison.png", "profiles.png"}) {
      EXPECT_TRUE(is_png(a / "plots" / group / png)) << group << "/" << png << "\n" << plot.output;
    }
  }
  const Csv radial = read_csv(a / "plots" / "conductivity" / "profiles_radial.csv");
  EXPECT_GT(radial.rows, 0u);

  const std::string series_before = read_file(a / "base" / "series.csv");
  const ProcessResult again = run_process(sweep_argv(a, "1,5,50"), 120);
  ASSERT_EQ(again.exit_code, 0) << again.output;
  std::size_t kept = 0;
  for (std::size_t at = 0; (at = again.output.find("done already", at)) != std::string::npos; ++at) ++kept;
  EXPECT_EQ(kept, kPoints.size()) << again.output;
  EXPECT_EQ(read_file(a / "base" / "series.csv"), series_before);

  const fs::path b = tmp.path() / "b";
  ProcessResult interrupted;
  std::thread t([&] { interrupted = run_process(sweep_argv(b, "1,5,50"), 600); });
  // Point 2 (base) under way: its series has rows past the start.
  bool sent = false;
  for (int i = 0; i < 60000 && !sent; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const std::string rows = read_file(b / "base" / "series.csv");
    if (std::count(rows.begin(), rows.end(), '\n') < 3) continue;
    for (pid_t pid : pids_of(bin("bedsim") + " sweep ")) {
      if (contains(read_file("/proc/" + std::to_string(pid) + "/cmdline"), b.string())) {
        sent = ::kill(pid, SIGINT) == 0;
      }
    }
  }
  t.join();
  ASSERT_TRUE(sent) << interrupted.output;
  ASSERT_EQ(interrupted.exit_code, 130) << interrupted.output;
  EXPECT_TRUE(contains(interrupted.output, "run the same command again to continue")) << interrupted.output;
  EXPECT_FALSE(fs::exists(b / "conductivity=50"));
  const ProcessResult resumed = run_process(sweep_argv(b, "1,5,50"), 600);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_TRUE(contains(resumed.output, "resuming")) << resumed.output;
  for (const std::string& p : kPoints) {
    EXPECT_EQ(read_file(b / p / "series.csv"), read_file(a / p / "series.csv")) << p;
    EXPECT_EQ(read_file(b / p / "particles" / "particles_000001.vtp"),
              read_file(a / p / "particles" / "particles_000001.vtp"))
        << p;
  }

  const std::string index = read_file(a / "sweep.json");
  const ProcessResult other = run_process(sweep_argv(a, "1,2"), 120);
  EXPECT_EQ(other.exit_code, 2) << other.output;
  EXPECT_TRUE(contains(other.output, "another sweep")) << other.output;
  EXPECT_EQ(read_file(a / "sweep.json"), index);
  EXPECT_FALSE(fs::exists(a / "conductivity=2"));

  const fs::path c = tmp.path() / "c";
  std::vector<std::string> bad = sweep_argv(c, "1,5");
  bad.insert(bad.end(), {"--vary", "materials.biomass.colour=1,2"});
  const ProcessResult refused = run_process(bad, 120);
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_TRUE(contains(refused.output, "colour")) << refused.output;
  EXPECT_TRUE(contains(refused.output, "nothing was run")) << refused.output;
  EXPECT_FALSE(fs::exists(c));
}

}  // namespace
}  // namespace bedsim::test
