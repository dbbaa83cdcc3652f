// The MeshDescription of a structured box grid (docs/protocol.md), shared by the backends that
// solve on one (bedsim-fluid-prescribed, bedsim-fluid): cell i + nx (j + ny k) is the box
// [lo + h (i, j, k), lo + h (i + 1, j + 1, k + 1)) with h = (hi - lo) / cells; the lookup
// lattice is the grid itself; patches inlet (z = lo), outlet (z = hi) and walls (the sides).
#pragma once

#include <array>
#include <cstdint>

#include "bedsim/wire/message.hpp"

namespace bedsim::fluid {

inline void fill_box_mesh(const std::array<double, 3>& lo, const std::array<double, 3>& hi,
                          const std::array<int, 3>& cells, const std::array<double, 3>& gravity,
                          ::bedsim::coupling::v1::MeshDescription& m) {
  namespace pb = ::bedsim::coupling::v1;
  const int nx = cells[0], ny = cells[1], nz = cells[2];
  const std::size_t n = static_cast<std::size_t>(nx) * ny * nz;
  double h[3];
  for (int d = 0; d < 3; ++d) h[d] = (hi[d] - lo[d]) / cells[d];
  m.set_cell_count(n);
  for (int k = 0; k < nz; ++k) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        m.add_centres(lo[0] + (i + 0.5) * h[0]);
        m.add_centres(lo[1] + (j + 0.5) * h[1]);
        m.add_centres(lo[2] + (k + 0.5) * h[2]);
        m.add_volumes(h[0] * h[1] * h[2]);
      }
    }
  }
  for (int d = 0; d < 3; ++d) {
    m.add_bounds_min(lo[d]);
    m.add_bounds_max(hi[d]);
  }
  pb::Lattice& l = *m.mutable_lattice();
  for (int d = 0; d < 3; ++d) {
    l.add_origin(lo[d]);
    l.add_spacing(h[d]);
    l.add_dimensions(static_cast<std::uint32_t>(cells[d]));
  }
  for (std::size_t c = 0; c < n; ++c) l.add_cell(static_cast<std::int32_t>(c));
  const double ax = hi[0] - lo[0], ay = hi[1] - lo[1], az = hi[2] - lo[2];
  auto patch = [&](const char* name, const char* kind, double area, std::uint64_t faces) {
    pb::Patch& p = *m.add_patches();
    p.set_name(name);
    p.set_kind(kind);
    p.set_area(area);
    p.set_face_count(faces);
  };
  patch("inlet", "inlet", ax * ay, static_cast<std::uint64_t>(nx) * ny);
  patch("outlet", "outlet", ax * ay, static_cast<std::uint64_t>(nx) * ny);
  patch("walls", "wall", 2.0 * (ax + ay) * az, 2ull * (nx + ny) * nz);
  for (int d = 0; d < 3; ++d) m.add_gravity(gravity[d]);
}

}  // namespace bedsim::fluid
