// Spatial sorts of the particles (Engine::sort_spatially, NeighborList::spatial_order and
// permute): the order in memory changes, the physics does not.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <random>

#include "contact/neighbor_list.hpp"
#include "scene_support.hpp"

namespace bedsim::dem {
namespace {

using test::poured_box;

// Scenario: 1500 polydisperse spheres at random. The spatial order is a permutation whose
// grid cells never decrease along it; the list renumbered by it (permute) equals, array for
// array, a fresh build of the renumbered particles, and each new pair names the old pair with
// the same two particles, marked swapped exactly where their order turned.
TEST(NeighborList, RenumberedListEqualsAFreshBuildOfTheRenumberedParticles) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 0.04), ur(0.001, 0.002);
  std::vector<Vec3> x;
  std::vector<double> r;
  for (int i = 0; i < 1500; ++i) {
    x.emplace_back(u(rng), u(rng), 2.0 * u(rng));
    r.push_back(ur(rng));
  }
  const Vec3 lo(0, 0, 0), hi(0.04, 0.04, 0.08);
  const double skin = 4e-4;
  NeighborList list;
  list.build(x, r, skin, lo, hi);
  const NeighborList before = list;

  const std::vector<std::uint32_t> order = NeighborList::spatial_order(x, r, skin, lo, hi);
  ASSERT_EQ(order.size(), x.size());
  std::vector<std::uint32_t> seen(order);
  std::sort(seen.begin(), seen.end());
  for (std::uint32_t k = 0; k < seen.size(); ++k) ASSERT_EQ(seen[k], k) << "not a permutation";
  // Cells of at least 2 r_max + skin tiling the box (z slabs, then y rows, then x),
  // non-decreasing along the order.
  double r_max = 0.0;
  for (double v : r) r_max = std::max(r_max, v);
  const double h = 2.0 * r_max + skin;
  Vec3 w;
  for (int d = 0; d < 3; ++d) w[d] = (hi[d] - lo[d]) / std::floor((hi[d] - lo[d]) / h);
  auto key = [&](std::uint32_t i) {
    return std::make_tuple(std::floor(x[i].z() / w.z()), std::floor(x[i].y() / w.y()),
                           std::floor(x[i].x() / w.x()));
  };
  std::size_t descents = 0;
  for (std::size_t k = 1; k < order.size(); ++k) descents += key(order[k]) < key(order[k - 1]) ? 1 : 0;
  EXPECT_EQ(descents, 0u);

  std::vector<std::uint32_t> from;
  std::vector<std::uint8_t> swapped;
  list.permute(order, from, swapped);
  std::vector<Vec3> x2(x.size());
  std::vector<double> r2(x.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    x2[k] = x[order[k]];
    r2[k] = r[order[k]];
  }
  NeighborList fresh;
  fresh.build(x2, r2, skin, lo, hi);
  EXPECT_EQ(list.offsets(), fresh.offsets());
  EXPECT_EQ(list.second(), fresh.second());
  EXPECT_EQ(list.first(), fresh.first());
  EXPECT_EQ(list.reverse_pairs(), fresh.reverse_pairs());
  EXPECT_EQ(list.reference_positions(), x2);
  std::size_t turned = 0;
  for (std::size_t q = 0; q < list.pair_count(); ++q) {
    const std::uint32_t a = order[list.first()[q]], b = order[list.second()[q]];  // old indices
    const std::uint32_t p = from[q];
    if (swapped[q]) {
      EXPECT_EQ(before.first()[p], b) << q;
      EXPECT_EQ(before.second()[p], a) << q;
      ++turned;
    } else {
      EXPECT_EQ(before.first()[p], a) << q;
      EXPECT_EQ(before.second()[p], b) << q;
    }
  }
  std::printf("  %zu pairs, %zu of them turned\n", list.pair_count(), turned);
  EXPECT_GT(turned, list.pair_count() / 10);  // a random order: many turn
}

struct ById {
  std::map<std::uint32_t, std::size_t> at;
  explicit ById(const ParticleArrays& p) {
    for (std::size_t i = 0; i < p.size(); ++i) at[p.id[i]] = i;
  }
};

double max_norm(const std::vector<Vec3>& v) {
  double m = 0.0;
  for (const Vec3& a : v) m = std::max(m, a.norm());
  return m;
}

// A pour of 700 of the paper's pins into a 30 x 30 mm box, 4000 steps in: a loose heap still moving, with sliding
// and rolling contacts (tangential springs, warm starts). Never sorted so far.
Engine heap() {
  Engine e = poured_box(700, 5, Vec3(0.03, 0.03, 0.08));
  e.settings().sort_interval = 0;
  for (int s = 0; s < 4000; ++s) e.step();
  return e;
}

