// bedsim: the orchestrator of a CFD-DEM heat-transfer run.
//
//   bedsim run CASE [--fluid openfoam|builtin|prescribed|none] [--set KEY=VALUE]... [--out DIR]
//                   [--end-time T] [--threads N] [--record FILE [--record-limit MB]] [--force]
//                   [--bind tcp://ADDRESS:PORT [--keys DIR]] [--from RUN[/checkpoints/NAME]]
//   bedsim check CASE [--fluid ...] [--set KEY=VALUE]... [--force]
//   bedsim resume DIR [--end-time T] [--threads N] [--bind ENDPOINT [--keys DIR]]
//   bedsim replay FILE --side dem|fluid [--tolerance T] [--set KEY=VALUE]... [--out DIR]
//   bedsim replay FILE --list
//   bedsim sweep CASE --vary KEY[+KEY...]=V1,V2,... [--vary ...] [--grid] [--out DIR] [--fluid B]
//                [--set KEY=VALUE]... [--end-time T] [--threads N] [--force] [--no-plot]
//                [--from RUN] [--measures COL[:rise],...] [--reference POINT] [--reference-value COL=V]
//   bedsim plot DIR... [--measures ...]
//   bedsim keys [--markdown]             (bedsim's case keys)
//   bedsim keys --curve DIR              (CURVE key pairs for --keys)
#include <CLI/CLI.hpp>

#include <iostream>

#include "case_file.hpp"
#include "coupled_run.hpp"
#include "process.hpp"
#include "replay.hpp"
#include "sweep.hpp"

#include <unistd.h>

namespace {

/// The speed-accuracy chart's options (bedsim sweep and bedsim plot), passed on to
/// bedsim_plot.py as given.
struct AccuracyOptions {
  std::string measures, reference;
  std::vector<std::string> values;

