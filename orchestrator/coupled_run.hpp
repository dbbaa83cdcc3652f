// bedsim run / resume: the conductor of a coupled run (docs/orchestrator.md).
//
// bedsim binds the hub (a ZeroMQ ROUTER in a private directory of the run), starts bedsim-dem
// and the fluid backend as child processes, checks their Hellos, forwards the mesh to the DEM
// and then, each coupling step k, forwards ParticleToFluid(k) to the fluid and
// FluidToParticle(k) back to the DEM. Between the two forwards both peers wait: that is the
// consistent cut where bedsim asks for outputs (series row, snapshots) and checkpoints (at a
// wall-clock interval and at the end). With --fluid none bedsim itself answers every
// ParticleToFluid with an empty FluidToParticle.
//
// A resumed run restarts both peers from the latest checkpoint (each restores its state at
// that cut), truncates series.csv to the rows written before it, re-sends the held
// FluidToParticle(k) to the DEM and continues: the results equal an uninterrupted run's.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace bedsim::orch {

/// Where the hub listens (docs/transport.md): empty bind, an ipc socket in the run directory;
/// or a tcp endpoint. A tcp address beyond loopback needs `keys`, a directory of CURVE keys
/// made by `bedsim keys --curve DIR` (hub.key, dem.key, fluid.key and their .pub files).
struct Transport {
  std::string bind;  // --bind ENDPOINT
  std::string keys;  // --keys DIR
};

/// Checks a Transport before anything runs: a bind that is tcp:// or ipc://, and keys when a
/// tcp address reaches beyond loopback. Returns the problem, or empty.
std::string transport_problem(const Transport& t);

/// `bedsim keys --curve DIR`: creates DIR (mode 0700) with a fresh key pair for the hub, the
/// DEM and the fluid. Returns the exit status.
int make_curve_keys(const std::string& dir);

struct RunOptions {
  std::string case_file;
  std::vector<std::string> sets;  // --set KEY=VALUE, in order
  std::string fluid;              // --fluid (overrides fluid.backend) or empty
  std::string out_dir;            // --out (default runs/<case name>)
  double end_time = -1.0;         // --end-time (overrides run.end_time) or < 0
  int threads = 0;                // --threads (overrides run.threads) or 0
  std::string record;             // --record FILE or empty
  double record_limit_mb = 0.0;   // --record-limit: stop recording past this size (0: none)
  bool force = false;             // --force: replace an existing run directory, and run a
                                  // case beyond a hard limit (warned; docs/stability.md)
  Transport transport;            // --bind, --keys
  std::string from;               // --from RUN or RUN/checkpoints/NAME: start from that cut
                                  // (docs/orchestrator.md, "Starting from another run")
};

/// `bedsim run`: returns the process exit status (0 done, 2 bad input, 3 a peer failed,
/// 130 interrupted).
int run_command(const RunOptions& options);

/// `bedsim check`: validates and reports; runs nothing. Returns 0 or 2.
int check_command(const RunOptions& options);

/// A case as `bedsim run` would run it (the file, its --set overrides, --fluid, --end-time,
/// --threads), checked by the orchestrator and both owners; nothing is written or started.
struct CheckedCase {
  std::string name;      // case.name
  std::string resolved;  // the resolved case text (what the peers would read)
};
/// Why a case cannot run: the message names the file and the key; exit_status is what `bedsim
/// run` would return (2 bad input).
struct CaseProblem : std::runtime_error {
  CaseProblem(int status, const std::string& m) : std::runtime_error(m), exit_status(status) {}
  int exit_status;
};
/// Throws CaseProblem.
CheckedCase check_case(const RunOptions& options);

/// Writes `text` to `path` atomically (a temporary beside it, fsync, rename, fsync of the
/// directory). Throws std::runtime_error naming the file and the system's reason.
void write_file_atomically(const std::string& path, const std::string& text);
/// `s` as a JSON string literal, quotes included.
std::string json_quoted(const std::string& s);
/// The value of a top-level string field of the run.json in `run_dir` ("status",
/// "case_hash", ...), as bedsim writes it (no escapes in these values); empty if the file or
/// the field is missing.
std::string run_json_field(const std::string& run_dir, const std::string& key);

/// `bedsim resume DIR`: continues from the latest checkpoint. [in] end_time: a later end time
/// or < 0 for the case's; threads: 0 for the case's.
int resume_command(const std::string& run_dir, double end_time, int threads,
                   const Transport& transport);

}  // namespace bedsim::orch
