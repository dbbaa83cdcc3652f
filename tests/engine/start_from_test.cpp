// Engine::start_from: a new start from another run's state (bedsim run --from), the contact
// history afresh.
#include <gtest/gtest.h>

#include <cstdio>
#include <stdexcept>

#include "scene_support.hpp"

namespace bedsim::dem {
namespace {

using namespace bedsim::dem::test;

bool same_motion(const Engine& a, const Engine& b) {
  const ParticleArrays &p = a.particles(), &q = b.particles();
  if (p.size() != q.size()) return false;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.x[i] != q.x[i] || p.v[i] != q.v[i] || p.L[i] != q.L[i] || p.q[i].coeffs() != q.q[i].coeffs()) {
      return false;
    }
  }
  return true;
}

// Scenario: 40 cylinders falling freely in a tall box (no contact yet, none in the steps
// compared), cut after 100 steps; one engine continues, a second starts from the cut's state.
// Expectation: bit-identical motion for 300 steps: without contacts there is no history to
// lose, so a fresh neighbour list and fresh springs change nothing (independent of the list's
// build: no pair contributes a force). The clock and the particles' ids carry over.
TEST(StartFrom, FreeFlightContinuesBitForBit) {
  const Vec3 hi(0.04, 0.04, 0.4);
  Engine a = poured_box(40, 5, hi);
  for (int s = 0; s < 100; ++s) a.step();
  Engine::State cut;
  a.save_state(cut);
  Engine b = poured_box(40, 99, hi);  // another scene of the same types and walls
  b.start_from(cut, a.time());
  EXPECT_EQ(b.time(), a.time());
  EXPECT_EQ(b.particles().id, a.particles().id);
  for (int s = 0; s < 300; ++s) {
    a.step();
    b.step();
    ASSERT_EQ(a.counters().contacts + a.counters().wall_contacts, 0u) << "step " << s;
  }
  EXPECT_TRUE(same_motion(a, b));
}

// Scenario: 120 cylinders poured and at rest on the floor of a box, their contacts holding
// tangential springs; one engine continues, a second starts from the state. Expectations: the
// start differs from the continuation (its springs begin at zero: the test can tell a reset
// from a copy), but only by the bed's settling anew: after 0.02 s no particle has moved by
// more than 2 % of its radius (a = 1 mm) from where the continuation has it (the springs hold
// at most friction x normal force / k_t, a few micrometres here; measured 2.6 micrometres).
TEST(StartFrom, ARestingBedSettlesAnewByLessThanItsOverlaps) {
  const Vec3 hi(0.02, 0.02, 0.06);
  Engine a = poured_box(120, 3, hi);
  for (int s = 0; s < 40000 && !(s > 5000 && a.max_speed() < 5e-3); ++s) a.step();
  ASSERT_LT(a.max_speed(), 5e-3);
  Engine::State cut;
  a.save_state(cut);
  Engine b = poured_box(120, 3, hi);
  b.start_from(cut, a.time());
  for (int s = 0; s < 1000; ++s) {
    a.step();
    b.step();
  }
  EXPECT_FALSE(same_motion(a, b));
  double moved = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    moved = std::max(moved, (a.particles().x[i] - b.particles().x[i]).norm());
  }
  EXPECT_LT(moved, 0.02 * 1e-3);
  std::printf("largest displacement from the continuation: %.3g m; fastest %.3g m/s (continuation %.3g m/s)\n",
              moved, b.max_speed(), a.max_speed());
}

// Scenario: the state of a lumped bed whose gas coupling uses the projected area and the
// non-spherical Nusselt correlation, started in an engine set to the equivalent sphere's area,
// Ranz-Marshall and radial shells (a --from run with those keys changed). Expectations: the
// new engine's models apply (the state's settings do not come with it); each particle's shells
// start at its temperature (its volume mean is the state's temperature, to round-off).
TEST(StartFrom, TheEnginesOwnGasAndHeatModelsApply) {
  const Vec3 hi(0.02, 0.02, 0.06);
  Engine a = poured_box(20, 1, hi);
  Engine::State cut;
  a.save_state(cut);
  for (std::size_t i = 0; i < cut.particles.size(); ++i) {
    cut.particles.temperature[i] = 300.0 + static_cast<double>(i);
  }
  SceneSpec spec;
  const ContactLaw l = law(7000.0, 2000.0, 0.9, 0.3);
  spec.walls = box_walls(Vec3::Zero(), hi);
  spec.settings = settings(2e-5, Vec3(0, 0, -9.81), l, l, Vec3::Zero(), hi);
  spec.settings.heat.intra_particle = IntraParticle::Shells;
  Engine b = make_engine(spec);
  b.fluid().drag_area = DragReferenceArea::EquivalentSphere;
  b.fluid().nusselt = NusseltCorrelation::RanzMarshall;
  b.start_from(cut, a.time());
  EXPECT_EQ(b.fluid().drag_area, DragReferenceArea::EquivalentSphere);
  EXPECT_EQ(b.fluid().nusselt, NusseltCorrelation::RanzMarshall);
  ASSERT_EQ(b.size(), a.size());
  for (std::size_t i = 0; i < b.size(); ++i) {
    EXPECT_NEAR(b.mean_temperature(i), 300.0 + static_cast<double>(i), 1e-9) << "particle " << i;
  }
}

// Scenario: a state of a box with six walls offered to a scene with five. Expectation:
// std::invalid_argument naming the walls; the engine is left as it was.
TEST(StartFrom, AStateOfOtherWallsIsRefused) {
  const Vec3 hi(0.02, 0.02, 0.06);
  Engine a = poured_box(20, 1, hi);
  Engine::State cut;
  a.save_state(cut);
  SceneSpec spec;
  const ContactLaw l = law(7000.0, 2000.0, 0.9, 0.3);
  spec.walls = box_walls(Vec3::Zero(), hi);
  spec.walls.pop_back();
  spec.settings = settings(2e-5, Vec3(0, 0, -9.81), l, l, Vec3::Zero(), hi);
  Engine five = make_engine(spec);
  try {
    five.start_from(cut, 0.0);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("walls"), std::string::npos) << e.what();
  }
  EXPECT_EQ(five.size(), 0u);
}

}  // namespace
}  // namespace bedsim::dem
