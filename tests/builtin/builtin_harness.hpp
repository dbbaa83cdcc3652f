// Test harness for bedsim-fluid (fluid-adapter/builtin): a case file with a [fluid.builtin]
// table in a scratch directory, bedsim-fluid as a child process, and the DEM dummy of the
// bedsimFoam tests (tests/fluid/foam_harness.hpp) that binds the hub's socket and plays the
// DEM over the real wire.
#pragma once

#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "../fluid/foam_harness.hpp"
#include "../fluid/gas_reference.hpp"

namespace bedsim::test {

/// Where bedsim-fluid is built (build/bin).
inline std::string bedsim_fluid_program() {
  return std::string(BEDSIM_BIN_DIR) + "/bedsim-fluid";
}

/// The molar mass of air bedsim-fluid uses (common/gas_properties.hpp, kMolarMassAir), kg/mol.
inline constexpr double kBuiltinMolarMass = 0.0289647;

/// The air of the reference formulae with bedsim-fluid's molar mass.
inline ReferenceAir builtin_air(double p0 = 101325.0) {
  ReferenceAir air;
  air.p0 = p0;
  air.M = kBuiltinMolarMass;
  return air;
}

/// The [fluid.builtin] table a test writes; the defaults are the demo's grid (20 x 20 x 60 mm
/// in 4 x 4 x 12 cells) and stream (2 m/s superficial at 373.15 K).
struct BuiltinCase {
  double width = 0.020, height = 0.060;  // m
  int nx = 4, ny = 4, nz = 12;
  double inlet_velocity = 2.0;          // m/s superficial
  double inlet_temperature = 373.15;    // K
  double initial_temperature = 373.15;  // K
  double pressure = 101325.0;           // Pa
  double gravity_z = -9.81;             // m/s^2
  std::string extra;                    // more TOML, appended verbatim

  std::string toml() const {
    std::ostringstream t;
    t.precision(17);
    t << "[fluid]\nbackend = \"builtin\"\n\n[fluid.builtin]\n"
      << "lo = [0.0, 0.0, 0.0]\nhi = [" << width << ", " << width << ", " << height << "]\n"
      << "cells = [" << nx << ", " << ny << ", " << nz << "]\n"
      << "inlet_velocity = " << inlet_velocity << "\ninlet_temperature = " << inlet_temperature
      << "\ninitial_temperature = " << initial_temperature << "\npressure = " << pressure
      << "\ngravity = [0.0, 0.0, " << gravity_z << "]\n"
      << extra;
    return t.str();
  }
  /// Writes the case into `dir` and returns the file's path.
  fs::path write(const fs::path& dir) const {
    fs::create_directories(dir);
    const fs::path path = dir / "case.toml";
    write_file(path, toml());
    return path;
  }
};

/// Starts `bedsim-fluid serve` on a case file, connected to the dummy's hub; its output goes to
/// `case_file`'s directory/log.bedsim-fluid. [in] extra: more arguments (e.g. --resume DIR).
inline std::unique_ptr<Child> start_bedsim_fluid(const fs::path& case_file, const DemDummy& dem,
                                                 const std::vector<std::string>& extra = {},
                                                 int heartbeat_ms = 1000) {
  const fs::path dir = case_file.parent_path();
  std::vector<std::string> argv = {bedsim_fluid_program(),
                                   "serve",
                                   "--endpoint",
                                   dem.endpoint(),
                                   "--case",
                                   case_file.string(),
                                   "--case-hash",
                                   dem.case_hash(),
                                   "--out",
                                   dir.string(),
                                   "--heartbeat-interval-ms",
                                   std::to_string(heartbeat_ms),
                                   "--heartbeat-timeout-ms",
                                   std::to_string(10 * heartbeat_ms)};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return std::make_unique<Child>(argv, dir / "log.bedsim-fluid");
}

/// Runs a program to completion (at most `timeout`) and returns its exit code and output.
struct Finished {
  int code = -1;
  std::string output;
};
inline Finished run_to_end(const std::vector<std::string>& argv, const fs::path& log,
                           milliseconds timeout = milliseconds(60000)) {
  Child child(argv, log);
  const std::optional<int> rc = child.wait(timeout);
  return {rc ? *rc : -1, child.log()};
}

}  // namespace bedsim::test
