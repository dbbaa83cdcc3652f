// `bedsim-dem check CASE`: validates the DEM sections of a case and reports the numerical
// limits that depend on them (io/limits.hpp, docs/stability.md), without running anything.
#pragma once

#include <string>

#include "io/limits.hpp"

namespace bedsim::dem {

/// The check command: prints a report (text or JSON); returns 0, or 2 when the case is invalid
/// or beyond a hard limit (force: hard limits are reported as forced warnings, and pass).
int check_command(const std::string& case_file, bool json, bool force = false);

}  // namespace bedsim::dem
