// Verlet neighbour list: the same pairs as a brute-force search, consistent indices, history
// carried across rebuilds.
#include "contact/neighbor_list.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <random>
#include <set>
#include <utility>

namespace bedsim::dem {
namespace {

struct Cloud {
  std::vector<Vec3> x;
  std::vector<double> r;
};

Cloud random_cloud(int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 0.05);
  std::uniform_real_distribution<double> ur(0.001, 0.003);
  Cloud c;
  for (int i = 0; i < n; ++i) {
    c.x.emplace_back(u(rng), u(rng), 2.0 * u(rng));
    c.r.push_back(ur(rng));
  }
  return c;
}

// Scenario: 2000 polydisperse spheres in a box (some outside the grid box), and 6000 (above
// 2048 the list's chunks of particles run in parallel), on one thread and on two; the list
// holds exactly the pairs a brute-force O(N^2) search finds within r_i + r_j + skin, and its
// indices are consistent. The list was built before for another cloud, of more particles and
// denser (its chunks' buffers, kept from build to build, then hold other partners).
TEST(NeighborList, MatchesBruteForce) {
  const int threads_before = omp_get_max_threads();
  for (const int count : {2000, 6000}) {
    for (const int threads : {1, 2}) {
      SCOPED_TRACE(testing::Message() << count << " particles, " << threads << " threads");
      omp_set_num_threads(threads);
      Cloud c = random_cloud(count, 7);
      c.x[5] = Vec3(-0.2, 0.0, 0.0);  // outside the grid box
      c.x[6] = Vec3(-0.2, 0.001, 0.0);
      const double skin = 0.0005;
      NeighborList list;
      const Cloud other = random_cloud(count + 700, 8);
      list.build(other.x, other.r, 4.0 * skin, Vec3(0, 0, 0), Vec3(0.05, 0.05, 0.1));
      ASSERT_GT(list.pair_count(), 0u);
      list.build(c.x, c.r, skin, Vec3(0, 0, 0), Vec3(0.05, 0.05, 0.1));
      std::set<std::pair<std::uint32_t, std::uint32_t>> expected, got;
      for (std::uint32_t i = 0; i < c.x.size(); ++i) {
        for (std::uint32_t j = i + 1; j < c.x.size(); ++j) {
          const double reach = c.r[i] + c.r[j] + skin;
          if ((c.x[i] - c.x[j]).squaredNorm() < reach * reach) expected.emplace(i, j);
        }
      }
      for (std::size_t i = 0; i < list.particle_count(); ++i) {
        for (std::uint32_t p = list.begin(i); p < list.end(i); ++p) {
          EXPECT_EQ(list.first()[p], i);
          if (p > list.begin(i)) {
            EXPECT_LT(list.second()[p - 1], list.second()[p]);
          }
          got.emplace(static_cast<std::uint32_t>(i), list.second()[p]);
        }
      }
      EXPECT_EQ(got, expected);
      EXPECT_TRUE(got.count({5, 6}));
      // Reverse index: every pair appears once, under its second member, in ascending first.
      std::size_t reverse_total = 0;
      for (std::size_t j = 0; j < list.particle_count(); ++j) {
        for (std::uint32_t k = list.rbegin(j); k < list.rend(j); ++k) {
          const std::uint32_t p = list.reverse_pairs()[k];
          EXPECT_EQ(list.second()[p], j);
          if (k > list.rbegin(j)) {
            EXPECT_LT(list.first()[list.reverse_pairs()[k - 1]], list.first()[p]);
          }
          ++reverse_total;
        }
      }
      EXPECT_EQ(reverse_total, list.pair_count());
    }
  }
  omp_set_num_threads(threads_before);
}

// Scenario: particles move by less, then by more than half the skin; the rebuild flag follows,
// and per-pair data survive the rebuild for the pairs that remain. The data go into a buffer
// that still holds another list's entries (the engine reuses the one of the build before last):
// every pair of the new list gets its old entry if it was in the old list, and the fresh value
// otherwise, whatever the buffer held; a list of another particle count carries nothing.
TEST(NeighborList, RebuildCriterionAndTransfer) {
  Cloud c = random_cloud(500, 11);
  const double skin = 0.001;
  NeighborList a;
  a.build(c.x, c.r, skin, Vec3::Zero(), Vec3(0.05, 0.05, 0.1));
  EXPECT_FALSE(a.needs_rebuild(c.x));
  std::vector<Vec3> moved = c.x;
  moved[3].x() += 0.49 * skin;
  EXPECT_FALSE(a.needs_rebuild(moved));
  moved[3].x() += 0.02 * skin;
  EXPECT_TRUE(a.needs_rebuild(moved));

  const auto id = [](const NeighborList& l, std::size_t p) {
    return 1000.0 * l.first()[p] + l.second()[p];
  };
  std::vector<double> data(a.pair_count());
  for (std::size_t p = 0; p < data.size(); ++p) data[p] = id(a, p);
  moved[3] = c.x[100] + Vec3(0.5 * c.r[100], 0.0, 0.0);  // 3 leaves its neighbours for 100's
  NeighborList b;
  b.build(moved, c.r, skin, Vec3::Zero(), Vec3(0.05, 0.05, 0.1));
  std::set<std::pair<std::uint32_t, std::uint32_t>> in_a;
  for (std::size_t p = 0; p < a.pair_count(); ++p) in_a.insert({a.first()[p], a.second()[p]});
  for (const std::size_t stale : {std::size_t{0}, b.pair_count() / 2, 2 * b.pair_count()}) {
    std::vector<double> carried(stale, 7.0e9);  // left over from another list
    NeighborList::transfer(a, data, b, carried, -1.0);
    ASSERT_EQ(carried.size(), b.pair_count());
    std::size_t kept = 0, fresh = 0;
    for (std::size_t p = 0; p < carried.size(); ++p) {
      if (in_a.count({b.first()[p], b.second()[p]})) {
        EXPECT_EQ(carried[p], id(b, p)) << "pair " << p << ", buffer of " << stale;
        ++kept;
      } else {
        EXPECT_EQ(carried[p], -1.0) << "pair " << p << ", buffer of " << stale;
        ++fresh;
      }
    }
    EXPECT_GT(kept, a.pair_count() / 2);
    EXPECT_GT(fresh, 0u);  // particle 3 met new neighbours (100 at least)
  }
  // Another particle count: nothing carries over.
  std::vector<Vec3> fewer(moved.begin(), moved.end() - 1);
  std::vector<double> fewer_r(c.r.begin(), c.r.end() - 1);
  NeighborList d;
  d.build(fewer, fewer_r, skin, Vec3::Zero(), Vec3(0.05, 0.05, 0.1));
  std::vector<double> none(3 * d.pair_count(), 7.0e9);
  NeighborList::transfer(a, data, d, none, -1.0);
  ASSERT_EQ(none.size(), d.pair_count());
  for (double v : none) EXPECT_EQ(v, -1.0);
}

}  // namespace
}  // namespace bedsim::dem
