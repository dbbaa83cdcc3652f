#include "coupling/fluid_mesh.hpp"

#include <fmt/format.h>

namespace bedsim::dem {

std::string FluidMesh::validate() const {
  if (volumes.size() != cell_count) {
    return fmt::format("{} cell volumes for {} cells", volumes.size(), cell_count);
  }
  if (centres.size() != cell_count) {
    return fmt::format("{} cell centres for {} cells", centres.size(), cell_count);
  }
  for (std::size_t c = 0; c < cell_count; ++c) {
    if (!(volumes[c] > 0.0)) return fmt::format("cell {} has volume {}", c, volumes[c]);
  }
  if (cell_count == 0) return "";
  const std::uint64_t voxels =
      static_cast<std::uint64_t>(lattice_dims[0]) * lattice_dims[1] * lattice_dims[2];
  if (voxels == 0 || lattice_cell.size() != voxels) {
    return fmt::format("lattice of {} x {} x {} voxels holds {} entries", lattice_dims[0],
                       lattice_dims[1], lattice_dims[2], lattice_cell.size());
  }
  if (!(lattice_spacing.minCoeff() > 0.0)) return "lattice spacing must be positive";
  for (std::int32_t c : lattice_cell) {
    if (c < -1 || c >= static_cast<std::int64_t>(cell_count)) {
      return fmt::format("lattice names cell {} of {}", c, cell_count);
    }
  }
  return "";
}

}  // namespace bedsim::dem
