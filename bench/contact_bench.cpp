// Costs of the contact kernels: the potential, the box test, the narrow phase per contact
// class, warm (after one DEM step's motion) and cold, and the walls. See docs/contact.md and
// docs/performance.md for the numbers and the command. Each benchmark cycles through 256
// prepared configurations of its class so that caches and branch predictors see variety.
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "contact/narrow_phase.hpp"
#include "contact/obb.hpp"
#include "contact/wall_contact.hpp"

namespace {

using namespace bedsim::dem;

const Shape& cylinder() {
  static const Shape s(ShapeParams{1e-3, 1e-3, 3e-3, 20.0, 2.0});  // the paper's particle
  return s;
}

Mat3 rotation(const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

struct Pair {
  Pose a, b;
};

enum class ContactClass { SideBySide, Crossed, EndOnEnd, EndOnSide, RimOnFace, Random };

// One configuration of a class, overlap about `overlap` (m), randomly placed and turned.
Pair make_pair(ContactClass cls, std::mt19937_64& rng, double overlap) {
  const Shape& s = cylinder();
  const double a = s.params().a, c = s.params().c;
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::normal_distribution<double> N(0.0, 1.0);
  auto random_axis = [&] { return Vec3(N(rng), N(rng), N(rng)).normalized(); };
  // Real packings are never exactly aligned: tilt by up to 1e-3 rad.
  const Mat3 tilt = rotation(random_axis(), 1e-3 * U(rng));
  Pair p{{Vec3::Zero(), Mat3::Identity()}, {Vec3::Zero(), Mat3::Identity()}};
  switch (cls) {
    case ContactClass::SideBySide:
      p.b = {Vec3(2 * a - overlap, 0, 0.5 * c * U(rng)), tilt};
      break;
    case ContactClass::Crossed:
      p.b = {Vec3(2 * a - overlap, 0.3 * a * U(rng), 0.5 * c * U(rng)),
             tilt * rotation(Vec3::UnitX(), 0.5 * M_PI)};
      break;
    case ContactClass::EndOnEnd:
      p.b = {Vec3(0.5 * a * U(rng), 0.5 * a * U(rng), 2 * c - overlap), tilt};
      break;
    case ContactClass::EndOnSide:
      p.b = {Vec3(a + c - overlap, 0, 0.5 * c * U(rng)),
             tilt * rotation(Vec3::UnitY(), 0.5 * M_PI)};
      break;
    case ContactClass::RimOnFace: {
      const Mat3 R = rotation(Vec3(U(rng), U(rng), 0), 0.6 + 0.3 * U(rng));
      const Vec3 low = R * s.support(R.transpose() * Vec3(0, 0, -1));
      p.b = {Vec3(0.3 * a * U(rng), 0.3 * a * U(rng), c - overlap) - low, R};
      break;
    }
    case ContactClass::Random: {
      const Mat3 Ra = rotation(random_axis(), M_PI * U(rng));
      const Mat3 Rb = rotation(random_axis(), M_PI * U(rng));
      const Vec3 n = random_axis();
      const Vec3 sa = Ra * s.support(Ra.transpose() * n);
      const Vec3 sb = Rb * s.support(Rb.transpose() * (-n));
      p.a = {Vec3::Zero(), Ra};
      p.b = {sa - sb - overlap * n, Rb};
      break;
    }
  }
  const Mat3 Q = rotation(random_axis(), M_PI * U(rng));
  const Vec3 shift(U(rng), U(rng), U(rng));
  p.a = {Q * p.a.position + shift, Q * p.a.rotation};
  p.b = {Q * p.b.position + shift, Q * p.b.rotation};
  return p;
}

// One DEM step's motion of both particles: translation `step` (m) and rotation `turn` (rad)
// in random directions.
Pair move(const Pair& p, std::mt19937_64& rng, double step, double turn) {
  std::normal_distribution<double> N(0.0, 1.0);
  auto dir = [&] { return Vec3(N(rng), N(rng), N(rng)).normalized(); };
  Pair q = p;
  q.a.position += step * dir();
  q.b.position += step * dir();
  q.a.rotation = rotation(dir(), turn) * q.a.rotation;
  q.b.rotation = rotation(dir(), turn) * q.b.rotation;
  return q;
}

struct Case {
  Pair pose;       // the pose solved in the benchmark
  WarmStart warm;  // the pair's warm start from the previous step (invalid: cold)
};

// Motions per DEM step: the fixed bed settling (about 0.05 m/s and 5 rad/s at 2e-5 s) and
// the fluidized bed (0.5 m/s and 50 rad/s at 4e-5 s).
constexpr double kStepFixed = 1e-6, kTurnFixed = 1e-4;
constexpr double kStepFluid = 2e-5, kTurnFluid = 2e-3;

std::vector<Case> make_cases(ContactClass cls, bool warm, double step, double turn) {
  std::mt19937_64 rng(42 + static_cast<int>(cls));
  std::vector<Case> cases;
  cases.reserve(256);
  NarrowPhaseStats stats;
  while (cases.size() < 256) {
    const Pair before = make_pair(cls, rng, 1e-5);
    Case k;
    ContactPoint cp;
    k.pose = move(before, rng, step, turn);
    if (warm) {
      particle_particle(cylinder(), before.a, cylinder(), before.b, k.warm, cp, stats);
    }
    WarmStart probe = k.warm;
    if (particle_particle(cylinder(), k.pose.a, cylinder(), k.pose.b, probe, cp, stats) ==
        ContactStatus::Touching) {
      cases.push_back(k);
    }
  }
  return cases;
}

void run_narrow(benchmark::State& state, ContactClass cls, bool warm, double step, double turn) {
  const std::vector<Case> cases = make_cases(cls, warm, step, turn);
  NarrowPhaseStats stats;
  std::size_t i = 0;
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark idiom
    const Case& k = cases[i++ & 255];
    WarmStart w = k.warm;
    ContactPoint cp;
    benchmark::DoNotOptimize(
        particle_particle(cylinder(), k.pose.a, cylinder(), k.pose.b, w, cp, stats));
    benchmark::DoNotOptimize(cp);
  }
  state.counters["newton_it"] =
      static_cast<double>(stats.iterations) / static_cast<double>(stats.calls);
  state.counters["fallback"] = static_cast<double>(stats.fallback);
}

#define BEDSIM_NARROW(name, cls)                      \
  void BM_Warm_##name(benchmark::State& s) {          \
    run_narrow(s, cls, true, kStepFixed, kTurnFixed); \
  }                                                   \
  void BM_WarmFluidized_##name(benchmark::State& s) { \
    run_narrow(s, cls, true, kStepFluid, kTurnFluid); \
  }                                                   \
  void BM_AtRest_##name(benchmark::State& s) {        \
    run_narrow(s, cls, true, 0.0, 0.0);               \
  }                                                   \
  void BM_Cold_##name(benchmark::State& s) {          \
    run_narrow(s, cls, false, 0.0, 0.0);              \
  }                                                   \
  BENCHMARK(BM_Warm_##name);                          \
  BENCHMARK(BM_WarmFluidized_##name);                 \
  BENCHMARK(BM_AtRest_##name);                        \
  BENCHMARK(BM_Cold_##name)

BEDSIM_NARROW(SideBySide, ContactClass::SideBySide);
BEDSIM_NARROW(Crossed, ContactClass::Crossed);
BEDSIM_NARROW(EndOnEnd, ContactClass::EndOnEnd);
BEDSIM_NARROW(EndOnSide, ContactClass::EndOnSide);
BEDSIM_NARROW(RimOnFace, ContactClass::RimOnFace);
BEDSIM_NARROW(Random, ContactClass::Random);

std::vector<Vec3> potential_points() {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::vector<Vec3> pts;
  pts.reserve(256);
  const Shape& s = cylinder();
  // Points within 5 % of the surface, where the solver evaluates.
  while (pts.size() < 256) {
    const Vec3 x(1.05e-3 * U(rng), 1.05e-3 * U(rng), 3.15e-3 * U(rng));
    if (std::fabs(s.potential().gauge(x) - 1.0) < 0.05) pts.push_back(x);
  }
  return pts;
}

template <bool kHessian>
void run_potential(benchmark::State& state, const SuperellipsoidPotential& p) {
  const std::vector<Vec3> pts = potential_points();
  std::size_t i = 0;
  Vec3 g;
  Mat3 H;
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark idiom
    if constexpr (kHessian) {
      benchmark::DoNotOptimize(p.value(pts[i++ & 255], g, H));
      benchmark::DoNotOptimize(H);
    } else {
      benchmark::DoNotOptimize(p.value(pts[i++ & 255], g));
    }
    benchmark::DoNotOptimize(g);
  }
}

void BM_PotentialHessian(benchmark::State& state) {
  run_potential<true>(state, cylinder().potential());
}
BENCHMARK(BM_PotentialHessian);

void BM_PotentialGradient(benchmark::State& state) {
  run_potential<false>(state, cylinder().potential());
}
BENCHMARK(BM_PotentialGradient);

void BM_PotentialHessianStdPow(benchmark::State& state) {
  // The same shape with s1 = 20 + 1e-12: no integer fast path, every power through std::pow.
  run_potential<true>(state,
                      SuperellipsoidPotential::make(1e-3, 1e-3, 3e-3, 20.0 + 1e-12, 2.0, 1.6e-3));
}
BENCHMARK(BM_PotentialHessianStdPow);

void BM_SphereAnalytic(benchmark::State& state) {
  const Shape sphere(ShapeParams{1e-3, 1e-3, 1e-3, 2.0, 2.0});
  std::mt19937_64 rng(3);
  std::normal_distribution<double> N(0.0, 1.0);
  std::vector<Pose> others;
  others.reserve(256);
  for (int k = 0; k < 256; ++k) {
    others.push_back({Vec3(N(rng), N(rng), N(rng)).normalized() * 1.99e-3, Mat3::Identity()});
  }
  const Pose origin{Vec3::Zero(), Mat3::Identity()};
  NarrowPhaseStats stats;
  std::size_t i = 0;
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark idiom
    WarmStart w;
    ContactPoint cp;
    benchmark::DoNotOptimize(
        particle_particle(sphere, origin, sphere, others[i++ & 255], w, cp, stats));
    benchmark::DoNotOptimize(cp);
  }
}
BENCHMARK(BM_SphereAnalytic);

void BM_ObbOverlap(benchmark::State& state) {
  // Pairs within the sum of the bounding radii (what the broad phase hands over).
  std::mt19937_64 rng(5);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const Shape& s = cylinder();
  const double reach = 2.0 * s.bounding_radius();
  std::vector<Pair> pairs;
  pairs.reserve(256);
  for (int k = 0; k < 256; ++k) {
    const Vec3 d = Vec3(N(rng), N(rng), N(rng)).normalized() * reach * std::cbrt(U(rng));
    pairs.push_back({{Vec3::Zero(), rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * U(rng))},
                     {d, rotation(Vec3(N(rng), N(rng), N(rng)), 3.0 * U(rng))}});
  }
  std::vector<std::uint8_t> cached(256, 0);
  std::size_t i = 0, overlaps = 0;
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark idiom
    const std::size_t k = i++ & 255;
    const bool hit =
        obb_overlap(s.half_extents(), pairs[k].a, s.half_extents(), pairs[k].b, cached[k], 0.0);
    overlaps += hit ? 1 : 0;
    benchmark::DoNotOptimize(hit);
  }
  state.counters["overlap_fraction"] = static_cast<double>(overlaps) / static_cast<double>(i);
}
BENCHMARK(BM_ObbOverlap);

