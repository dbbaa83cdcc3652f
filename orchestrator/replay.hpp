// bedsim replay: a recorded run (bedsim run --record FILE) played against one live side.
//
//   bedsim replay FILE --list
//   bedsim replay FILE --side dem|fluid [--tolerance T] [--set KEY=VALUE]... [--out DIR]
//
// bedsim binds a hub as in a run and starts the live side only (bedsim-dem, or the fluid
// backend of the recorded case). It sends that side what the recording says it received
// (the other side's messages and bedsim's own Controls, with their paths moved under DIR), in
// the recorded order, and compares every message the live side sends with the recorded one:
// decoded values, field by field, bit for bit (tolerance 0) or within a relative tolerance.
// The first divergence is reported with the record, the coupling step, the message, the
// field, the cell and both values (docs/recording.md, "Replay").
#pragma once

#include <string>
#include <vector>

namespace bedsim::orch {

struct ReplayOptions {
  std::string file;
  std::string side;               // "dem" or "fluid"; empty with list
  bool list = false;              // --list: summarise the recording, start nothing
  double tolerance = 0.0;         // relative, against the field's largest magnitude; 0: bit for bit
  std::vector<std::string> sets;  // --set KEY=VALUE applied to the recorded case
  std::string out_dir;            // where the live side writes (default: a fresh /tmp directory)
  std::string case_dir;           // where the recorded case's relative paths point (OpenFOAM template)
  int threads = 0;                // DEM threads (0: the recorded case's)
};

/// Returns 0 when every compared message agrees, 1 at a divergence, 2 for bad input (file,
/// version, options), 3 when the live side fails.
int replay_command(const ReplayOptions& options);

}  // namespace bedsim::orch
