// bedsim sweep: one case run at several values of some of its keys (docs/sweep.md).
//
//   bedsim sweep CASE --vary KEY[+KEY...]=V1,V2,... [--vary ...] [--grid] [--out DIR]
//                [--fluid B] [--set KEY=VALUE]... [--end-time T] [--threads N] [--force]
//
// Each point is a `bedsim run` (a child process) into DIR/<point>/. By default the keys are
// varied one at a time about the case (MODEL.md 7.2: "one varied at a time, others as above"),
// and a point whose resolved case is the case itself is the shared run DIR/base. With --grid
// every combination is run. Keys joined by '+' take the same value together (an inlet
// temperature and the bottom wall's). Running the same command again continues the sweep:
// finished points are kept, interrupted ones resumed from their checkpoint. At the end the
// points are plotted, overlaid per varied key (bedsim plot DIR).
#pragma once

#include <string>
#include <vector>

#include "coupled_run.hpp"

namespace bedsim::orch {

/// One --vary: keys that take the same values, and the values (TOML, as for --set).
struct Variation {
  std::vector<std::string> keys;
  std::vector<std::string> values;
};

/// Parses "KEY[+KEY...]=V1,V2,...". Values are split at commas outside quotes and brackets,
/// so `[1, 2]` and `"a,b"` are single values. Throws std::invalid_argument naming the problem.
Variation parse_variation(const std::string& text);

/// A name for a directory from a value: quotes dropped, characters other than letters, digits
/// and ".-+" replaced by '_'.
std::string value_slug(const std::string& value);

struct SweepOptions {
  RunOptions base;                  // case, --set, --fluid, --end-time, --threads, --out
  std::vector<std::string> varies;  // --vary, as given
  bool grid = false;                // --grid: every combination instead of one at a time
  bool force = false;               // --force: replace a different sweep in --out
  bool plot = true;                 // plot the points at the end
  /// Extra arguments of the final plot (--measures, --reference, --reference-value: the
  /// speed-accuracy chart); not part of what the sweep is (sweep.json).
  std::vector<std::string> plot_args;
};

/// `bedsim sweep`: returns 0 when every point is done, 130 when interrupted (the same command
/// continues), 3 when a point failed (the others are run), 2 for bad input (nothing is run).
int sweep_command(const SweepOptions& options);

}  // namespace bedsim::orch