void BM_PlaneContact(benchmark::State& state) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> N(0.0, 1.0);
  std::vector<Pose> poses;
  poses.reserve(256);
  for (int k = 0; k < 256; ++k) {
    poses.push_back({Vec3(0, 0, 1e-3), rotation(Vec3(N(rng), N(rng), N(rng)), 3.0)});
  }
  std::size_t i = 0;
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark idiom
    ContactPoint cp;
    benchmark::DoNotOptimize(
        plane_contact(cylinder(), poses[i++ & 255], Vec3::Zero(), Vec3::UnitZ(), cp));
    benchmark::DoNotOptimize(cp);
  }
}
BENCHMARK(BM_PlaneContact);

void BM_CylinderInsideContact(benchmark::State& state) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> N(0.0, 1.0);
  std::vector<Pose> poses;
  poses.reserve(256);
  for (int k = 0; k < 256; ++k) {
    poses.push_back({Vec3(0.0385, 0, 0), rotation(Vec3(N(rng), N(rng), N(rng)), 3.0)});
  }
  std::size_t i = 0;
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark idiom
    ContactPoint cp;
    benchmark::DoNotOptimize(cylinder_inside_contact(cylinder(), poses[i++ & 255], Vec3::Zero(),
                                                     Vec3::UnitZ(), 0.04, cp));
    benchmark::DoNotOptimize(cp);
  }
}
BENCHMARK(BM_CylinderInsideContact);

