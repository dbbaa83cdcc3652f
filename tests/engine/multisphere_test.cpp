// The multi-sphere (glued-sphere) contact model (contact/multisphere.hpp, docs/dem.md
// "Multi-sphere"): its geometry, its contact enumeration against brute force, and the engine's
// clump contacts against analytic expectations.
#include <gtest/gtest.h>

#include <omp.h>

#include <cmath>
#include <random>

#include <toml++/toml.h>

#include "engine/insertion.hpp"
#include "io/case_config.hpp"
#include "io/checkpoint.hpp"
#include "scene_support.hpp"

namespace bedsim::dem {
namespace {

using namespace bedsim::dem::test;

Engine clump_engine(SceneSpec spec, int spheres) {
  ParticleType t{Shape(spec.shape)};
  t.name = "clump";
  t.material = 0;
  t.clump = MultiSphere::of(t.shape, spheres);
  return Engine(spec.materials, {t}, spec.walls, spec.settings);
}

// Scenario: the placement of MODEL.md's cylinder (a = b = 1 mm, c = 3 mm) as 1, 3 and 20
// spheres, and the refusals. Expectations: 1 sphere is the equal-volume sphere (radius d_p/2,
// at the centre); N >= 2 spheres of radius a from z = -(c - a) to c - a; the clump's box
// within the cylinder's for N >= 2; a != b, c <= a and N out of range refused with the reason.
TEST(MultiSphere, PlacementOfTheCylinderAndRefusals) {
  const Shape pin_shape(pin());
  const MultiSphere one = MultiSphere::of(pin_shape, 1);
  EXPECT_DOUBLE_EQ(one.radius, 0.5 * pin_shape.equivalent_diameter());
  EXPECT_DOUBLE_EQ(one.z(0), 0.0);
  EXPECT_NEAR(4.0 / 3.0 * M_PI * std::pow(one.radius, 3), pin_shape.volume(), 1e-12 * pin_shape.volume());
  const MultiSphere three = MultiSphere::of(pin_shape, 3);
  EXPECT_DOUBLE_EQ(three.radius, 1e-3);
  EXPECT_NEAR(three.z(0), -2e-3, 1e-15);
  EXPECT_NEAR(three.z(1), 0.0, 1e-15);
  EXPECT_NEAR(three.z(2), 2e-3, 1e-15);
  const MultiSphere twenty = MultiSphere::of(pin_shape, 20);
  EXPECT_NEAR(twenty.z(19), 2e-3, 1e-15);
  EXPECT_NEAR(twenty.bounding_radius(), 3e-3, 1e-15);
  EXPECT_TRUE((twenty.half_extents().array() <= pin_shape.half_extents().array() + 1e-15).all());

  EXPECT_THROW(MultiSphere::of(pin_shape, 0), std::invalid_argument);
  EXPECT_THROW(MultiSphere::of(pin_shape, kMaxClumpSpheres + 1), std::invalid_argument);
  EXPECT_THROW(MultiSphere::of(Shape(ShapeParams{1e-3, 2e-3, 3e-3, 20, 2}), 3), std::invalid_argument);
  try {
    MultiSphere::of(Shape(ShapeParams{2e-3, 2e-3, 1e-3, 20, 2}), 3);
    ADD_FAILURE() << "a disc accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("c > a"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(MultiSphere::of(Shape(ShapeParams{2e-3, 2e-3, 1e-3, 20, 2}), 1));
}

// Scenario: the union volume of 5 spheres (spacing = radius: the lens formula) and of 20
// (spacing < radius: the axial integration) against Monte Carlo over the clump's box (2e6
// points, fixed seed). Expectation: within 4 standard errors of the estimate.
TEST(MultiSphere, UnionVolumeAgreesWithMonteCarlo) {
  const Shape pin_shape(pin());
  for (int n : {5, 20}) {
    const MultiSphere m = MultiSphere::of(pin_shape, n);
    const Vec3 h = m.half_extents();
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const int N = 2000000;
    int inside = 0;
    for (int s = 0; s < N; ++s) {
      const Vec3 x(h.x() * u(rng), h.y() * u(rng), h.z() * u(rng));
      for (int k = 0; k < m.count; ++k) {
        if ((x - Vec3(0, 0, m.z(k))).squaredNorm() < m.radius * m.radius) {
          ++inside;
          break;
        }
      }
    }
    const double box = 8.0 * h.x() * h.y() * h.z();
    const double p = static_cast<double>(inside) / N;
    const double mc = box * p, se = box * std::sqrt(p * (1.0 - p) / N);
    EXPECT_NEAR(m.union_volume(), mc, 4.0 * se) << n << " spheres";
  }
}

// Scenario: 3,000 random pairs of segments (some degenerate, some parallel) against a brute
// force minimum over 201 x 201 points of each. Expectation: the exact distance is never above
// the sampled minimum (it is the minimum) and within the sampling's resolution of it.
TEST(MultiSphere, SegmentDistanceIsTheMinimumOverBothSegments) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 3000; ++trial) {
    Vec3 p0(u(rng), u(rng), u(rng)), p1(u(rng), u(rng), u(rng));
    Vec3 q0(u(rng), u(rng), u(rng)), q1(u(rng), u(rng), u(rng));
    if (trial % 10 == 1) p1 = p0;                              // a point
    if (trial % 10 == 2) q1 = q0 + 0.7 * (p1 - p0);            // parallel
    if (trial % 10 == 3) q1 = q0;                              // a point
    const double exact = std::sqrt(segment_distance2(p0, p1, q0, q1));
    const int S = 200;
    double best = 1e300;
    for (int a = 0; a <= S; ++a) {
      const Vec3 pa = p0 + (p1 - p0) * (static_cast<double>(a) / S);
      for (int b = 0; b <= S; ++b) {
        best = std::min(best, (pa - (q0 + (q1 - q0) * (static_cast<double>(b) / S))).norm());
      }
    }
    const double resolution = ((p1 - p0).norm() + (q1 - q0).norm()) / S;
    ASSERT_LE(exact, best + 1e-12) << trial;
    ASSERT_GE(exact, best - resolution) << trial;
  }
}

// Scenario: two clumps of 1 to 20 spheres at 5,000 random relative poses near contact.
// Expectation: for_each_sphere_contact reports exactly the overlapping sphere pairs a test of
// all N_A x N_B pairs finds, in increasing (ia, ib) order.
TEST(MultiSphere, ContactEnumerationFindsExactlyTheOverlappingSpherePairs) {
  const Shape pin_shape(pin());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int counts[] = {1, 2, 3, 5, 10, 20};
  std::uint64_t found_total = 0, tested = 0, all_pairs = 0;
  for (int trial = 0; trial < 5000; ++trial) {
    const MultiSphere A = MultiSphere::of(pin_shape, counts[trial % 6]);
    const MultiSphere B = MultiSphere::of(pin_shape, counts[(trial / 6) % 6]);
    const Vec3 xa = Vec3::Zero(), xb(4e-3 * u(rng), 4e-3 * u(rng), 4e-3 * u(rng));
    const Vec3 ea = Vec3(u(rng), u(rng), u(rng)).normalized();
    const Vec3 eb = trial % 7 == 0 ? ea : Vec3(u(rng), u(rng), u(rng)).normalized();
    std::vector<std::pair<int, int>> got, want;
    tested += for_each_sphere_contact(A, xa, ea, B, xb, eb, [&](int ia, int ib, const Vec3&, const Vec3&) {
      got.emplace_back(ia, ib);
    });
    const double rsum = A.radius + B.radius;
    for (int ia = 0; ia < A.count; ++ia) {
      for (int ib = 0; ib < B.count; ++ib) {
        if (((xb + B.z(ib) * eb) - (xa + A.z(ia) * ea)).squaredNorm() < rsum * rsum) {
          want.emplace_back(ia, ib);
        }
      }
    }
    all_pairs += static_cast<std::uint64_t>(A.count * B.count);
    found_total += want.size();
    ASSERT_EQ(got, want) << "trial " << trial << ": " << A.count << " x " << B.count;
  }
  EXPECT_GT(found_total, 10000u);  // the poses do produce contacts
  std::printf("  sphere pairs tested %llu of %llu (%.1f %%), overlapping %llu\n",
              static_cast<unsigned long long>(tested), static_cast<unsigned long long>(all_pairs),
              100.0 * static_cast<double>(tested) / static_cast<double>(all_pairs),
              static_cast<unsigned long long>(found_total));
}

/// Two clumps (axes along x) meet along z at +-0.1 m/s without gravity; returns the normal
/// rebound over approach speed. [in] steps per contact duration of the single-spring law.
double clump_restitution(int spheres, double e, double steps_per_contact) {
  SceneSpec spec;
  const ContactLaw l = law(7000.0, 2000.0, e, 0.0);
  const Shape shape(pin());
  const double m = spec.materials[0].density * shape.volume();
  const double t_c = M_PI / std::sqrt(l.k_n / (0.5 * m));
  spec.settings = settings(t_c / steps_per_contact, Vec3::Zero(), l, l, Vec3(-0.02, -0.02, -0.02),
                           Vec3(0.02, 0.02, 0.02));
  Engine eng = clump_engine(spec, spheres);
  const Quat q = axis_to(Vec3::UnitX());
  const double r = eng.types()[0].clump.radius;
  eng.add_particle(0, Vec3(0, 0, -1.05 * r), q, Vec3(0, 0, 0.1), Vec3::Zero(), 300.0);
  eng.add_particle(0, Vec3(0, 0, 1.05 * r), q, Vec3(0, 0, -0.1), Vec3::Zero(), 300.0);
  for (int s = 0; s < static_cast<int>(10.0 * steps_per_contact) + 200; ++s) eng.step();
  const auto& v = eng.particles().v;
  return (v[1].z() - v[0].z()) / 0.2;
}

double oscillator_restitution(double zeta) {
  return std::exp(-zeta * M_PI / std::sqrt(1.0 - zeta * zeta));
}

// Scenario: side-on impacts of parallel clumps. One sphere: the linear spring-dashpot's
// restitution e = 0.9. Three spheres meeting pairwise: three springs and dashpots in
// parallel, k' = 3 k_n and c' = 3 c_n, so zeta' = sqrt(3) zeta and e' = exp(-zeta' pi /
// sqrt(1 - zeta'^2)) = 0.834 (the stiffening that multi-sphere models are known for, Kruggel-
// Emden et al. 2008, Powder Technol. 188:153). Expectation: each within 1 % at 40 steps per
// contact.
TEST(MultiSphere, SideOnImpactsFollowTheSpringsInParallel) {
  ContactLaw l = law(7000.0, 2000.0, 0.9, 0.0);
  EXPECT_NEAR(clump_restitution(1, 0.9, 40.0), 0.9, 0.01 * 0.9);
  const double e3 = oscillator_restitution(std::sqrt(3.0) * l.zeta);
  EXPECT_NEAR(clump_restitution(3, 0.9, 40.0 * std::sqrt(3.0)), e3, 0.01 * e3);
}

// Scenario: a one-sphere clump against a particle type that IS the equal-volume sphere
// (a = b = c = d_p/2, the analytic sphere path): the same mass, the same contact law, a
// head-on collision (no rotation, so the inertias do not enter) and a fall onto a wall.
// Expectation: the velocities agree to 1e-10 of the impact speed at every step (the two masses
// come from two formulas and differ in the last bits).
TEST(MultiSphere, OneSphereClumpMovesAsTheEqualVolumeSphere) {
  SceneSpec spec;
  const ContactLaw l = law(7000.0, 2000.0, 0.9, 0.3);
  spec.walls = {plane(Vec3::Zero(), Vec3::UnitZ())};
  spec.settings = settings(2e-5, Vec3(0, 0, -9.81), l, l, Vec3(-0.02, -0.02, 0), Vec3(0.02, 0.02, 0.04));
  Engine clumps = clump_engine(spec, 1);
  const double r = clumps.types()[0].clump.radius;
  SceneSpec sphere_spec = spec;
  sphere_spec.shape = ShapeParams{r, r, r, 2.0, 2.0};
  Engine spheres = make_engine(sphere_spec);
  ASSERT_NEAR(spheres.types()[0].mass, clumps.types()[0].mass, 1e-12 * clumps.types()[0].mass);
  for (Engine* e : {&clumps, &spheres}) {
    e->add_particle(0, Vec3(0, 0, 1.2 * r), Quat::Identity(), Vec3(0, 0, 0), Vec3::Zero(), 300.0);
    e->add_particle(0, Vec3(0, 0, 3.6 * r), Quat::Identity(), Vec3(0, 0, -0.2), Vec3::Zero(), 300.0);
  }
  std::uint64_t wall_touches = 0, pair_touches = 0;
  for (int s = 0; s < 4000; ++s) {
    clumps.step();
    spheres.step();
    wall_touches += clumps.counters().wall_contacts;
    pair_touches += clumps.counters().contacts;
    for (std::size_t i = 0; i < 2; ++i) {
      const Vec3 a = clumps.particles().v[i], b = spheres.particles().v[i];
      ASSERT_LE((a - b).norm(), 1e-10 * 0.2) << "step " << s << " particle " << i;
    }
  }
  EXPECT_GT(wall_touches, 100u);  // both kinds of contact happened
  EXPECT_GT(pair_touches, 10u);
}

// Scenario: 60 clumps of 5 spheres in a closed box without gravity or friction, e = 1, random
// velocities; the springs in parallel and the walls store energy. Expectation: kinetic plus
// spring energy drifts less than 1e-3 relative over 20,000 steps (about 50 contact durations
// per particle; velocity Verlet's error on the linear springs).
TEST(MultiSphere, ElasticClumpsConserveEnergy) {
  SceneSpec spec;
  const ContactLaw l = law(7000.0, 2000.0, 1.0, 0.0);
  const Vec3 lo(0, 0, 0), hi(0.02, 0.02, 0.02);
  spec.walls = box_walls(lo, hi);
  spec.settings = settings(5e-6, Vec3::Zero(), l, l, lo, hi);
  Engine eng = clump_engine(spec, 5);
  InsertionSpec ins;
  ins.count = 60;
  ins.lo = lo;
  ins.hi = hi;
  ins.seed = 3;
  ins.velocity = Vec3::Zero();
  insert_particles(eng, ins);
  // Random velocities (insertion gives one velocity to all).
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  Engine::State st;
  eng.save_state(st);
  for (Vec3& v : st.particles.v) v = Vec3(u(rng), u(rng), u(rng));
  eng.load_state(st);
  eng.step();
  const double e0 = eng.kinetic_energy() + eng.spring_energy();
  std::uint64_t contacts = 0;
  for (int s = 0; s < 20000; ++s) {
    eng.step();
    contacts += eng.counters().contacts + eng.counters().wall_contacts;
  }
  const double e1 = eng.kinetic_energy() + eng.spring_energy();
  EXPECT_GT(contacts, 1000u);
  EXPECT_LT(std::fabs(e1 / e0 - 1.0), 1e-3) << e0 << " -> " << e1;
}

// Scenario: a 3-sphere clump dropped tilted 30 degrees from the vertical onto a plane, with
// friction. Expectation: it ends lying on its side, the axis within 1 degree of horizontal
// (both end spheres on the floor), and at rest.
TEST(MultiSphere, DroppedClumpEndsLyingOnItsSide) {
  SceneSpec spec;
  const ContactLaw l = law(7000.0, 2000.0, 0.5, 0.3);
  spec.walls = {plane(Vec3::Zero(), Vec3::UnitZ())};
  spec.settings = settings(2e-5, Vec3(0, 0, -9.81), l, l, Vec3(-0.05, -0.05, 0), Vec3(0.05, 0.05, 0.05));
  Engine eng = clump_engine(spec, 3);
  const double tilt = 30.0 * M_PI / 180.0;
  eng.add_particle(0, Vec3(0, 0, 0.01), axis_to(Vec3(std::sin(tilt), 0, std::cos(tilt))),
                   Vec3::Zero(), Vec3::Zero(), 300.0);
  for (int s = 0; s < 100000; ++s) eng.step();
  const Vec3 axis = eng.particles().R[0].col(2);
  const double angle_to_horizontal = std::asin(std::fabs(axis.z())) * 180.0 / M_PI;
  EXPECT_LT(angle_to_horizontal, 1.0);
  EXPECT_LT(eng.max_speed(), 1e-3);
  EXPECT_NEAR(eng.particles().x[0].z(), 1e-3, 2e-5);  // resting on the spheres' radius
}

/// A small pour of 4-sphere clumps in a box, `steps` steps on `threads` threads.
Engine clump_pour(int threads, int steps) {
  omp_set_num_threads(threads);
  SceneSpec spec;
  const ContactLaw l = law(7000.0, 2000.0, 0.9, 0.3);
  const Vec3 lo(0, 0, 0), hi(0.03, 0.03, 0.06);
  spec.walls = box_walls(lo, hi);
  spec.settings = settings(2e-5, Vec3(0, 0, -9.81), l, l, lo, hi);
  Engine eng = clump_engine(spec, 4);
  InsertionSpec ins;
  ins.count = 520;  // above the engine's threshold for threads (512)
  ins.lo = lo;
  ins.hi = hi;
  ins.seed = 21;
  insert_particles(eng, ins);
  for (int s = 0; s < steps; ++s) eng.step();
  return eng;
}

bool same_state(const Engine& a, const Engine& b) {
  const ParticleArrays &p = a.particles(), &q = b.particles();
  if (p.size() != q.size()) return false;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.x[i] != q.x[i] || p.v[i] != q.v[i] || p.L[i] != q.L[i]) return false;
  }
  return true;
}