// Scenario: the heap above, copied and sorted. The sort moves every particle's state with it
// (the same values per id); after one more step each particle gets the force of the unsorted
// copy to 1e-6 of the largest (the pairs that turned solve from their warm start seen from the
// other side: the narrow phase's tolerance, 1e-6, is the only difference; a tangential spring
// not turned with its pair would be off by k_t |xi|, about 1e-2 of it), and its torque to
// 1e-6 of the largest plus its force times 5e-4 of the pin's smallest semi-axis: where two
// flats touch, the midway point is not unique and is accepted where its residual passes
// (docs/contact.md, section 3), and the two sides' iterations stop at points up to 1.2e-4 of
// the semi-axis apart (measured: 6.5e-5 beyond the 1e-6; with the curvature for a step's
// acceptance taken at the point it leaves, before 2026-12-24, the torques agreed to 1e-7), and
// the sort makes no more cold solves than the unsorted step: the warm starts survived. Over
// 500 more steps the two copies stay within 1e-3 of a pin's half-width of each other.
TEST(SpatialSort, MovesEveryParticlesStateAndKeepsTheContactsSeenFromTheOtherSide) {
  omp_set_num_threads(1);
  Engine a = heap();
  Engine b = a;
  ASSERT_GT(a.counters().contacts, 500u) << "a heap, not a gas";
  ASSERT_TRUE(b.sort_spatially());
  {
    const ParticleArrays& pa = a.particles();
    const ParticleArrays& pb = b.particles();
    const ById ib(pb);
    std::size_t moved = 0;
    for (std::size_t i = 0; i < pa.size(); ++i) {
      const std::size_t j = ib.at.at(pa.id[i]);
      moved += i != j ? 1 : 0;
      EXPECT_EQ(pa.x[i], pb.x[j]);
      EXPECT_EQ(pa.q[i].coeffs(), pb.q[j].coeffs());
      EXPECT_EQ(pa.L[i], pb.L[j]);
      EXPECT_EQ(pa.F[i], pb.F[j]);
      EXPECT_EQ(pa.T[i], pb.T[j]);
    }
    EXPECT_GT(moved, pa.size() / 2);
    EXPECT_FALSE(b.sort_spatially()) << "sorted twice: the second finds the order it made";
  }
  const NarrowPhaseStats na0 = a.counters().narrow, nb0 = b.counters().narrow;
  a.step();
  b.step();
  const std::uint64_t cold_a = a.counters().narrow.converged_cold - na0.converged_cold;
  const std::uint64_t cold_b = b.counters().narrow.converged_cold - nb0.converged_cold;
  const std::uint64_t homotopy_b = b.counters().narrow.homotopy - nb0.homotopy;
  const std::uint64_t homotopy_a = a.counters().narrow.homotopy - na0.homotopy;
  std::printf("  %llu contacts; cold solves %llu unsorted, %llu sorted\n",
              static_cast<unsigned long long>(a.counters().contacts),
              static_cast<unsigned long long>(cold_a), static_cast<unsigned long long>(cold_b));
  EXPECT_LE(cold_b, cold_a);
  EXPECT_LE(homotopy_b, homotopy_a);
  EXPECT_EQ(a.counters().contacts, b.counters().contacts);
  {
    const ParticleArrays& pa = a.particles();
    const ParticleArrays& pb = b.particles();
    const ById ib(pb);
    const double f_max = max_norm(pa.F), t_max = max_norm(pa.T);
    const double arm = 5e-4 * test::pin().a;  // the flats' points, apart (see above)
    double df = 0.0, dt = 0.0, shift = 0.0;
    for (std::size_t i = 0; i < pa.size(); ++i) {
      const std::size_t j = ib.at.at(pa.id[i]);
      df = std::max(df, (pa.F[i] - pb.F[j]).norm());
      const double dti = (pa.T[i] - pb.T[j]).norm();
      dt = std::max(dt, dti);
      shift = std::max(shift, std::max(0.0, dti - 1e-6 * t_max) / pa.F[i].norm());
      EXPECT_LT(dti, 1e-6 * t_max + pa.F[i].norm() * arm) << "particle " << pa.id[i];
    }
    std::printf("  after one step: force differs by %.3g of the largest, torque by %.3g (beyond\n"
                "  1e-6 of the largest, a lever arm of %.3g of the semi-axis at most)\n",
                df / f_max, dt / t_max, shift / test::pin().a);
    EXPECT_LT(df, 1e-6 * f_max);
  }
  for (int s = 0; s < 500; ++s) {
    a.step();
    b.step();
  }
  const ParticleArrays& pa = a.particles();
  const ParticleArrays& pb = b.particles();
  const ById ib(pb);
  double dx = 0.0;
  Vec3 ca = Vec3::Zero(), cb = Vec3::Zero();
  for (std::size_t i = 0; i < pa.size(); ++i) {
    dx = std::max(dx, (pa.x[i] - pb.x[ib.at.at(pa.id[i])]).norm());
    ca += pa.x[i] / static_cast<double>(pa.size());
    cb += pb.x[i] / static_cast<double>(pb.size());
  }
  const double ka = a.kinetic_energy(), kb = b.kinetic_energy();
  std::printf("  after 500 steps more: positions differ by %.3g m at most, centres of mass by %.3g m, "
              "kinetic energies by %.3g of it\n", dx, (ca - cb).norm(), std::fabs(ka - kb) / ka);
  EXPECT_LT((ca - cb).norm(), 1e-3 * 1e-3);
  EXPECT_NEAR(ka, kb, 1e-3 * ka);
  omp_set_num_threads(omp_get_num_procs());
}

