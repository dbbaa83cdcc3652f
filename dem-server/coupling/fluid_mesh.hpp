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

  // The cells' faces (optional; empty: the lattice alone places points). Face f of cell c,
  // f in [face_offset[c], face_offset[c + 1]), is the plane n . x = d, n = face_plane[4f..4f+2]
  // the unit normal out of c, d = face_plane[4f + 3]; face_neighbour[f] is the cell across it,
  // -1 on the domain's boundary.
  std::vector<std::uint64_t> face_offset;
  std::vector<double> face_plane;
  std::vector<std::int32_t> face_neighbour;

  bool has_faces() const { return !face_offset.empty(); }

  /// The voxel's cell at x: -1 outside the lattice or where the voxel's centre is outside the
  /// mesh.
  std::int32_t lattice_cell_of(const Vec3& x) const {
    const Vec3 r = (x - lattice_origin).cwiseQuotient(lattice_spacing);
    if (!(r.x() >= 0.0 && r.y() >= 0.0 && r.z() >= 0.0)) return -1;
    const auto i = static_cast<std::uint64_t>(r.x());
    const auto j = static_cast<std::uint64_t>(r.y());
    const auto k = static_cast<std::uint64_t>(r.z());
    if (i >= lattice_dims[0] || j >= lattice_dims[1] || k >= lattice_dims[2]) return -1;
    return lattice_cell[i + lattice_dims[0] * (j + lattice_dims[1] * k)];
  }

  /// The fluid cell containing x, or -1 outside the mesh. Without faces: the voxel's cell
  /// (exact to within a voxel). With faces: from the voxel's cell (or, where the voxel's centre
  /// is outside the mesh, a face neighbour voxel's) across the face x lies farthest beyond,
  /// until x is inside every face of the cell; -1 when that face is on the boundary.
  std::int32_t cell_of(const Vec3& x) const {
    if (!has_faces()) return lattice_cell_of(x);
    std::int32_t c = lattice_cell_of(x);
    if (c < 0) c = neighbour_voxel_cell(x);
    if (c < 0) return -1;
    return walk(c, x);
  }

  /// The cell reached from cell `start` by walking towards x (cell_of's walk).
  std::int32_t walk(std::int32_t start, const Vec3& x) const;

  /// The volume each cell takes in the voidage (Eq. 7). With faces (points placed exactly): the
  /// cell's volume. Without: the lattice's voxels that name the cell
  /// times the voxel volume. A point is placed in a cell by the voxel it falls in, so this is
  /// the volume of the region whose sub-particles the cell counts; where the voxels do not tile
  /// a cell (curved cells, or a face that passes through voxel centres: a voxel on the face goes
  /// whole to one side) it differs from the cell's volume, by up to about a voxel's width over
  /// the cell's on each face. Where the voxels tile the cell to round-off (relative 1e-9: a box
  /// grid with whole voxels per cell) and for a cell no voxel names (no sub-particle can be
  /// placed in it), the cell's own volume. docs/coupling.md "Voidage".
  std::vector<double> voidage_volumes() const;

  /// Checks sizes and indices; returns an empty string or what is wrong.
  std::string validate() const;

 private:
  std::int32_t neighbour_voxel_cell(const Vec3& x) const;
};

}  // namespace bedsim::dem
