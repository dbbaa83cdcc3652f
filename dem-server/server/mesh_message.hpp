// The fluid's MeshDescription (proto/coupling.proto) as the DEM's FluidMesh: cells, lattice
// and, where the fluid sends them, the cells' faces. Header only: the DEM server and the tests
// that check a fluid backend's mesh against the DEM's point location use it.
#pragma once

#include "bedsim/wire/message.hpp"
#include "coupling/fluid_mesh.hpp"

namespace bedsim::dem {

inline FluidMesh to_fluid_mesh(const wire::pb::MeshDescription& m) {
  FluidMesh f;
  f.cell_count = m.cell_count();
  f.volumes.assign(m.volumes().begin(), m.volumes().end());
  f.centres.resize(f.cell_count);
  for (std::size_t c = 0;
       c < f.cell_count && 3 * c + 2 < static_cast<std::size_t>(m.centres_size()); ++c) {
    f.centres[c] = Vec3(m.centres(static_cast<int>(3 * c)), m.centres(static_cast<int>(3 * c + 1)),
                        m.centres(static_cast<int>(3 * c + 2)));
  }
  if (m.bounds_min_size() == 3 && m.bounds_max_size() == 3) {
    f.bounds_lo = Vec3(m.bounds_min(0), m.bounds_min(1), m.bounds_min(2));
    f.bounds_hi = Vec3(m.bounds_max(0), m.bounds_max(1), m.bounds_max(2));
  }
  const wire::pb::Lattice& l = m.lattice();
  if (l.origin_size() == 3 && l.spacing_size() == 3 && l.dimensions_size() == 3) {
    f.lattice_origin = Vec3(l.origin(0), l.origin(1), l.origin(2));
    f.lattice_spacing = Vec3(l.spacing(0), l.spacing(1), l.spacing(2));
    f.lattice_dims = {l.dimensions(0), l.dimensions(1), l.dimensions(2)};
  }
  f.lattice_cell.assign(l.cell().begin(), l.cell().end());
  if (m.has_faces()) {
    const wire::pb::CellFaces& faces = m.faces();
    f.face_offset.assign(faces.offset().begin(), faces.offset().end());
    f.face_plane.assign(faces.plane().begin(), faces.plane().end());
    f.face_neighbour.assign(faces.neighbour().begin(), faces.neighbour().end());
  }
  return f;
}

}  // namespace bedsim::dem
