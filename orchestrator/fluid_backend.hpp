// How bedsim starts each fluid backend (docs/orchestrator.md):
//   none        no process: bedsim answers the DEM itself
//   prescribed  bedsim-fluid-prescribed serve ... (a given gas state)
//   builtin     bedsim-fluid serve ...
//   openfoam    bedsimFoam on a copy of the case's OpenFOAM folder in RUN/fluid/openfoam,
//               constant/bedsimProperties written from [fluid.openfoam], blockMesh run (and
//               decomposePar + mpirun for several processes)
#pragma once

#include <string>
#include <vector>

#include "case_file.hpp"

namespace bedsim::orch {

struct FluidLaunch {
  std::string name;               // for messages, e.g. "bedsimFoam"
  std::vector<std::string> argv;  // empty: no process
  std::vector<std::string> env;
  std::string workdir;
};

/// The backend's `check` command line for a case file, or empty when it has none.
std::vector<std::string> fluid_check_command(const RunSettings& s, const std::string& bin,
                                             const std::string& case_path);

/// Prepares the backend's files in the run directory (fresh runs, and runs started --from
/// another run's checkpoint: whenever the run directory has none) and returns how to start it.
/// [in] resume_path: the fluid part of the checkpoint to resume from, or empty; start_hash:
/// non-empty when that checkpoint is another run's, of this case hash (bedsim run --from).
/// Throws std::runtime_error naming the step that failed (e.g. blockMesh, with its log).
FluidLaunch prepare_fluid(const RunSettings& s, const std::string& case_dir,
                          const std::string& run_dir, const std::string& bin,
                          const std::string& endpoint, const std::string& hash,
                          const std::string& resume_path, const std::string& start_hash = "");

/// How bedsim starts bedsim-dem: `serve` on the run's resolved case (RUN/case.resolved.toml),
/// output in the run directory. [in] resume_state: a checkpoint's dem.state, or empty;
/// force_limits: hard coupling limits at run start are warnings (`bedsim run --force`);
/// start_hash: as prepare_fluid's; start_time: that checkpoint's simulated time, s.
std::vector<std::string> dem_command(const RunSettings& s, const std::string& bin,
                                     const std::string& run_dir, const std::string& endpoint,
                                     const std::string& hash, const std::string& resume_state,
                                     bool force_limits = false, const std::string& start_hash = "",
                                     double start_time = 0.0);

/// A private directory (0700) for the hub's ipc socket: RUN/.ipc when its path leaves room in
/// the 107-byte limit of socket paths, else a fresh one under /tmp. Throws std::runtime_error.
std::string private_socket_dir(const std::string& run_dir);

}  // namespace bedsim::orch
