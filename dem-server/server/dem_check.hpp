// `bedsim-dem check CASE`: validates the DEM sections of a case and reports the numerical
// limits that depend on them (docs/stability.md), without running anything.
#pragma once

#include <string>
#include <vector>

#include "io/case_config.hpp"

namespace bedsim::dem {

/// One limit: the case's value against the limit, with its margin (limit / value for upper
/// limits) and whether it is a hard limit (refused) or advice (warned).
struct LimitReport {
  std::string name;
  std::string key;  // the case key the limit is about, e.g. "dem.dt"
  double value = 0.0;
  double limit = 0.0;
  std::string unit;
  bool hard = false;
  bool violated = false;
  std::string advice;
};

/// The limits of a DEM case: time step against the critical step and the contact time of the
/// lightest particle and stiffest contact (particle-particle, particle-wall); steps per contact.
std::vector<LimitReport> dem_limits(const DemCase& c);

/// The check command: prints a report (text or JSON); returns 0, or 2 when the case is invalid
/// or beyond a hard limit.
int check_command(const std::string& case_file, bool json);

}  // namespace bedsim::dem
