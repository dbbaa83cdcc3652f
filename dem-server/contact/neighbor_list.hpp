// Broad phase: a uniform cell grid over bounding spheres and a Verlet half list with a skin.
//
// The list holds every pair (i, j), i < j, whose bounding spheres come closer than the skin
// when it is built. It stays valid while no particle has moved more than half the skin since
// (the caller checks needs_rebuild). Pairs are stored in CSR form by i, sorted by j, with a
// reverse index (pairs where a particle is the second member, sorted by i), so per-particle
// sums run in a fixed order whatever the thread count: results are bit-identical across
// thread counts, and unchanged by when the list is rebuilt (pairs not in contact add +0).
#pragma once

#include <cstdint>
#include <vector>

#include "engine/math.hpp"

namespace bedsim::dem {

class NeighborList {
 public:
  /// Builds the list. [in] x: centres (m), radius: bounding radii (m), skin (m),
  /// lo/hi: the grid box (m; particles outside are binned into the boundary cells).
  void build(const std::vector<Vec3>& x, const std::vector<double>& radius, double skin,
             const Vec3& lo, const Vec3& hi);

  /// True when some particle moved more than skin/2 since the last build (or never built, or
  /// the particle count changed).
  bool needs_rebuild(const std::vector<Vec3>& x) const;
  /// True when the list was built for n particles (a rebuild is then only needed if one moved
  /// more than half the skin: moved_too_far).
  bool built_for(std::size_t n) const { return builds_ > 0 && x_ref_.size() == n && offset_.size() == n + 1; }
  /// Particle i at x has moved more than half the skin since the last build (NaN counts too).
  bool moved_too_far(std::size_t i, const Vec3& x) const {
    return !((x - x_ref_[i]).squaredNorm() <= 0.25 * skin_ * skin_);
  }

  std::size_t particle_count() const { return offset_.empty() ? 0 : offset_.size() - 1; }
  std::size_t pair_count() const { return second_.size(); }
  double skin() const { return skin_; }
  std::uint64_t builds() const { return builds_; }

  /// Pairs of particle i as first member: indices [begin(i), end(i)) into second().
  std::uint32_t begin(std::size_t i) const { return offset_[i]; }
  std::uint32_t end(std::size_t i) const { return offset_[i + 1]; }
  const std::vector<std::uint32_t>& first() const { return first_; }
  const std::vector<std::uint32_t>& second() const { return second_; }
  /// Pairs where particle i is the second member: reverse_pairs()[rbegin(i) .. rend(i)).
  std::uint32_t rbegin(std::size_t i) const { return rev_offset_[i]; }
  std::uint32_t rend(std::size_t i) const { return rev_offset_[i + 1]; }
  const std::vector<std::uint32_t>& reverse_pairs() const { return rev_pair_; }

  /// Carries per-pair data from the previous list into the current one: for every pair kept,
  /// new_data[p_new] = old_data[p_old]; new pairs get `fresh`. [in] old list and data.
  template <class T>
  static void transfer(const NeighborList& old_list, const std::vector<T>& old_data,
                       const NeighborList& new_list, std::vector<T>& new_data, const T& fresh);

  /// The particles in the order of the list's grid cells (z slabs, then y rows, then x;
  /// ascending index within a cell): order[k] is the index of the particle to put at k.
  /// Neighbours in space become neighbours in memory. Deterministic (positions only).
  static std::vector<std::uint32_t> spatial_order(const std::vector<Vec3>& x,
                                                  const std::vector<double>& radius, double skin,
                                                  const Vec3& lo, const Vec3& hi);
  /// Renumbers the particles of a built list: particle order[k] becomes k. The pairs stay the
  /// same (each under its lower new index, partners ascending); [out] from[p]: the old index
  /// of new pair p, swapped[p]: 1 where its first and second members traded places.
  void permute(const std::vector<std::uint32_t>& order, std::vector<std::uint32_t>& from,
               std::vector<std::uint8_t>& swapped);

  /// Serialization for checkpoints (the list is part of the state that resume restores).
  const std::vector<Vec3>& reference_positions() const { return x_ref_; }
  void restore(std::vector<std::uint32_t> offset, std::vector<std::uint32_t> second,
               std::vector<Vec3> x_ref, double skin, std::uint64_t builds);
  const std::vector<std::uint32_t>& offsets() const { return offset_; }

 private:
  /// The uniform grid of a build: cells of at least the largest bounding diameter plus the skin.
  struct Grid {
    Vec3 lo = Vec3::Zero();
    std::uint32_t dims[3] = {1, 1, 1};
    double inv_h[3] = {1.0, 1.0, 1.0};
    std::uint32_t cell(const Vec3& x) const;  // x fastest, then y, then z
  };
  static Grid grid(const std::vector<double>& radius, double skin, const Vec3& lo, const Vec3& hi);
  void finish();  // first_ and the reverse index from offset_ / second_

  std::vector<std::uint32_t> offset_;      // N + 1
  std::vector<std::uint32_t> second_;      // pairs
  std::vector<std::uint32_t> first_;       // pairs
  std::vector<std::uint32_t> rev_offset_;  // N + 1
  std::vector<std::uint32_t> rev_pair_;    // pairs
  std::vector<Vec3> x_ref_;                // centres at the last build
  double skin_ = 0.0;
  std::uint64_t builds_ = 0;
  // Grid scratch, kept to avoid allocation per build.
  std::vector<std::uint32_t> cell_start_, cell_particles_, particle_cell_;
  // The partners listed by one chunk of kChunk particles in a build: j[0, used) (j's size is
  // its room, kept from build to build).
  struct Chunk {
    std::vector<std::uint32_t> j;
    std::size_t used = 0;
  };
  static constexpr std::size_t kChunk = 256;
  std::vector<Chunk> chunks_;
};

/// Room for n entries in v: where it lacks it, v is emptied and reallocated with a quarter to
/// spare. A bed in motion lists a few more pairs at one build and fewer at the next; an exact
/// fit would be reallocated (fresh pages, faulted in one by one, on one thread) at every build
/// that set a new high: a sixth of the poured fluidized bed's DEM time (docs/performance.md,
/// "Rebuilds that reallocated").
template <class T>
void reserve_with_spare(std::vector<T>& v, std::size_t n) {
  if (v.capacity() >= n) return;
  v.clear();
  v.reserve(n + n / 4);
}

template <class T>
void NeighborList::transfer(const NeighborList& old_list, const std::vector<T>& old_data,
                            const NeighborList& new_list, std::vector<T>& new_data,
                            const T& fresh) {
  const std::size_t n = new_list.particle_count();
  const std::size_t pairs = new_list.pair_count();
  // Each entry is written once, by the thread of its particle: new_data is the buffer of the
  // build before last (the engine swaps two), and a fill before the copy would pass over all
  // of it once more, on one thread.
  reserve_with_spare(new_data, pairs);
  new_data.resize(pairs, fresh);
  const bool same = old_list.particle_count() == n;
#pragma omp parallel for schedule(static) if (n > 2048)
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t p_old = same ? old_list.begin(i) : 0;
    const std::uint32_t old_end = same ? old_list.end(i) : 0;
    for (std::uint32_t p = new_list.begin(i); p < new_list.end(i); ++p) {
      const std::uint32_t j = new_list.second_[p];
      while (p_old < old_end && old_list.second_[p_old] < j) ++p_old;
      new_data[p] = p_old < old_end && old_list.second_[p_old] == j ? old_data[p_old] : fresh;
    }
  }
}

}  // namespace bedsim::dem