  void add_to(CLI::App* app, const char* reference_help) {
    app->add_option("--measures", measures,
                    "series.csv columns to chart as error against wall time, with the Pareto "
                    "front (speed_accuracy.png/.csv): A,B,...; COL:rise, the error against the "
                    "reference's change over its run (temperatures)");
    app->add_option("--reference", reference, reference_help);
    app->add_option("--reference-value", values,
                    "COL=VALUE: an analytic or experimental reference for a measure");
  }
  std::vector<std::string> args() const {
    std::vector<std::string> a;
    if (!measures.empty()) a.insert(a.end(), {"--measures", measures});
    if (!reference.empty()) a.insert(a.end(), {"--reference", reference});
    for (const std::string& v : values) a.insert(a.end(), {"--reference-value", v});
    return a;
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bedsim: CFD-DEM heat transfer in beds of super-ellipsoid particles"};
  app.require_subcommand(1);

  bedsim::orch::RunOptions run;
  auto add_case_options = [&](CLI::App* cmd) {
    cmd->add_option("case", run.case_file, "Case file (TOML)")->required()->check(CLI::ExistingFile);
    cmd->add_option("--fluid", run.fluid, "Fluid backend: openfoam, builtin, prescribed or none")
        ->check(CLI::IsMember({"openfoam", "builtin", "prescribed", "none"}));
    cmd->add_option("--set", run.sets, "Override a case key, KEY=VALUE (TOML value)");
    cmd->add_option("--end-time", run.end_time, "Simulated end time, s");
    cmd->add_option("--threads", run.threads, "DEM threads")->check(CLI::PositiveNumber);
  };
  CLI::App* run_cmd = app.add_subcommand("run", "Run a case");
  add_case_options(run_cmd);
  run_cmd->add_option("--out", run.out_dir, "Run directory (default runs/<case name>)");
  run_cmd->add_option("--from", run.from,
                      "Start from another run's state: RUN (its latest checkpoint) or "
                      "RUN/checkpoints/NAME; this case's settings from there on, the contact "
                      "history afresh")
      ->check(CLI::ExistingDirectory);
  run_cmd->add_option("--record", run.record, "Record every message to FILE");
  run_cmd->add_option("--record-limit", run.record_limit_mb,
                      "Stop recording (the run goes on) before the file passes this many MB")
      ->check(CLI::NonNegativeNumber);
  run_cmd->add_flag("--force", run.force,
                    "Replace an existing run directory; run a case beyond a hard limit (warned)");
  const auto add_transport_options = [](CLI::App* cmd, bedsim::orch::Transport& t) {
    cmd->add_option("--bind", t.bind,
                    "Where the hub listens: tcp://ADDRESS:PORT or ipc://PATH (default an ipc "
                    "socket in the run directory)");
    cmd->add_option("--keys", t.keys,
                    "CURVE keys (bedsim keys --curve DIR): encrypt and authenticate the peers; "
                    "needed for a --bind beyond loopback");
  };
  add_transport_options(run_cmd, run.transport);

  CLI::App* check_cmd = app.add_subcommand("check", "Validate a case, print models and limits; run nothing");
  add_case_options(check_cmd);
  check_cmd->add_flag("--force", run.force, "Report hard limits as a forced run would (warnings)");

  std::string resume_dir;
  double resume_end = -1.0;
  int resume_threads = 0;
  CLI::App* resume_cmd = app.add_subcommand("resume", "Continue a run from its last checkpoint");
  resume_cmd->add_option("dir", resume_dir, "Run directory")->required()->check(CLI::ExistingDirectory);
  resume_cmd->add_option("--end-time", resume_end, "A later end time, s");
  resume_cmd->add_option("--threads", resume_threads, "DEM threads")->check(CLI::PositiveNumber);
  bedsim::orch::Transport resume_transport;
  add_transport_options(resume_cmd, resume_transport);

  bedsim::orch::ReplayOptions replay;
  CLI::App* replay_cmd = app.add_subcommand(
      "replay", "Feed one live side a recording's inputs and compare its outputs with the recorded ones");
  replay_cmd->add_option("file", replay.file, "Recording (bedsim run --record FILE)")->required()->check(CLI::ExistingFile);
  replay_cmd->add_option("--side", replay.side, "The side to run live: dem or fluid")
      ->check(CLI::IsMember({"dem", "fluid"}));
  replay_cmd->add_flag("--list", replay.list, "Summarise the recording; start nothing");
  replay_cmd->add_option("--tolerance", replay.tolerance,
                         "Relative tolerance against each field's largest magnitude (default 0: bit for bit)");
  replay_cmd->add_option("--set", replay.sets, "Override a key of the recorded case, KEY=VALUE");
  replay_cmd->add_option("--out", replay.out_dir, "Where the live side writes (default a new /tmp directory)");
  replay_cmd->add_option("--case-dir", replay.case_dir,
                         "Directory the recorded case's relative paths refer to (default the recorded one)");
  replay_cmd->add_option("--threads", replay.threads, "DEM threads (default the recorded case's)")
      ->check(CLI::PositiveNumber);

  bedsim::orch::SweepOptions sweep;
  CLI::App* sweep_cmd = app.add_subcommand(
      "sweep", "Run a case at several values of some of its keys (one at a time, or --grid), then plot");
  sweep_cmd->add_option("case", sweep.base.case_file, "Case file (TOML)")->required()->check(CLI::ExistingFile);
  sweep_cmd->add_option("--vary", sweep.varies,
                        "KEY=V1,V2,... (TOML values; KEY1+KEY2=... sets both to each value)")
      ->required();
  sweep_cmd->add_flag("--grid", sweep.grid, "Run every combination of the --vary values (default: one key at a time)");
  sweep_cmd->add_option("--out", sweep.base.out_dir, "Sweep directory (default runs/<case name>-sweep)");
  sweep_cmd->add_option("--fluid", sweep.base.fluid, "Fluid backend: openfoam, builtin, prescribed or none")
      ->check(CLI::IsMember({"openfoam", "builtin", "prescribed", "none"}));
  sweep_cmd->add_option("--set", sweep.base.sets, "Override a case key in every point, KEY=VALUE");
  sweep_cmd->add_option("--end-time", sweep.base.end_time, "Simulated end time of every point, s");
  sweep_cmd->add_option("--threads", sweep.base.threads, "DEM threads")->check(CLI::PositiveNumber);
  sweep_cmd->add_option("--from", sweep.base.from,
                        "Start every point from this run's latest checkpoint (RUN) or from a "
                        "checkpoint directory (RUN/checkpoints/NAME)")
      ->check(CLI::ExistingDirectory);
  sweep_cmd->add_flag("--force", sweep.force, "Replace a different sweep (or anything else) in --out");
  bool sweep_no_plot = false;
  sweep_cmd->add_flag("--no-plot", sweep_no_plot, "Do not plot at the end");
  AccuracyOptions sweep_accuracy;
  sweep_accuracy.add_to(sweep_cmd, "The point (directory name) whose values are the reference "
                                   "(default the costliest)");

  std::vector<std::string> plot_dirs;
  std::string plot_out;
  CLI::App* plot_cmd = app.add_subcommand("plot", "PNG charts of a run (several runs, or a sweep: overlaid)");
  plot_cmd->add_option("dirs", plot_dirs, "Run directories")->required()->check(CLI::ExistingDirectory);
  plot_cmd->add_option("--out", plot_out, "Where to write the PNG files (default RUN/plots)");
  std::string plot_times, plot_experiment;
  bool plot_no_images = false;
  plot_cmd->add_option("--times", plot_times,
                       "Snapshot times for the profiles and bed images, s: T1,T2,... (default every "
                       "snapshot, at most 6)");
  plot_cmd->add_option("--experiment", plot_experiment,
                       "CSV of time (s) and temperature (K): the deviation of the surface mean "
                       "temperature from it (MODEL.md 7.1)")
      ->check(CLI::ExistingFile);
  plot_cmd->add_flag("--no-images", plot_no_images, "Skip the bed images");
  AccuracyOptions plot_accuracy;
  plot_accuracy.add_to(plot_cmd, "The run (directory name; a sweep: point directory) whose values "
                                 "are the reference (default the costliest run)");

  bool markdown = false;
  std::string curve_dir;
  CLI::App* keys_cmd =
      app.add_subcommand("keys", "List bedsim's own case keys; or make CURVE keys (--curve DIR)");
  keys_cmd->add_flag("--markdown", markdown, "As a Markdown table");
  keys_cmd->add_option("--curve", curve_dir,
                       "Make CURVE key pairs for the hub, the DEM and the fluid in DIR (for "
                       "bedsim run --keys DIR)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (*run_cmd) return bedsim::orch::run_command(run);
  if (*check_cmd) return bedsim::orch::check_command(run);
  if (*resume_cmd) {
    return bedsim::orch::resume_command(resume_dir, resume_end, resume_threads, resume_transport);
  }
  if (*replay_cmd) return bedsim::orch::replay_command(replay);
  if (*sweep_cmd) {
    sweep.plot = !sweep_no_plot;
    sweep.plot_args = sweep_accuracy.args();
    return bedsim::orch::sweep_command(sweep);
  }
  if (*plot_cmd) {
    std::vector<std::string> command = {"/usr/bin/python3", bedsim::orch::executable_dir() + "/bedsim_plot.py"};
    command.insert(command.end(), plot_dirs.begin(), plot_dirs.end());
    for (const auto& [flag, value] : {std::pair<const char*, std::string*>{"--out", &plot_out},
                                      {"--times", &plot_times},
                                      {"--experiment", &plot_experiment}}) {
      if (!value->empty()) command.insert(command.end(), {flag, *value});
    }
    if (plot_no_images) command.push_back("--no-images");
    const std::vector<std::string> accuracy = plot_accuracy.args();
    command.insert(command.end(), accuracy.begin(), accuracy.end());
    std::vector<char*> args;
    for (std::string& a : command) args.push_back(a.data());
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    std::cerr << "bedsim plot: cannot run /usr/bin/python3 (install python3-matplotlib: scripts/setup)\n";
    return 2;
  }
  if (*keys_cmd) {
    if (!curve_dir.empty()) return bedsim::orch::make_curve_keys(curve_dir);
    if (markdown) {
      std::cout << bedsim::config::markdown(bedsim::orch::orchestrator_keys(), "Orchestrator keys (bedsim)");
    } else {
      for (const auto& k : bedsim::orch::orchestrator_keys()) {
        std::cout << k.path << "  [" << k.type << ", " << k.unit << ", default " << k.default_value
                  << "]  " << k.description << "\n";
      }
    }
  }
  return 0;
}
