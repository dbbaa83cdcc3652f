// The box grid of a structured-grid backend's table ([fluid.prescribed], [fluid.builtin]):
// `lo` and `hi` (m, hi > lo in every component) and `cells` (three whole numbers, 1 to 1e5
// each, at most 5e7 in all). Errors name the file and the key (config::CaseError).
#pragma once

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <optional>

#include "bedsim/config/reader.hpp"

namespace bedsim::fluid {

struct BoxGrid {
  std::array<double, 3> lo{}, hi{};
  std::array<int, 3> cells{1, 1, 1};
};

/// Reads lo, hi and cells from `r`; `default_cells` when the key may be left out.
inline BoxGrid read_box_grid(const config::Reader& r,
                             std::optional<std::array<double, 3>> default_cells = std::nullopt) {
  BoxGrid g;
  g.lo = r.vector3("lo");
  g.hi = r.vector3("hi");
  for (int d = 0; d < 3; ++d) {
    if (!(g.hi[d] > g.lo[d])) {
      r.fail("hi", fmt::format("must exceed lo in every component (component {}: hi {} m, lo {} m)",
                               "xyz"[d], g.hi[d], g.lo[d]));
    }
  }
  const auto cells = default_cells ? r.vector3("cells", *default_cells) : r.vector3("cells");
  double total = 1.0;
  for (int d = 0; d < 3; ++d) {
    if (cells[d] < 1.0 || cells[d] != std::floor(cells[d]) || cells[d] > 100000.0) {
      r.fail("cells", fmt::format("expected three whole numbers from 1 to 100000, found {}", cells[d]));
    }
    g.cells[d] = static_cast<int>(cells[d]);
    total *= cells[d];
  }
  if (total > 5e7) r.fail("cells", "more than 5e7 cells: choose a coarser grid");
  return g;
}

}  // namespace bedsim::fluid
