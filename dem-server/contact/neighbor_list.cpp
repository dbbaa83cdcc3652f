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

NeighborList::Grid NeighborList::grid(const std::vector<double>& radius, double skin, const Vec3& lo,
                                      const Vec3& hi) {
  double r_max = 0.0;
  for (double r : radius) r_max = std::max(r_max, r);
  const double h = std::max(2.0 * r_max + skin, 1e-12);
  const double inv_h = 1.0 / h;
  Grid g;
  g.lo = lo;
  for (int d = 0; d < 3; ++d) {
    const double extent = std::max(hi[d] - lo[d], h);
    // Cap the grid so a huge, sparse domain does not allocate an enormous cell array.
    const double cells = std::min(std::floor(extent * inv_h), 1024.0);
    g.dims[d] = static_cast<std::uint32_t>(std::max(cells, 1.0));
    g.inv_h[d] = 1.0 / std::max((hi[d] - lo[d]) / g.dims[d], h);
  }
  return g;
}

std::uint32_t NeighborList::Grid::cell(const Vec3& x) const {
  const std::uint32_t cx = cell_coordinate(x.x(), lo.x(), inv_h[0], dims[0]);
  const std::uint32_t cy = cell_coordinate(x.y(), lo.y(), inv_h[1], dims[1]);
  const std::uint32_t cz = cell_coordinate(x.z(), lo.z(), inv_h[2], dims[2]);
  return cx + dims[0] * (cy + dims[1] * cz);
}

void NeighborList::build(const std::vector<Vec3>& x, const std::vector<double>& radius,
                         double skin, const Vec3& lo, const Vec3& hi) {
  const std::size_t n = x.size();
  if (radius.size() != n) throw std::invalid_argument("NeighborList: radius/x size mismatch");
  skin_ = skin;
  x_ref_ = x;
  ++builds_;
  const Grid g = grid(radius, skin, lo, hi);
  const std::uint32_t* dims = g.dims;
  const std::size_t n_cells = static_cast<std::size_t>(dims[0]) * dims[1] * dims[2];

  // Counting sort of particles into cells (ascending particle index within each cell).
  particle_cell_.resize(n);
  cell_start_.assign(n_cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t c = g.cell(x[i]);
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

  // One pass: each chunk of particles lists its pairs into its own buffer (kept from build to
  // build), each particle's partners sorted by index; then the buffers are copied in chunk
  // order. (A count pass and a fill pass, each visiting every candidate, made the fluidizing
  // bed's rebuilds 1.34x as long: docs/performance.md, "The list built in one pass".)
  const auto visit = [&](std::size_t i, Chunk& out) {
    const std::uint32_t c = particle_cell_[i];
    const std::uint32_t cx = c % dims[0];
    const std::uint32_t cy = (c / dims[0]) % dims[1];
    const std::uint32_t cz = c / (dims[0] * dims[1]);
    const Vec3 xi = x[i];
    const double ri = radius[i];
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
          // A cell's particles ascend: those up to i are skipped in one run.
          std::uint32_t k = cell_start_[cell];
          const std::uint32_t k_end = cell_start_[cell + 1];
          while (k < k_end && cell_particles_[k] <= i) ++k;
          if (k == k_end) continue;
          if (out.j.size() < out.used + (k_end - k)) out.j.resize(2 * (out.used + (k_end - k)));
          std::uint32_t* at = out.j.data();
          std::size_t used = out.used;
          for (; k < k_end; ++k) {
            const std::uint32_t j = cell_particles_[k];
            const double reach = ri + radius[j] + skin;
            at[used] = j;  // kept only if within reach (no branch on it)
            used += (xi - x[j]).squaredNorm() < reach * reach ? 1 : 0;
          }
          out.used = used;
        }
      }
    }
  };
  const std::size_t chunks = (n + kChunk - 1) / kChunk;
  if (chunks_.size() < chunks) chunks_.resize(chunks);
  offset_.assign(n + 1, 0);
