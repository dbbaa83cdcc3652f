#include "coupling/fluid_mesh.hpp"

#include <cmath>

#include <fmt/format.h>

namespace bedsim::dem {

std::int32_t FluidMesh::walk(std::int32_t c, const Vec3& x) const {
  // Each step crosses into the neighbour across the face x lies farthest beyond. On a mesh of
  // convex cells the walk ends in the cell holding x within a few steps of a start within a
  // voxel; the cap only guards against a cycle on warped faces (then the last cell is taken).
  for (int step = 0; step < 64; ++step) {
    const std::size_t cell = static_cast<std::size_t>(c);
    const std::size_t end = face_offset[cell + 1];
    std::size_t beyond = end;
    double farthest = 0.0;
    for (std::size_t f = face_offset[cell]; f < end; ++f) {
      const double* q = &face_plane[4 * f];
      const double s = q[0] * x.x() + q[1] * x.y() + q[2] * x.z() - q[3];
      if (s > farthest) {
        farthest = s;
        beyond = f;
      }
    }
    if (beyond == end) return c;
    c = face_neighbour[beyond];
    if (c < 0) return -1;
  }
  return c;
}

std::int32_t FluidMesh::neighbour_voxel_cell(const Vec3& x) const {
  // x in a voxel whose centre is outside the mesh (beside a curved or faceted boundary), or
  // outside the lattice: start from a neighbouring voxel's cell, if any (fixed order).
  const Vec3 r = (x - lattice_origin).cwiseQuotient(lattice_spacing);
  std::int64_t base[3] = {0, 0, 0};
  for (int d = 0; d < 3; ++d) {
    const double v = std::floor(r[d]);
    if (!(v >= -1.0 && v <= static_cast<double>(lattice_dims[d]))) return -1;
    base[d] = static_cast<std::int64_t>(v);
  }
  for (int dk = -1; dk <= 1; ++dk) {
    for (int dj = -1; dj <= 1; ++dj) {
      for (int di = -1; di <= 1; ++di) {
        const std::int64_t i = base[0] + di, j = base[1] + dj, k = base[2] + dk;
        if (i < 0 || j < 0 || k < 0 || i >= lattice_dims[0] || j >= lattice_dims[1] ||
            k >= lattice_dims[2]) {
          continue;
        }
        const std::int32_t c = lattice_cell[static_cast<std::size_t>(
            i + static_cast<std::int64_t>(lattice_dims[0]) *
                    (j + static_cast<std::int64_t>(lattice_dims[1]) * k))];
        if (c >= 0) return c;
      }
    }
  }
  return -1;
}

std::vector<double> FluidMesh::voidage_volumes() const {
  if (has_faces()) return volumes;
  std::vector<std::uint64_t> voxels(cell_count, 0);
  for (std::int32_t c : lattice_cell) {
    if (c >= 0 && static_cast<std::size_t>(c) < cell_count) ++voxels[static_cast<std::size_t>(c)];
  }
  const double voxel = lattice_spacing.x() * lattice_spacing.y() * lattice_spacing.z();
  std::vector<double> v(volumes);
  for (std::size_t c = 0; c < cell_count && c < v.size(); ++c) {
    const double sampled = static_cast<double>(voxels[c]) * voxel;
    if (voxels[c] > 0 && std::abs(sampled - volumes[c]) > 1e-9 * volumes[c]) v[c] = sampled;
  }
  return v;
}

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
  if (!has_faces()) return "";
  if (face_offset.size() != cell_count + 1 || face_offset[0] != 0) {
    return fmt::format("face offsets: {} values for {} cells (cell_count + 1, from 0)",
                       face_offset.size(), cell_count);
  }
  for (std::size_t c = 0; c < cell_count; ++c) {
    if (face_offset[c + 1] <= face_offset[c]) {
      return fmt::format("face offsets of cell {}: [{}, {}) holds no face", c, face_offset[c],
                         face_offset[c + 1]);
    }
  }
  const std::uint64_t faces = face_offset[cell_count];
  if (face_plane.size() != 4 * faces || face_neighbour.size() != faces) {
    return fmt::format("{} faces with {} plane values (4 each) and {} neighbours", faces,
                       face_plane.size(), face_neighbour.size());
  }
  for (std::size_t f = 0; f < faces; ++f) {
    const double* q = &face_plane[4 * f];
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    if (!(std::abs(n - 1.0) < 1e-6) || !std::isfinite(q[3])) {
      return fmt::format("face {}: normal of length {} or offset {} (a unit normal and a finite "
                         "offset expected)", f, n, q[3]);
    }
    const std::int32_t c = face_neighbour[f];
    if (c < -1 || c >= static_cast<std::int64_t>(cell_count)) {
      return fmt::format("face {} names neighbour cell {} of {}", f, c, cell_count);
    }
  }
  return "";
}

}  // namespace bedsim::dem
