#include "contact/neighbor_list.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace bedsim::dem {

namespace {

std::uint32_t cell_coordinate(double x, double lo, double inv_h, std::uint32_t n) {
  const double c = std::floor((x - lo) * inv_h);
  if (!(c > 0.0)) return 0;  // also NaN
  if (c >= static_cast<double>(n - 1)) return n - 1;
  return static_cast<std::uint32_t>(c);
}

}  // namespace

void NeighborList::build(const std::vector<Vec3>& x, const std::vector<double>& radius,
                         double skin, const Vec3& lo, const Vec3& hi) {
  const std::size_t n = x.size();
  if (radius.size() != n) throw std::invalid_argument("NeighborList: radius/x size mismatch");
  skin_ = skin;
  x_ref_ = x;
  ++builds_;
  double r_max = 0.0;
  for (double r : radius) r_max = std::max(r_max, r);
  const double h = std::max(2.0 * r_max + skin, 1e-12);
  const double inv_h = 1.0 / h;
  std::uint32_t dims[3];
  for (int d = 0; d < 3; ++d) {
    const double extent = std::max(hi[d] - lo[d], h);
    // Cap the grid so a huge, sparse domain does not allocate an enormous cell array.
    const double cells = std::min(std::floor(extent * inv_h), 1024.0);
    dims[d] = static_cast<std::uint32_t>(std::max(cells, 1.0));
  }
  const double hx[3] = {std::max((hi[0] - lo[0]) / dims[0], h),
                        std::max((hi[1] - lo[1]) / dims[1], h),
                        std::max((hi[2] - lo[2]) / dims[2], h)};
  const std::size_t n_cells = static_cast<std::size_t>(dims[0]) * dims[1] * dims[2];

  // Counting sort of particles into cells (ascending particle index within each cell).
  particle_cell_.resize(n);
  cell_start_.assign(n_cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t cx = cell_coordinate(x[i].x(), lo.x(), 1.0 / hx[0], dims[0]);
    const std::uint32_t cy = cell_coordinate(x[i].y(), lo.y(), 1.0 / hx[1], dims[1]);
    const std::uint32_t cz = cell_coordinate(x[i].z(), lo.z(), 1.0 / hx[2], dims[2]);
    const std::uint32_t c = cx + dims[0] * (cy + dims[1] * cz);
    particle_cell_[i] = c;
    ++cell_start_[c + 1];
  }
  for (std::size_t c = 0; c < n_cells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_particles_.resize(n);
  {
    std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) {
      cell_particles_[fill[particle_cell_[i]]++] = static_cast<std::uint32_t>(i);
    }
  }

  // Two passes over particles: count, then fill; each particle's partners sorted by index.
  offset_.assign(n + 1, 0);
  auto visit = [&](std::size_t i, auto&& emit) {
    const std::uint32_t c = particle_cell_[i];
    const std::uint32_t cx = c % dims[0];
    const std::uint32_t cy = (c / dims[0]) % dims[1];
    const std::uint32_t cz = c / (dims[0] * dims[1]);
    for (int dz = -1; dz <= 1; ++dz) {
      const long z = static_cast<long>(cz) + dz;
      if (z < 0 || z >= static_cast<long>(dims[2])) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        const long y = static_cast<long>(cy) + dy;
        if (y < 0 || y >= static_cast<long>(dims[1])) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const long xx = static_cast<long>(cx) + dx;
          if (xx < 0 || xx >= static_cast<long>(dims[0])) continue;
          const std::size_t cell =
              static_cast<std::size_t>(xx + static_cast<long>(dims[0]) *
                                                (y + static_cast<long>(dims[1]) * z));
          for (std::uint32_t k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
            const std::uint32_t j = cell_particles_[k];
            if (j <= i) continue;
            const double reach = radius[i] + radius[j] + skin;
            if ((x[i] - x[j]).squaredNorm() < reach * reach) emit(j);
          }
        }
      }
    }
  };
#pragma omp parallel for schedule(dynamic, 256) if (n > 2048)
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t count = 0;
    visit(i, [&](std::uint32_t) { ++count; });
    offset_[i + 1] = count;
  }
  for (std::size_t i = 0; i < n; ++i) offset_[i + 1] += offset_[i];
  second_.resize(offset_[n]);
#pragma omp parallel for schedule(dynamic, 256) if (n > 2048)
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t pos = offset_[i];
    visit(i, [&](std::uint32_t j) { second_[pos++] = j; });
    std::sort(second_.begin() + offset_[i], second_.begin() + offset_[i + 1]);
  }
  finish();
}

void NeighborList::finish() {
  const std::size_t n = offset_.empty() ? 0 : offset_.size() - 1;
  const std::size_t pairs = second_.size();
  first_.resize(pairs);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t p = offset_[i]; p < offset_[i + 1]; ++p) {
      first_[p] = static_cast<std::uint32_t>(i);
    }
  }
  // Reverse index: for each particle the pairs where it is second, in ascending first index
  // (pairs are visited in ascending p, which is ascending first index).
  rev_offset_.assign(n + 1, 0);
  for (std::size_t p = 0; p < pairs; ++p) ++rev_offset_[second_[p] + 1];
  for (std::size_t i = 0; i < n; ++i) rev_offset_[i + 1] += rev_offset_[i];
  rev_pair_.resize(pairs);
  std::vector<std::uint32_t> fill(rev_offset_.begin(), rev_offset_.end() - 1);
  for (std::size_t p = 0; p < pairs; ++p) {
    rev_pair_[fill[second_[p]]++] = static_cast<std::uint32_t>(p);
  }
}

bool NeighborList::needs_rebuild(const std::vector<Vec3>& x) const {
  if (builds_ == 0 || x.size() != x_ref_.size() || offset_.size() != x.size() + 1) return true;
  const double limit2 = 0.25 * skin_ * skin_;
  const std::size_t n = x.size();
  (void)limit2;
  int moved = 0;
#pragma omp parallel for schedule(static) reduction(| : moved) if (n > 2048)
  for (std::size_t i = 0; i < n; ++i) {
    if (moved_too_far(i, x[i])) moved = 1;
  }
  return moved != 0;
}

void NeighborList::restore(std::vector<std::uint32_t> offset, std::vector<std::uint32_t> second,
                           std::vector<Vec3> x_ref, double skin, std::uint64_t builds) {
  offset_ = std::move(offset);
  second_ = std::move(second);
  x_ref_ = std::move(x_ref);
  skin_ = skin;
  builds_ = builds;
  finish();
}

}  // namespace bedsim::dem