// Scenario: a pour of 520 clumps, 1 thread against 2, and a run interrupted by a checkpoint
// file (write, read, continue) against an uninterrupted one. Expectation: bit-identical
// positions, velocities and angular momenta; the clumps pack without escaping; the file
// carries the sphere springs (a resume without them would differ).
TEST(MultiSphere, ClumpPourIsDeterministicAndResumesBitForBit) {
  const int threads = omp_get_max_threads();
  Engine one = clump_pour(1, 3000);
  Engine two = clump_pour(2, 3000);
  omp_set_num_threads(threads);
  EXPECT_TRUE(same_state(one, two));
  EXPECT_EQ(one.escaped(), 0u);
  EXPECT_GT(one.counters().contacts, 20u);

  Engine resumed = clump_pour(2, 1000);
  Engine::State st;
  resumed.save_state(st);
  ASSERT_GT(st.sub_spring.size(), 0u);
  const std::string path = ::testing::TempDir() + "/clump.ckpt";
  write_checkpoint(path, st, {}, "h");
  CheckpointExtras extras;
  const Engine::State back = read_checkpoint(path, "h", extras);
  Engine fresh = clump_pour(2, 0);
  fresh.load_state(back);
  Engine ref = clump_pour(2, 1000);
  omp_set_num_threads(2);
  for (int s = 0; s < 500; ++s) {
    fresh.step();
    ref.step();
  }
  omp_set_num_threads(threads);
  EXPECT_TRUE(same_state(fresh, ref));

  // Without the springs the continuation differs (the test can tell).
  Engine::State stripped = back;
  for (auto& s : stripped.sub_spring) s.xi = Vec3::Zero();
  Engine blank = clump_pour(2, 0);
  blank.load_state(stripped);
  omp_set_num_threads(2);
  for (int s = 0; s < 500; ++s) blank.step();
  omp_set_num_threads(threads);
  EXPECT_FALSE(same_state(blank, ref));
}

