// The orchestrator's view of a case file: loading, --set overrides, which program owns which
// section, the orchestrator's own keys ([case], [run], [fluid]), the resolved case text and
// its hash.
//
// Ownership (docs/case-format.md): [case] [run] [fluid] and [fluid.openfoam] belong to bedsim;
// [materials] [particles] [walls] [dem] [heat] [coupling] [settle] to bedsim-dem;
// [fluid.prescribed] to bedsim-fluid-prescribed, [fluid.builtin] to bedsim-fluid. Each owner
// rejects unknown keys in its sections; bedsim rejects unknown sections.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "bedsim/config/reader.hpp"

namespace bedsim::orch {

/// Run control ([run]) and the backend choice ([fluid]).
struct RunSettings {
  std::string name;
  std::string description;
  double end_time = 0.0;             // s
  double output_interval = 0.0;      // s of simulated time between series rows
  double snapshot_interval = 0.0;    // s between particle snapshots (0: none)
  double checkpoint_interval = 0.0;  // s of wall time between checkpoints
  int threads = 1;                   // DEM threads
  double step_timeout = 600.0;       // s: longest wait for a peer's next message
  int heartbeat_interval_ms = 1000;
  int heartbeat_timeout_ms = 10000;
  std::string backend = "none";      // none | prescribed | openfoam | builtin | replay
  // [fluid.openfoam]
  std::string openfoam_template;     // case folder (system/ constant/ 0/), relative to the case
  int openfoam_processes = 1;
  double inlet_velocity = 0.0;       // m/s, superficial, +z
  double inlet_temperature = 293.15;  // K
  double initial_temperature = 293.15;  // K
  double pressure0 = 101325.0;       // Pa
  double lattice_spacing = 0.0;      // m (0: the backend's default)
  std::array<int, 3> openfoam_cells{0, 0, 0};  // cells of a one-block mesh (0: the template's)
  int flow_interval = 1;             // bedsimFoam: flow solved every N steps while the voidage holds
  std::array<double, 3> gravity{0.0, 0.0, -9.81};  // m/s^2, from dem.gravity (bedsim-dem checks it)
};

/// A loaded case: the parsed table (with overrides applied) and where it came from.
struct LoadedCase {
  std::string file;
  std::string directory;  // of the case file (relative paths in the case are resolved here)
  toml::table table;
  std::vector<std::string> overridden;  // keys given by --set, in order
};

const std::vector<config::KeySpec>& orchestrator_keys();

/// Loads a case and applies --set overrides in order. Throws config::CaseError.
LoadedCase load_with_overrides(const std::string& file, const std::vector<std::string>& sets);

/// Where the user wrote `key` (dotted): "FILE:LINE", "FILE (--set KEY)" for an override, or FILE when
/// the key is not in the case (a default).
std::string key_location(const LoadedCase& c, const std::string& key);

/// Validates the sections bedsim owns and that every section has an owner; reads RunSettings.
RunSettings read_run_settings(const LoadedCase& c);

/// The resolved case as TOML text (overrides applied; the file's own content otherwise).
std::string resolved_text(const LoadedCase& c);

/// SHA-256 of the resolved case without its [run] table: run control (end time, intervals,
/// threads) does not change the physics, so a run can be resumed with a later end time.
std::string physics_hash(const LoadedCase& c);

}  // namespace bedsim::orch
