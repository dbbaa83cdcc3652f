// bedsim run with the built-in fluid backend, end to end: bedsim, bedsim-dem and bedsim-fluid
// as real processes over the wire, on the README's small case (cases/demo).
#include <cmath>
#include <map>
#include <sstream>

#include <gtest/gtest.h>

#include "../support/csv.hpp"
#include "builtin_harness.hpp"

namespace bedsim::test {
namespace {

TEST(BuiltinRun, DemoCompletesAndTheBedHeats) {
  // Scenario: the demo (150 steel cylinders settle, then 373 K gas at 2 m/s and a 373 K floor
  // heat them) run for 0.05 s of heating with `--fluid builtin` completes, and its series
  // shows the bed heating: T_mean rises from row to row and stays between the particles'
  // initial 298.15 K and the gas and floor temperature 373.15 K (second law), the gas gives
  // heat to the particles (Q_convection > 0, the gas's own Q_particles < 0), the fluid's
  // diagnostics reach the series (fluid_ columns: the mass flow of 2 m/s of 373 K air over
  // 20 x 20 mm, 1e-9), and the gas fields are written for ParaView at the snapshot.
  ScratchDir scratch;
  const fs::path run = scratch.path() / "run";
  const Finished r = run_to_end(
      {std::string(BEDSIM_BIN_DIR) + "/bedsim", "run",
       std::string(BEDSIM_SOURCE_DIR) + "/cases/demo/demo.toml", "--out", run.string(), "--fluid",
       "builtin", "--end-time", "0.05", "--set", "run.snapshot_interval=0.05"},
      scratch.path() / "log.bedsim", milliseconds(600000));
  ASSERT_EQ(r.code, 0) << r.output;
  const Csv s = read_csv(run / "series.csv");
  ASSERT_GE(s.rows, 5u);
  ASSERT_TRUE(s.has("fluid_Q_particles")) << read_file(run / "series.csv");
  for (std::size_t i = 1; i < s.rows; ++i) {
    EXPECT_GT(s["T_mean"][i], s["T_mean"][i - 1]) << "row " << i;
    EXPECT_GT(s["Q_convection"][i], 0.0) << "row " << i;
    EXPECT_LT(s["fluid_Q_particles"][i], 0.0) << "row " << i;
  }
  EXPECT_GE(s["T_min"][s.rows - 1], 298.15 - 1e-9);
  EXPECT_LT(s["T_max"][s.rows - 1], 373.15);
  const ReferenceAir air = builtin_air();
  const double m_in = air.rho(373.15) * 2.0 * 0.02 * 0.02;
  EXPECT_NEAR(s["fluid_mass_flow_in"][s.rows - 1], m_in, 1e-9 * m_in);
  std::printf(
      "demo with --fluid builtin: %zu rows, T_mean %.4f -> %.4f K, Q_convection %.4f W, "
      "gas Q_particles %.4f W, dp %.3f Pa\n",
      s.rows, s["T_mean"][0], s["T_mean"][s.rows - 1], s["Q_convection"][s.rows - 1],
      s["fluid_Q_particles"][s.rows - 1], s["fluid_dp_inlet_outlet"][s.rows - 1]);
  bool fields = false;
  for (const auto& entry : fs::directory_iterator(run / "fluid")) {
    fields = fields || entry.path().extension() == ".vtk";
  }
  EXPECT_TRUE(fields) << "no gas fields under " << (run / "fluid").string();
}

}  // namespace
}  // namespace bedsim::test
