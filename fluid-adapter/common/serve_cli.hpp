// The command line the orchestrator gives a fluid backend program (orchestrator/
// fluid_backend.cpp): `serve` with its endpoint, case, hash, output and heartbeat options,
// `check CASE` and `keys [--markdown]`. Shared by bedsim-fluid-prescribed and bedsim-fluid.
#pragma once

#include <CLI/CLI.hpp>

#include <chrono>
#include <string>

namespace bedsim::fluid {

struct ServeOptions {
  std::string endpoint, case_file, case_hash, out, resume;
  int heartbeat_interval_ms = 1000, heartbeat_timeout_ms = 10000;
  long step_timeout_ms = 3600 * 1000;  // the longest wait for the next step (run.step_timeout)
};

/// The wait for the first step: the DEM settles the bed first, which may take hours for a big
/// bed on a small machine; the heartbeats tell a dead hub within heartbeat_timeout_ms, so the
/// wait itself need not end (30 days).
inline constexpr std::chrono::milliseconds kFirstStepWait{30LL * 24 * 3600 * 1000};

struct BackendCli {
  ServeOptions serve;
  std::string check_case;
  bool markdown = false;
  CLI::App* serve_cmd = nullptr;
  CLI::App* check_cmd = nullptr;
  CLI::App* keys_cmd = nullptr;

  /// Adds the three subcommands to `app`; [in] check_what: the check command's description.
  void add_to(CLI::App& app, const std::string& check_what) {
    app.require_subcommand(1);
    serve_cmd = app.add_subcommand("serve", "Serve the gas of a case");
    serve_cmd->add_option("--endpoint", serve.endpoint)->required();
    serve_cmd->add_option("--case", serve.case_file)->required();
    serve_cmd->add_option("--case-hash", serve.case_hash)->required();
    serve_cmd->add_option("--out", serve.out)->required();
    serve_cmd->add_option("--resume", serve.resume, "Checkpoint directory to continue from");
    serve_cmd->add_option("--heartbeat-interval-ms", serve.heartbeat_interval_ms);
    serve_cmd->add_option("--heartbeat-timeout-ms", serve.heartbeat_timeout_ms);
    serve_cmd->add_option("--step-timeout-ms", serve.step_timeout_ms,
                          "Longest wait for the next step after the first");
    check_cmd = app.add_subcommand("check", check_what);
    check_cmd->add_option("case", check_case)->required();
    keys_cmd = app.add_subcommand("keys", "List the keys");
    keys_cmd->add_flag("--markdown", markdown);
  }
};

}  // namespace bedsim::fluid