// Scenario: the heap sorted every 50 steps (sort_if_due after each step) for 600 steps, on one
// thread and on two, and again interrupted at step 300 by a save and a load into a fresh
// engine: the three end bit for bit in the same state, in the same order. And two copies run
// at once from the caller's two threads, each engine then on one thread of its own: the same.
TEST(SpatialSort, SortedRunsAreBitIdenticalAcrossThreadCountsAndResumes) {
  omp_set_num_threads(1);
  const Engine start = heap();
  auto advance = [](Engine& e, int steps) {
    for (int s = 0; s < steps; ++s) {
      e.step();
      e.sort_if_due(1);
    }
  };
  auto run = [&](int threads, bool resume) {
    omp_set_num_threads(threads);
    Engine e = start;
    e.settings().sort_interval = 50;
    if (!resume) {
      advance(e, 600);
      return e.particles();
    }
    advance(e, 300);
    Engine::State state;
    e.save_state(state);
    Engine f = start;
    f.settings().sort_interval = 50;
    f.load_state(state);
    advance(f, 300);
    return f.particles();
  };
  const ParticleArrays one = run(1, false), two = run(2, false), resumed = run(2, true);
  omp_set_num_threads(omp_get_num_procs());
  ASSERT_EQ(one.size(), two.size());
  ASSERT_EQ(one.size(), resumed.size());
  std::size_t moved = 0;
  for (std::size_t i = 0; i < one.size(); ++i) {
    moved += one.id[i] != start.particles().id[i] ? 1 : 0;
    EXPECT_EQ(one.id[i], two.id[i]) << i;
    EXPECT_EQ(one.x[i], two.x[i]) << i;
    EXPECT_EQ(one.v[i], two.v[i]) << i;
    EXPECT_EQ(one.L[i], two.L[i]) << i;
    EXPECT_EQ(one.id[i], resumed.id[i]) << i;
    EXPECT_EQ(one.x[i], resumed.x[i]) << i;
    EXPECT_EQ(one.v[i], resumed.v[i]) << i;
    EXPECT_EQ(one.L[i], resumed.L[i]) << i;
  }
  EXPECT_GT(moved, one.size() / 2) << "the runs sorted";

  // Two copies stepped at once from the caller's own threads (a sweep of engines run side by
  // side): each engine plans two shares of its pair pass, but inside an active parallel region
  // its own regions get one thread (nesting off), so it takes the whole range itself. Both
  // end as the one-thread run, bit for bit.
  omp_set_num_threads(2);
  const int levels = omp_get_max_active_levels();
  omp_set_max_active_levels(1);
  std::vector<ParticleArrays> side(2);
  int planned = 0, got = 0;
#pragma omp parallel num_threads(2) reduction(max : planned, got)
  {
    planned = omp_get_max_threads();
    Engine e = start;
    e.settings().sort_interval = 50;
#pragma omp parallel
    got = omp_get_num_threads();
    advance(e, 600);
    side[static_cast<std::size_t>(omp_get_thread_num())] = e.particles();
  }
  omp_set_max_active_levels(levels);
  omp_set_num_threads(omp_get_num_procs());
  EXPECT_EQ(planned, 2) << "the engines would plan two threads";
  EXPECT_EQ(got, 1) << "their regions run on one";
  for (const ParticleArrays& q : side) {
    ASSERT_EQ(q.size(), one.size());
    for (std::size_t i = 0; i < one.size(); ++i) {
      EXPECT_EQ(one.id[i], q.id[i]) << i;
      EXPECT_EQ(one.x[i], q.x[i]) << i;
      EXPECT_EQ(one.v[i], q.v[i]) << i;
      EXPECT_EQ(one.L[i], q.L[i]) << i;
    }
  }
}

}  // namespace
}  // namespace bedsim::dem