// Scenario: a bed of super-ellipsoid cylinders poured for 0.12 s (contacts with their
// springs) handed to a scene of 5-sphere clumps of the same cylinder (bedsim run --from with
// another contact model). Expectations: load_state refuses it (the state has no sphere
// springs); start_from takes it, the contact history afresh, and the clumps (inside the
// cylinders they stand for: no new overlaps) pour on without an escape for 0.02 s.
TEST(MultiSphere, ClumpsStartFromASuperEllipsoidBed) {
  SceneSpec spec;
  const ContactLaw l = law(7000.0, 2000.0, 0.9, 0.3);
  const Vec3 lo(0, 0, 0), hi(0.03, 0.03, 0.06);
  spec.walls = box_walls(lo, hi);
  spec.settings = settings(2e-5, Vec3(0, 0, -9.81), l, l, lo, hi);
  Engine se = poured_box(200, 21, hi);
  for (int s = 0; s < 6000; ++s) se.step();
  ASSERT_GT(se.counters().contacts, 0u);
  Engine::State cut;
  se.save_state(cut);
  Engine clumps = clump_engine(spec, 5);
  EXPECT_THROW(clumps.load_state(cut), std::invalid_argument);
  clumps.start_from(cut, se.time());
  for (int s = 0; s < 1000; ++s) clumps.step();
  EXPECT_EQ(clumps.size(), 200u);
  EXPECT_EQ(clumps.escaped(), 0u);
  EXPECT_GT(clumps.counters().contacts, 0u);
}