#pragma omp parallel for schedule(dynamic, 1) if (n > 2048)
  for (std::size_t c = 0; c < chunks; ++c) {
    Chunk& out = chunks_[c];
    out.used = 0;
    const std::size_t last = std::min(n, (c + 1) * kChunk);
    for (std::size_t i = c * kChunk; i < last; ++i) {
      const std::size_t first = out.used;
      visit(i, out);
      std::sort(out.j.begin() + static_cast<std::ptrdiff_t>(first),
                out.j.begin() + static_cast<std::ptrdiff_t>(out.used));
      offset_[i + 1] = static_cast<std::uint32_t>(out.used - first);
    }
  }
  for (std::size_t i = 0; i < n; ++i) offset_[i + 1] += offset_[i];
  second_.resize(offset_[n]);
#pragma omp parallel for schedule(static) if (n > 2048)
  for (std::size_t c = 0; c < chunks; ++c) {
    const Chunk& out = chunks_[c];
    std::copy(out.j.begin(), out.j.begin() + static_cast<std::ptrdiff_t>(out.used),
              second_.begin() + offset_[c * kChunk]);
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

std::vector<std::uint32_t> NeighborList::spatial_order(const std::vector<Vec3>& x,
                                                       const std::vector<double>& radius,
                                                       double skin, const Vec3& lo,
                                                       const Vec3& hi) {
  const std::size_t n = x.size();
  if (radius.size() != n) throw std::invalid_argument("NeighborList: radius/x size mismatch");
  const Grid g = grid(radius, skin, lo, hi);
  const std::size_t n_cells = static_cast<std::size_t>(g.dims[0]) * g.dims[1] * g.dims[2];
  // A counting sort by cell, ascending index within a cell: z slabs, then y rows, then x.
  std::vector<std::uint32_t> cell(n), start(n_cells + 1, 0), order(n);
  for (std::size_t i = 0; i < n; ++i) {
    cell[i] = g.cell(x[i]);
    ++start[cell[i] + 1];
  }
  for (std::size_t c = 0; c < n_cells; ++c) start[c + 1] += start[c];
  for (std::size_t i = 0; i < n; ++i) order[start[cell[i]]++] = static_cast<std::uint32_t>(i);
  return order;
}

void NeighborList::permute(const std::vector<std::uint32_t>& order,
                           std::vector<std::uint32_t>& from, std::vector<std::uint8_t>& swapped) {
  const std::size_t n = particle_count();
  if (order.size() != n) throw std::invalid_argument("NeighborList::permute: order of the wrong size");
  std::vector<std::uint32_t> rank(n);
  for (std::size_t k = 0; k < n; ++k) rank[order[k]] = static_cast<std::uint32_t>(k);
  const std::size_t pairs = second_.size();
  // Each pair goes under the lower of its two new indices; a pair whose order turns is swapped.
  std::vector<std::uint32_t> offset(n + 1, 0);
  for (std::size_t p = 0; p < pairs; ++p) {
    ++offset[std::min(rank[first_[p]], rank[second_[p]]) + 1];
  }
  for (std::size_t i = 0; i < n; ++i) offset[i + 1] += offset[i];
  std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> entry(pairs);  // (partner, old pair)
  for (std::size_t p = 0; p < pairs; ++p) {
    const std::uint32_t a = rank[first_[p]], b = rank[second_[p]];
    entry[fill[std::min(a, b)]++] = {std::max(a, b), static_cast<std::uint32_t>(p)};
  }
  from.resize(pairs);
  swapped.resize(pairs);
  std::vector<std::uint32_t> second(pairs);
  for (std::size_t i = 0; i < n; ++i) {
    std::sort(entry.begin() + offset[i], entry.begin() + offset[i + 1]);
    for (std::uint32_t q = offset[i]; q < offset[i + 1]; ++q) {
      second[q] = entry[q].first;
      from[q] = entry[q].second;
      swapped[q] = rank[first_[entry[q].second]] != i ? 1 : 0;
    }
  }
  std::vector<Vec3> x_ref(n);
  for (std::size_t k = 0; k < n; ++k) x_ref[k] = x_ref_[order[k]];
  offset_ = std::move(offset);
  second_ = std::move(second);
  x_ref_ = std::move(x_ref);
  finish();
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
