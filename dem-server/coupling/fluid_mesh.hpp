// The fluid mesh as the DEM sees it: cell volumes and centres, and the cell-lookup lattice
// (a uniform voxel grid over the fluid domain whose voxels hold the index of the fluid cell
// containing their centre, or -1), which maps any point to a fluid cell in O(1) whatever the
// mesh (DESIGN.md, wire protocol). Filled from the MeshDescription message by the server.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "engine/math.hpp"

namespace bedsim::dem {

struct FluidMesh {
  std::size_t cell_count = 0;
  std::vector<double> volumes;  // m^3
  std::vector<Vec3> centres;    // m
  Vec3 bounds_lo = Vec3::Zero(), bounds_hi = Vec3::Zero();
  Vec3 lattice_origin = Vec3::Zero();
  Vec3 lattice_spacing = Vec3::Ones();
  std::array<std::uint32_t, 3> lattice_dims = {0, 0, 0};
  std::vector<std::int32_t> lattice_cell;  // nx ny nz, index i + nx (j + ny k)

  /// The fluid cell containing x, or -1 outside the mesh (or outside the lattice).
  std::int32_t cell_of(const Vec3& x) const {
    const Vec3 r = (x - lattice_origin).cwiseQuotient(lattice_spacing);
    if (!(r.x() >= 0.0 && r.y() >= 0.0 && r.z() >= 0.0)) return -1;
    const auto i = static_cast<std::uint64_t>(r.x());
    const auto j = static_cast<std::uint64_t>(r.y());
    const auto k = static_cast<std::uint64_t>(r.z());
    if (i >= lattice_dims[0] || j >= lattice_dims[1] || k >= lattice_dims[2]) return -1;
    return lattice_cell[i + lattice_dims[0] * (j + lattice_dims[1] * k)];
  }

  /// Checks sizes and indices; returns an empty string or what is wrong.
  std::string validate() const;
};

}  // namespace bedsim::dem
