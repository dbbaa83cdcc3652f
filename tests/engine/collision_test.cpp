// Collisions and rest of super-ellipsoid cylinders (MODEL.md section 2).
#include <gtest/gtest.h>

#include <omp.h>

#include <cmath>
#include <cstdio>

#include "engine/insertion.hpp"
#include "scene_support.hpp"

namespace bedsim::dem {
namespace {

using namespace bedsim::dem::test;

/// Two parallel cylinders (axes along x) approach side on along z without gravity; returns
/// the normal rebound speed over the approach speed. [in] steps per contact duration.
double pair_restitution(double e, double k_n, double density, double steps_per_contact) {
  SceneSpec spec;
  spec.materials[0].density = density;
  const ContactLaw l = law(k_n, 0.3 * k_n, e, 0.3);
  const Shape shape(pin());
  const double m = density * shape.volume();
  const double t_c = M_PI / std::sqrt(k_n / (0.5 * m));
  spec.settings = settings(t_c / steps_per_contact, Vec3::Zero(), l, l, Vec3(-0.02, -0.02, -0.02),
                           Vec3(0.02, 0.02, 0.02));
  Engine eng = make_engine(spec);
  const Quat q = axis_to(Vec3::UnitX());
  eng.add_particle(0, Vec3(0, 0, -1.1e-3), q, Vec3(0, 0, 0.1), Vec3::Zero(), 300.0);
  eng.add_particle(0, Vec3(0, 0, 1.1e-3), q, Vec3(0, 0, -0.1), Vec3::Zero(), 300.0);
  const int steps = static_cast<int>(8.0 * steps_per_contact) + 200;
  for (int s = 0; s < steps; ++s) eng.step();
  const auto& v = eng.particles().v;
  return (v[1].z() - v[0].z()) / 0.2;
}

/// A cylinder lying flat (axis along x) moves onto the floor at 0.1 m/s without gravity.
double wall_restitution(double e, double k_n, double density, double steps_per_contact) {
  SceneSpec spec;
  spec.materials[0].density = density;
  const ContactLaw l = law(k_n, 0.3 * k_n, e, 0.3);
  const Shape shape(pin());
  const double m = density * shape.volume();
  const double t_c = M_PI / std::sqrt(k_n / m);
  spec.walls = {plane(Vec3::Zero(), Vec3::UnitZ())};
  spec.settings = settings(t_c / steps_per_contact, Vec3::Zero(), l, l, Vec3(-0.02, -0.02, 0),
                           Vec3(0.02, 0.02, 0.02));
  Engine eng = make_engine(spec);
  eng.add_particle(0, Vec3(0, 0, 1.1e-3), axis_to(Vec3::UnitX()), Vec3(0, 0, -0.1), Vec3::Zero(), 300.0);
  const int steps = static_cast<int>(6.0 * steps_per_contact) + 200;
  for (int s = 0; s < steps; ++s) eng.step();
  return eng.particles().v[0].z() / 0.1;
}

// Scenario: side-on impacts of two cylinders and of a cylinder on a wall rebound with the
// coefficient of restitution e = 0.9 within 2 % when the contact lasts 20 or more steps. The
// error at the paper's step ratios (steel: about 16 steps per particle contact and 23 per wall
// contact; biomass: about 7.6 and 10.7) is printed.
TEST(Collision, RestitutionOfParticleAndWallImpacts) {
  for (double steps : {20.0, 40.0}) {
    EXPECT_NEAR(pair_restitution(0.9, 7000.0, 7874.0, steps), 0.9, 0.02 * 0.9) << steps;
    EXPECT_NEAR(wall_restitution(0.9, 7000.0, 7874.0, steps), 0.9, 0.02 * 0.9) << steps;
  }
  const Shape shape(pin());
  struct Case { const char* name; double k_n, rho, dt; };
  for (const Case& c : {Case{"steel (fixed bed)", 7000.0, 7874.0, 2e-5},
                        Case{"biomass (fluidized bed)", 700.0, 700.0, 4e-5}}) {
    const double m = c.rho * shape.volume();
    const double steps_pp = M_PI / std::sqrt(c.k_n / (0.5 * m)) / c.dt;
    const double steps_pw = M_PI / std::sqrt(c.k_n / m) / c.dt;
    const double e_pp = pair_restitution(0.9, c.k_n, c.rho, steps_pp);
    const double e_pw = wall_restitution(0.9, c.k_n, c.rho, steps_pw);
    std::printf("  %s: %.1f steps per particle contact, e = %.4f (error %+.2f %%); %.1f steps per "
                "wall contact, e = %.4f (error %+.2f %%)\n",
                c.name, steps_pp, e_pp, 100.0 * (e_pp / 0.9 - 1.0), steps_pw, e_pw,
                100.0 * (e_pw / 0.9 - 1.0));
    EXPECT_NEAR(e_pp, 0.9, 0.1);  // sanity only: the point is the printed error
  }
}

/// Eight particles of `shape` fly about in a closed box with e = 1 and no friction or gravity
/// for 1e5 steps of 1e-6 s (about 300 steps per contact); returns the worst relative error of
/// the total energy (translational and rotational kinetic energy plus the springs' elastic
/// energy) and [out] the number of contact-steps.
double elastic_box_energy_error(const ShapeParams& shape, std::uint64_t& contacts) {
  SceneSpec spec;
  spec.shape = shape;
  const ContactLaw l = law(7000.0, 2000.0, 1.0, 0.0);
  const Vec3 lo(0, 0, 0), hi(0.012, 0.012, 0.012);
  spec.walls = box_walls(lo, hi);
  spec.settings = settings(1e-6, Vec3::Zero(), l, l, lo, hi);
  Engine eng = make_engine(spec);
  InsertionSpec ins;
  ins.count = 8;
  ins.lo = lo;
  ins.hi = hi;
  ins.seed = 3;
  insert_particles(eng, ins);
  // The inserted poses, with random velocities and spins.
  Engine moving = make_engine(spec);
  std::uint64_t state = 12345;
  auto rnd = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * 0x1.0p-53 - 0.5;
  };
  for (std::size_t i = 0; i < eng.size(); ++i) {
    moving.add_particle(0, eng.particles().x[i], eng.particles().q[i], Vec3(rnd(), rnd(), rnd()),
                        Vec3(100 * rnd(), 100 * rnd(), 100 * rnd()), 300.0);
  }
  auto energy = [&] { return moving.kinetic_energy() + moving.spring_energy(); };
  moving.step();
  const double e0 = energy();
  double worst = 0.0;
  contacts = 0;
  for (int s = 0; s < 100000; ++s) {
    moving.step();
    contacts += moving.counters().contacts;
    if (s % 100 == 0) worst = std::max(worst, std::abs(energy() - e0) / e0);
  }
  return worst;
}

// Scenario: with e = 1 and no friction the total energy of particles colliding in a closed box
// drifts less than 1e-4 relative over 1e5 steps, for shapes whose contacts are single points:
// spheres, and ellipsoids through the general contact solver (where the contact force acts
// along the common normal through the support points, the gradient of the elastic energy:
// docs/contact.md). The step resolves each contact with about 300 steps: velocity Verlet loses
// O((omega dt)^2) of a particle's energy each time a contact opens or closes (the spring force
// has a kink at zero overlap), about 1e-4 per impact at 50 steps per contact.
// The paper's cylinders (s1 = 20) are measured and printed too, with a looser bound: a flat end
// pressed on a face or a side touches along a patch or a line, the single contact point of the
// model jumps along it as the particles tilt, and the torque is then not the exact gradient of
// the elastic energy (a known limit of single-point contact models, docs/contact.md).
TEST(Collision, ElasticBoxConservesEnergy) {
  struct Case { const char* name; ShapeParams shape; double bound; };
  for (const Case& c : {Case{"sphere", ShapeParams{1.65e-3, 1.65e-3, 1.65e-3, 2, 2}, 1e-4},
                        Case{"ellipsoid 1 x 1 x 3 mm", ShapeParams{1e-3, 1e-3, 3e-3, 2, 2}, 1e-4},
                        Case{"cylinder s1 = 20", pin(), 2e-2}}) {
    std::uint64_t contacts = 0;
    const double worst = elastic_box_energy_error(c.shape, contacts);
    std::printf("  %s: %llu particle contact-steps, worst relative energy error %.3g\n", c.name,
                static_cast<unsigned long long>(contacts), worst);
    EXPECT_GT(contacts, 500u) << c.name;  // they do collide with each other
    EXPECT_LT(worst, c.bound) << c.name;
  }
}

// Scenario: a cylinder released tilted 35 degrees from the vertical onto a floor topples and
// comes to rest lying on its side: its axis within 1 degree of horizontal.
TEST(Collision, DroppedCylinderEndsLyingOnItsSide) {
  SceneSpec spec;
  const ContactLaw l = law(7000.0, 2000.0, 0.9, 0.3);
  spec.walls = {plane(Vec3::Zero(), Vec3::UnitZ())};
  spec.settings = settings(2e-5, Vec3(0, 0, -9.81), l, l, Vec3(-0.05, -0.05, 0), Vec3(0.05, 0.05, 0.05));
  Engine eng = make_engine(spec);
  const double tilt = 35.0 * M_PI / 180.0;
  eng.add_particle(0, Vec3(0, 0, 0.006), axis_to(Vec3(std::sin(tilt), 0, std::cos(tilt))),
                   Vec3::Zero(), Vec3::Zero(), 300.0);
  for (int s = 0; s < 75000; ++s) eng.step();
  const Vec3 axis = eng.particles().R[0].col(2);
  const double from_horizontal = std::asin(std::abs(axis.z())) * 180.0 / M_PI;
  EXPECT_LT(from_horizontal, 1.0);
  EXPECT_LT(eng.max_speed(), 1e-3);
  EXPECT_NEAR(eng.particles().x[0].z(), 1e-3, 2e-5);  // resting on its radius
}


// The floor z = 0 under gravity, dt = 2e-5 s, the contact law l for particle and wall, no
// particle yet (the pin's type); in `rest` the floor's compression under the pin's weight.
Engine pin_on_the_floor(const ContactLaw& l, double* rest) {
  SceneSpec spec;
  spec.walls = {plane(Vec3::Zero(), Vec3::UnitZ())};
  spec.settings = settings(2e-5, Vec3(0, 0, -9.81), l, l, Vec3(-0.05, -0.05, 0),
                           Vec3(0.05, 0.05, 0.05));
  *rest = spec.materials[0].density * Shape(pin()).volume() * 9.81 / l.k_n;
  return make_engine(spec);
}

// Scenario: a pin lying on its side on the floor under gravity, e = 1 and no friction, at the
// height where its weight rests on the spring, set rocking about the horizontal axis across it
// (the force law's k_n = 7000 N/m, dt = 2e-5 s: about 50 steps per rocking period). With e = 1
// the energy the rocking starts with, E_0 (its kinetic energy), must be kept: over 1e5 steps
// (2 s, about 2000 periods) the total energy (kinetic, gravitational, elastic) stays within 5 %
// of E_0 of where it started, for rocking that keeps both ends on the floor (0.2 rad/s) and
// rocking that lifts them in turn (2 rad/s). Measured (2026-12-24): the flat's foundation
// 0.24 % and 2.1 % (velocity Verlet's own error, bounded); the single deepest point of the
// side, used before, 2700 and 19 times E_0: its torque switches from one end to the other in
// one step as the pin rocks through level, and the pin gained energy at each switch.
TEST(Collision, APinRockingOnTheFloorKeepsItsEnergy) {
  for (const double spin : {0.2, 2.0}) {
    const ContactLaw l = law(7000.0, 2000.0, 1.0, 0.0);
    double rest = 0.0;  // the spring's compression under the weight
    Engine eng = pin_on_the_floor(l, &rest);
    eng.add_particle(0, Vec3(0, 0, 1e-3 - rest), axis_to(Vec3::UnitX()), Vec3::Zero(),
                     Vec3(0, spin, 0), 300.0);
    const double e_rock = eng.kinetic_energy();
    auto energy = [&] {
      return eng.kinetic_energy() + eng.gravitational_energy() + eng.spring_energy();
    };
    eng.step();
    const double e0 = energy();
    double worst = 0.0;
    for (int s = 0; s < 100000; ++s) {
      eng.step();
      if (s % 10 == 0) worst = std::max(worst, std::abs(energy() - e0) / e_rock);
    }
    std::printf("  rocking at %.1f rad/s: worst energy error %.3g of the rocking's energy\n", spin,
                worst);
    EXPECT_LT(worst, 0.05) << "spin " << spin;
  }
}

// Scenario: a pin standing on its end on the floor under gravity (e = 0.9, friction 0.3),
// spinning about its vertical axis at 10 rad/s. The floor presses on the whole end face, and
// friction over it brakes the spin (a Coulomb disc under the pin's weight would stop in about
// 3 ms); the face's contact point sits at the axis, where the spin moves nothing, so only the
// tangential dashpot spread over the face (WallPatch::twist) brakes it. The spin must fall below
// 1 % of its start within 0.1 s (its e-folding time is about 10 ms), and the pin stay upright.
TEST(Collision, APinSpinningOnItsEndIsBrakedByTheFloor) {
  double rest = 0.0;
  Engine eng = pin_on_the_floor(law(7000.0, 2000.0, 0.9, 0.3), &rest);
  eng.add_particle(0, Vec3(0, 0, 3e-3 - rest), Quat::Identity(), Vec3::Zero(), Vec3(0, 0, 10.0),
                   300.0);
  for (int s = 0; s < 5000; ++s) eng.step();
  const Vec3 omega = eng.particles().omega[0];
  std::printf("  spin after 0.1 s: %.3g rad/s\n", omega.z());
  EXPECT_LT(std::fabs(omega.z()), 0.1);
  EXPECT_GT(eng.particles().R[0](2, 2), 0.9999);  // still upright
}

// Scenario: a cylinder lying at rest without gravity, 4 mm above the floor for 10 steps (its
// wall clearance is then positive and the walls are skipped), then the floor moved up by
// set_wall to 0.05 mm into its underside. The next step must feel it: the contact force is the
// spring's k_n delta (the particle at rest: no damping, no friction) to 1e-9, and velocity
// Verlet's closing half kick gives v_z = dt/2 F_z / m. A clearance kept from the old floor
// would give no force at all.
TEST(Collision, AWallMovedIntoAParticleActsAtTheNextStep) {
  const double k_n = 7000.0, dt = 2e-5;
  const ContactLaw l = law(k_n, 0.3 * k_n, 0.9, 0.3);
  SceneSpec spec;
  spec.walls = {plane(Vec3(0, 0, -5e-3), Vec3::UnitZ())};
  spec.settings = settings(dt, Vec3::Zero(), l, l, Vec3(-0.02, -0.02, -0.01), Vec3(0.02, 0.02, 0.02));
  Engine eng = make_engine(spec);
  eng.add_particle(0, Vec3::Zero(), axis_to(Vec3::UnitX()), Vec3::Zero(), Vec3::Zero(), 300.0);
  for (int s = 0; s < 10; ++s) eng.step();
  ASSERT_EQ(eng.particles().F[0], Vec3::Zero());
  const double delta = 5e-5;  // the lying cylinder's underside is at z = -1 mm
  Wall w = eng.walls()[0];
  w.point = Vec3(0, 0, -1e-3 + delta);
  eng.set_wall(0, w);
  eng.step();
  const Vec3 F = eng.particles().F[0];
  EXPECT_NEAR(F.z(), k_n * delta, 1e-9 * k_n * delta);
  EXPECT_NEAR(F.x(), 0.0, 1e-9 * k_n * delta);
  EXPECT_NEAR(F.y(), 0.0, 1e-9 * k_n * delta);
  const double m = spec.materials[0].density * Shape(pin()).volume();
  EXPECT_NEAR(eng.particles().v[0].z(), 0.5 * dt * F.z() / m, 1e-12);
}

// Scenario: a pour in which the engine skips pairs by their clearance (a certified gap less
// the motion since) and the Verlet list: at every 50th step the pairs it finds touching are
// exactly those a brute-force narrow phase over all N^2/2 pairs finds, up to grazing contacts
// within 1e-9 m of zero overlap (the solver's tolerance is 1e-11 m).
TEST(Collision, EveryTouchingPairIsFound) {
  Engine eng = poured_box(100, 21, Vec3(0.015, 0.015, 0.05));
  const Shape shape(pin());
  const double reach = 2.0 * shape.bounding_radius();
  std::uint64_t checked = 0, found = 0;
  for (int s = 1; s <= 10000; ++s) {
    eng.step();
    if (s % 50 != 0) continue;
    const ParticleArrays& p = eng.particles();
    std::uint64_t strict = 0, loose = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      for (std::size_t j = i + 1; j < p.size(); ++j) {
        if ((p.x[j] - p.x[i]).norm() >= reach) continue;
        WarmStart warm;
        NarrowPhaseStats stats;
        ContactPoint cp;
        particle_particle(shape, Pose{p.x[i], p.R[i]}, shape, Pose{p.x[j], p.R[j]}, warm, cp, stats);
        strict += cp.overlap > 1e-9 ? 1 : 0;
        loose += cp.overlap > -1e-9 ? 1 : 0;
      }
    }
    const std::uint64_t engine = eng.counters().contacts;
    EXPECT_GE(engine, strict) << "step " << s;
    EXPECT_LE(engine, loose) << "step " << s;
    ++checked;
    found += engine;
  }
  std::printf("  %llu checks, %llu touching pairs in all\n", static_cast<unsigned long long>(checked),
              static_cast<unsigned long long>(found));
  EXPECT_GT(found, 1000u);  // a packed bed, not a gas
}