void BM_ProjectedAreaLookup(benchmark::State& state) {
  // The shadow's table, looked up for every particle at every coupled DEM step (the drag's
  // reference area and crosswise sphericity): 256 random directions; arg 0 the paper's
  // cylinder (1-D table), arg 1 a box-like particle (a != b: 2-D table).
  const Shape box(ShapeParams{1e-3, 2e-3, 3e-3, 20.0, 8.0});
  const Shape& s = state.range(0) == 0 ? cylinder() : box;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> N(0.0, 1.0);
  std::vector<Vec3> dirs;
  for (int k = 0; k < 256; ++k) dirs.push_back(Vec3(N(rng), N(rng), N(rng)).normalized());
  std::size_t i = 0;
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark idiom
    benchmark::DoNotOptimize(s.projected_area(dirs[i++ & 255]));
  }
}
BENCHMARK(BM_ProjectedAreaLookup)->Arg(0)->Arg(1);

void BM_ShapeConstruction(benchmark::State& state) {
  // A particle type's shape with its tables (the shadow's above all): arg 0 the paper's
  // cylinder, arg 1 the box-like particle.
  const ShapeParams p = state.range(0) == 0 ? ShapeParams{1e-3, 1e-3, 3e-3, 20.0, 2.0}
                                            : ShapeParams{1e-3, 2e-3, 3e-3, 20.0, 8.0};
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark idiom
    const Shape s(p);
    benchmark::DoNotOptimize(s.sphericity());
  }
}
BENCHMARK(BM_ShapeConstruction)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
