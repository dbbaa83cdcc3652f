// The frozen bed (engine.hpp, docs/heat.md "Frozen bed"): a bed at rest keeps its contact
// network and integrates only Eq. 4 on it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <unistd.h>

#include "io/checkpoint.hpp"
#include "scene_support.hpp"

namespace bedsim::dem {
namespace {

using namespace bedsim::dem::test;

constexpr double kFloor = 373.15;  // K, the isothermal floor

// 150 of the paper's cylinders poured cold into a 20 x 20 x 50 mm box until at rest, then the
// floor made isothermal at kFloor and the particles given random temperatures in 300-400 K.
Engine pour_and_heat() {
  Engine eng = poured_box(150, 5, Vec3(0.02, 0.02, 0.05), 0.5);
  eng.settings().heat.enabled = false;
  for (int s = 0; s < 40000 && (s < 10000 || eng.max_speed() > 5e-3); ++s) eng.step();
  EXPECT_LT(eng.max_speed(), 5e-3) << "the bed did not come to rest";
  for (std::size_t k = 0; k < eng.walls().size(); ++k) {
    Wall w = eng.walls()[k];
    if (w.direction.z() > 0.5) {
      w.thermal = WallThermal::Isothermal;
      w.temperature = kFloor;
      w.material = 0;
      eng.set_wall(k, w);
    }
  }
  eng.settings().heat.enabled = true;
  std::uint64_t state = 91;
  for (double& T : eng.temperatures()) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    T = 300.0 + 100.0 * (static_cast<double>(state >> 11) * 0x1.0p-53);
  }
  return eng;
}

// The pour takes most of these tests' time: it is done once, each test gets a copy.
Engine settled_bed() {
  static const Engine bed = pour_and_heat();
  return bed;
}

// Scenario: the same settled bed heated for 0.2 s by its floor and its contacts, once with full
// DEM steps (2e-5 s, contacts re-detected every step) and once frozen, in heat steps of 0.01 s.
// The heat from the floor agrees within 2 % (measured 0.5 %) and the particles' temperature
// changes within 10 % RMS (measured 6 %: the "resting" full-DEM bed still moves at up to 5 mm/s,
// its contact count flickers between 359 and 366 against the frozen 360, and a flickering
// contact between particles 100 K apart moves their temperatures; Euler's error at 0.01 s is
// far smaller). The frozen bed does not move, and its thermal energy changes by exactly what
// the floor gave (particle-particle exchanges cancel): 1e-10 relative to the thermal energy.
TEST(FrozenBed, AgreesWithTheFullDemAndConservesEnergy) {
  Engine full = settled_bed();
  Engine frozen = full;
  const std::vector<double> T0 = full.particles().temperature;
  const std::vector<Vec3> x0 = full.particles().x;
  frozen.freeze();
  ASSERT_TRUE(frozen.frozen());
  EXPECT_GT(frozen.thermal_rate_max(), 0.0);
  full.reset_heat_integrals();
  frozen.reset_heat_integrals();
  const double e0 = frozen.thermal_energy();
  for (int s = 0; s < 10000; ++s) full.step();
  for (int s = 0; s < 20; ++s) frozen.frozen_step(500);
  EXPECT_NEAR(frozen.time(), full.time(), 1e-12);
  double change2 = 0.0, diff2 = 0.0, diff_max = 0.0, moved = 0.0;
  for (std::size_t i = 0; i < T0.size(); ++i) {
    ASSERT_EQ(full.particles().id[i], frozen.particles().id[i]);
    const double d = full.particles().temperature[i] - frozen.particles().temperature[i];
    change2 += std::pow(full.particles().temperature[i] - T0[i], 2);
    diff2 += d * d;
    diff_max = std::max(diff_max, std::abs(d));
    moved = std::max(moved, (frozen.particles().x[i] - x0[i]).norm());
  }
  const double n = static_cast<double>(T0.size());
  const double change_rms = std::sqrt(change2 / n), diff_rms = std::sqrt(diff2 / n);
  EXPECT_GT(change_rms, 1e-3);  // the bed did exchange heat
  EXPECT_LT(diff_rms, 0.1 * change_rms) << "largest difference " << diff_max << " K";
  EXPECT_NEAR(frozen.heat_totals().wall_energy, full.heat_totals().wall_energy,
              0.02 * full.heat_totals().wall_energy);
  EXPECT_EQ(moved, 0.0);
  const HeatTotals h = frozen.heat_totals();
  EXPECT_GT(h.wall_energy, 0.0);
  EXPECT_NEAR(frozen.thermal_energy() - e0, h.wall_energy + h.pp_energy, 1e-10 * e0);
  EXPECT_LT(std::abs(h.pp_energy), 1e-10 * e0);
}

// Scenario: explicit Euler on the frozen network (no gas). A step of 1 / thermal_rate_max makes
// every new temperature a convex combination of the old ones and the floor's, so no particle
// leaves [min, max] of the start temperatures and the floor over 200 such steps. A step of
// 4 / thermal_rate_max exceeds twice the inverse of the largest eigenvalue of M^-1 L (which is
// at least the largest diagonal entry, the rate): the error mode grows by at least 3 per step
// and within 200 steps some temperature is more than 1000 K away.
TEST(FrozenBed, HeatStepBeyondTheExplicitLimitDivergesAndWithinItStaysBounded) {
  Engine bed = settled_bed();
  bed.freeze();
  const double dt = bed.settings().dt;
  const double rate = bed.thermal_rate_max();
  ASSERT_GT(rate, 0.0);
  const auto steps_for = [&](double seconds) {
    return static_cast<std::uint64_t>(std::floor(seconds / dt));
  };
  const std::vector<double>& T0 = bed.particles().temperature;
  const double lo = std::min(*std::min_element(T0.begin(), T0.end()), kFloor);
  const double hi = std::max(*std::max_element(T0.begin(), T0.end()), kFloor);
  Engine stable = bed, unstable = bed;
  for (int s = 0; s < 200; ++s) stable.frozen_step(steps_for(1.0 / rate));
  for (double T : stable.particles().temperature) {
    EXPECT_GE(T, lo - 1e-9 * hi);
    EXPECT_LE(T, hi + 1e-9 * hi);
  }
  double worst = 0.0;
  for (int s = 0; s < 200; ++s) unstable.frozen_step(steps_for(4.0 / rate));
  for (double T : unstable.particles().temperature) {
    worst = std::max(worst, std::isfinite(T) ? std::abs(T - kFloor) : 1e300);
  }
  EXPECT_GT(worst, 1000.0);
}

// Scenario: a frozen bed written to a checkpoint file and read into a new engine, then both
// take 10 frozen steps: temperatures bit-identical. Thawed, the bed takes full DEM steps again
// and, at rest on its contacts, stays at rest (below 1 cm/s, the settling criterion, after
// 0.02 s; the unfrozen bed itself jiggles at up to 6 mm/s).
TEST(FrozenBed, CheckpointRoundTripIsBitIdenticalAndTheBedThaws) {
  Engine bed = settled_bed();
  bed.freeze();
  bed.frozen_step(100);
  Engine::State state;
  bed.save_state(state);
  const std::string path =
      (std::filesystem::temp_directory_path() / ("bedsim-frozen-" + std::to_string(::getpid()) + ".state")).string();
  write_checkpoint(path, state, {{"coupling_step", 1.0}}, "hash");
  CheckpointExtras extras;
  const Engine::State back = read_checkpoint(path, "hash", extras);
  std::remove(path.c_str());
  Engine copy = settled_bed();
  copy.load_state(back);
  ASSERT_TRUE(copy.frozen());
  for (int s = 0; s < 10; ++s) {
    bed.frozen_step(250);
    copy.frozen_step(250);
  }
  for (std::size_t i = 0; i < bed.size(); ++i) {
    ASSERT_EQ(bed.particles().temperature[i], copy.particles().temperature[i]) << "particle " << i;
  }
  EXPECT_THROW(bed.step(), std::logic_error);
  bed.thaw();
  EXPECT_FALSE(bed.frozen());
  for (int s = 0; s < 1000; ++s) bed.step();
  EXPECT_LT(bed.max_speed(), 1e-2);
}

}  // namespace
}  // namespace bedsim::dem