// Scenario: the same pour with one and with two threads gives bit-identical states (contacts
// are summed in a fixed order whatever the thread count).
TEST(Collision, BitIdenticalAcrossThreadCounts) {
  auto run = [](int threads) {
    omp_set_num_threads(threads);
    Engine eng = poured_box(40, 9, Vec3(0.015, 0.015, 0.04));
    for (int s = 0; s < 3000; ++s) eng.step();
    return eng.particles();
  };
  const ParticleArrays a = run(1), b = run(2);
  omp_set_num_threads(omp_get_num_procs());
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.x[i], b.x[i]) << i;
    EXPECT_EQ(a.v[i], b.v[i]) << i;
    EXPECT_EQ(a.L[i], b.L[i]) << i;
  }
}

// Scenario: asking for more particles than a region holds is an error that says so, after a
// bounded number of attempts: no hang.
TEST(Insertion, RegionTooSmallIsAClearError) {
  SceneSpec spec;
  const ContactLaw l = law(7000.0, 2000.0, 0.9, 0.3);
  const Vec3 lo(0, 0, 0), hi(0.01, 0.01, 0.01);
  spec.settings = settings(2e-5, Vec3::Zero(), l, l, lo, hi);
  Engine eng = make_engine(spec);
  InsertionSpec ins;
  ins.count = 500;
  ins.lo = lo;
  ins.hi = hi;
  try {
    insert_particles(eng, ins);
    FAIL() << "expected an InsertionError";
  } catch (const InsertionError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("of 500"), std::string::npos) << msg;
    EXPECT_NE(msg.find("too small"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace bedsim::dem