toml::table parse(const std::string& text) { return toml::parse(text); }

std::string case_error(const std::string& text) {
  try {
    read_dem_case(parse(text), "clump.toml", std::make_shared<config::Consumed>());
  } catch (const config::CaseError& e) {
    return e.what();
  }
  return "";
}

// Scenario: the case keys. Expectations: contact_model = "multisphere" with spheres = 5 gives
// the clump; without `spheres`, with spheres = 0, with `spheres` on a super-ellipsoid, and
// with two types of different models: errors naming the file and the key.
TEST(MultiSphere, CaseKeysAndTheirErrors) {
  const DemCase c = read_dem_case(parse(test::case_text("contact_model = \"multisphere\"\nspheres = 5\n")),
                                  "clump.toml", std::make_shared<config::Consumed>());
  ASSERT_EQ(c.types.size(), 1u);
  EXPECT_EQ(c.types[0].clump.count, 5);
  EXPECT_DOUBLE_EQ(c.types[0].clump.radius, 1e-3);

  std::string e = case_error(test::case_text("contact_model = \"multisphere\"\n"));
  EXPECT_NE(e.find("clump.toml"), std::string::npos) << e;
  EXPECT_NE(e.find("particles.pins.spheres"), std::string::npos) << e;
  e = case_error(test::case_text("contact_model = \"multisphere\"\nspheres = 0\n"));
  EXPECT_NE(e.find("particles.pins.spheres"), std::string::npos) << e;
  EXPECT_NE(e.find("expected 1 to"), std::string::npos) << e;
  e = case_error(test::case_text("spheres = 3\n"));
  EXPECT_NE(e.find("particles.pins.spheres"), std::string::npos) << e;
  e = case_error(test::case_text("contact_model = \"glued\"\n"));
  EXPECT_NE(e.find("particles.pins.contact_model"), std::string::npos) << e;
  e = case_error(test::case_text("contact_model = \"multisphere\"\nspheres = 3\n",
                           "[particles.rods]\nmaterial = \"steel\"\na = 1e-3\nb = 1e-3\nc = 3e-3\n"));
  EXPECT_NE(e.find("contact_model"), std::string::npos) << e;
  EXPECT_NE(e.find("not modelled"), std::string::npos) << e;
}

}  // namespace
}  // namespace bedsim::dem
