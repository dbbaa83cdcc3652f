// The settings of the built-in column gas model: [fluid.builtin] of the case
// (docs/fluid-builtin.md). bedsim-fluid owns this table: it checks every key (unknown keys are
// refused) and documents them in its key table, from which docs/case-format.md is generated.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "bedsim/config/reader.hpp"

namespace bedsim::fluid {

struct BuiltinSettings {
  std::array<double, 3> lo{}, hi{};   // box of the structured grid, m
  std::array<int, 3> cells{1, 1, 1};  // nx ny nz
  double inlet_velocity = 0.0;        // superficial gas velocity at the inlet, +z, m/s
  double inlet_temperature = 0.0;     // K
  double initial_temperature = 0.0;   // K, the gas in every cell at step 0
  double pressure = 101325.0;         // thermodynamic pressure p0 (ideal-gas density), Pa
  std::array<double, 3> gravity{0.0, 0.0, -9.81};  // m/s^2; the column model uses g_z

  std::size_t cell_count() const {
    return static_cast<std::size_t>(cells[0]) * static_cast<std::size_t>(cells[1]) *
           static_cast<std::size_t>(cells[2]);
  }
  /// Cell size along axis d, m.
  double spacing(int d) const { return (hi[d] - lo[d]) / cells[d]; }
};

const std::vector<config::KeySpec>& builtin_keys();

/// Reads [fluid.builtin] of a case; throws config::CaseError naming the file and the key.
/// The other tables of the case (the DEM's, the other backends') are not read.
BuiltinSettings read_builtin(const toml::table& root, const std::string& file);

}  // namespace bedsim::fluid
