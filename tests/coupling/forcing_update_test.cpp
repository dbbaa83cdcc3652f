// The gas's coefficients per coupling step (coupling.forcing_update = "coupling-step",
// docs/coupling.md "Coefficients per coupling step"): beta and h A are evaluated at the first DEM
// step of each coupling step and held over its others, the forces still act on the current slip
// and temperature, and the exchange with the gas stays exact.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "../engine/scene_support.hpp"
#include "engine/engine.hpp"
#include "io/case_config.hpp"

namespace bedsim::dem {
namespace {

constexpr int kSubsteps = 5;     // DEM steps per coupling step (the paper's cases)
constexpr int kEveryStep = 0;    // dem.forcing_hold_steps: coupling.forcing_update = "dem-step"
constexpr int kHeld = kSubsteps - 1;  // and "coupling-step" (the case reader sets it so)
constexpr int kCouplings = 6;    // coupling steps per run
constexpr double kDt = 2e-5;     // s
constexpr double kGasT = 400.0;  // K
constexpr double kHeatCapacity = 1500.0;  // J/(kg K), the pellet's

// One elongated pellet (semi-axes 0.5, 0.5 and 1.5 mm, blockiness 8 along its axis, a wood-like
// 700 kg/m^3 and 1500 J/(kg K)) thrown at 3 m/s through still air at 400 K while it tumbles at
// 400 rad/s, so that both its slip (the drag decelerates it) and its orientation to the slip
// (the shadow and phi_perp) change from one DEM step to the next; no gravity, no walls, no
// neighbours.
Engine pellet_in_still_gas(int hold_steps) {
  test::SceneSpec spec;
  spec.shape = ShapeParams{0.5e-3, 0.5e-3, 1.5e-3, 8.0, 2.0};
  spec.materials[0].density = 700.0;
  spec.materials[0].heat_capacity = kHeatCapacity;
  spec.materials[0].conductivity = 0.2;
  const ContactLaw l = test::law(1000.0, 300.0, 0.9, 0.3);
  spec.settings = test::settings(kDt, Vec3::Zero(), l, l, Vec3::Constant(-0.01), Vec3::Constant(0.01));
  spec.settings.heat.enabled = true;
  spec.settings.heat.particle_particle = false;
  spec.settings.heat.particle_wall = false;
  spec.settings.forcing_hold_steps = hold_steps;
  Engine eng = test::make_engine(spec);
  eng.add_particle(0, Vec3::Zero(), Quat::Identity(), Vec3(3.0, 0.0, 0.5), Vec3(0.0, 400.0, 0.0),
                   300.0);
  test::uniform_gas(eng, test::GasState{Vec3::Zero(), kGasT, 0.88, 2.3e-5, 0.034, 1014.0, 0.9}, true,
                    true);
  return eng;
}

struct Track {
  std::vector<double> beta, hA, speed;  // after each DEM step
  double momentum_error = 0.0;          // worst coupling step, relative (below)
  double heat_error = 0.0;              // K (the temperatures' round-off, some 1e-13 K, below)
  double heat_rise = 1e300;             // K, the least rise of a coupling step
};

// Steps the engine as bedsim-dem does (the exchange reset when the gas's fields come, then the
// coupling step's DEM steps) and checks each coupling step's balance with the gas: the
// pellet's momentum change against the drag and buoyancy integrals the gas is owed (u = 0:
// m dv = -int beta v dt + int F_b dt), its heat against int h A (T_f - T_p) dt.
Track run(Engine& eng) {
  Track tr;
  const double m = eng.types()[0].mass;
  const double mc = m * kHeatCapacity;
  for (int k = 0; k < kCouplings; ++k) {
    eng.exchange().reset(eng.size());
    const Vec3 v0 = eng.particles().v[0];
    const double T0 = eng.particles().temperature[0];
    for (int s = 0; s < kSubsteps; ++s) {
      eng.step();
      tr.beta.push_back(eng.particles().beta[0]);
      tr.hA.push_back(eng.particles().hA[0]);
      tr.speed.push_back(eng.particles().v[0].norm());
    }
    const ExchangeIntegrals& x = eng.exchange();
    const Vec3 dp = m * (eng.particles().v[0] - v0);
    const Vec3 owed = -x.beta_v[0] + x.buoyancy[0];
    tr.momentum_error = std::max(tr.momentum_error, (dp - owed).norm() / dp.norm());
    const double dq = mc * (eng.particles().temperature[0] - T0);
    const double received = kGasT * x.hA[0] - x.hA_Tp[0];
    tr.heat_error = std::max(tr.heat_error, std::abs(dq - received) / mc);
    tr.heat_rise = std::min(tr.heat_rise, std::abs(dq) / mc);
  }
  return tr;
}

// Scenario: the tumbling pellet's beta and h A change at every DEM step with the coefficients
// evaluated per DEM step (by about 1 % within a coupling step; the test asks > 1e-4, its
// sensitivity), and stay exactly those of the coupling step's first DEM step with them
// evaluated per coupling step, where the first DEM step's are the per-step run's (the same
// state: bit for bit). The exchange balances to round-off either way, and the held
// coefficients move the pellet's speed and heat-up over the 6 coupling steps by less than 1 %
// of their change (held, the coefficients are off by part of their 1 % for 4 of 5 steps;
// measured: 0.3 % and 0.2 %).
TEST(ForcingUpdate, CouplingStepHoldsBetaAndConductanceOverItsDemSteps) {
  Engine every = pellet_in_still_gas(kEveryStep);
  Engine held = pellet_in_still_gas(kHeld);
  const Track a = run(every);
  const Track b = run(held);
  ASSERT_EQ(a.beta.size(), static_cast<std::size_t>(kSubsteps * kCouplings));
  EXPECT_EQ(a.beta[0], b.beta[0]);
  EXPECT_EQ(a.hA[0], b.hA[0]);
  double change_beta = 0.0, change_hA = 0.0;
  for (int k = 0; k < kCouplings; ++k) {
    const std::size_t first = static_cast<std::size_t>(k * kSubsteps);
    for (int s = 1; s < kSubsteps; ++s) {
      const std::size_t i = first + static_cast<std::size_t>(s);
      EXPECT_EQ(b.beta[i], b.beta[first]) << "coupling step " << k << ", DEM step " << s;
      EXPECT_EQ(b.hA[i], b.hA[first]) << "coupling step " << k << ", DEM step " << s;
      change_beta = std::max(change_beta, std::abs(a.beta[i] / a.beta[first] - 1.0));
      change_hA = std::max(change_hA, std::abs(a.hA[i] / a.hA[first] - 1.0));
    }
  }
  EXPECT_GT(change_beta, 1e-4);
  EXPECT_GT(change_hA, 1e-4);
  // Relative to a coupling step's momentum change, 1.4e-3 of the momentum: its round-off
  // (1e-16 of a 3 m/s velocity) is some 1e-13 of it.
  EXPECT_LT(a.momentum_error, 1e-11);
  EXPECT_LT(b.momentum_error, 1e-11);
  // The heat in kelvin of the pellet: its temperatures near 300 K carry some 3e-14 K of
  // round-off a step (1.5e-13 K over a coupling step's 5; measured 9e-14 K), against a rise of
  // several 1e-3 K a coupling step.
  EXPECT_LT(a.heat_error, 1e-12);
  EXPECT_LT(b.heat_error, 1e-12);
  EXPECT_GT(b.heat_rise, 1e-4);
  const double dv = Vec3(3.0, 0.0, 0.5).norm() - a.speed.back();
  EXPECT_GT(dv, 0.0);
  EXPECT_NEAR(b.speed.back(), a.speed.back(), 0.01 * dv);
  const double dT_a = every.particles().temperature[0] - 300.0;
  const double dT_b = held.particles().temperature[0] - 300.0;
  EXPECT_GT(dT_a, 0.0);
  EXPECT_NEAR(dT_b, dT_a, 0.01 * dT_a);
}

// Scenario: a state saved in the middle of a coupling step (after 2 of its 5 DEM steps) and
// loaded into a new engine goes on as the uninterrupted one, bit for bit: what the held
// coefficients need (the pellet's beta, h A, buoyancy and the exchange's elapsed time) is in
// the state, as a checkpoint's resume needs.
TEST(ForcingUpdate, HeldCoefficientsResumeBitIdenticalFromAStateMidCouplingStep) {
  Engine uninterrupted = pellet_in_still_gas(kHeld);
  Engine first = pellet_in_still_gas(kHeld);
  uninterrupted.exchange().reset(1);
  first.exchange().reset(1);
  for (int s = 0; s < 2; ++s) {
    uninterrupted.step();
    first.step();
  }
  Engine::State state;
  first.save_state(state);
  Engine resumed = pellet_in_still_gas(kHeld);
  resumed.load_state(state);
  for (int s = 2; s < kSubsteps; ++s) {
    uninterrupted.step();
    resumed.step();
  }
  const ParticleArrays& u = uninterrupted.particles();
  const ParticleArrays& r = resumed.particles();
  EXPECT_EQ(u.beta[0], r.beta[0]);
  EXPECT_EQ(u.hA[0], r.hA[0]);
  for (int d = 0; d < 3; ++d) {
    EXPECT_EQ(u.v[0][d], r.v[0][d]);
    EXPECT_EQ(u.x[0][d], r.x[0][d]);
    EXPECT_EQ(uninterrupted.exchange().beta_v[0][d], resumed.exchange().beta_v[0][d]);
  }
  EXPECT_EQ(u.temperature[0], r.temperature[0]);
  EXPECT_EQ(uninterrupted.exchange().hA_Tp[0], resumed.exchange().hA_Tp[0]);
}

// Scenario: an engine stepped without resets of the exchange (a benchmark, a test, a driver
// that never receives the gas) does not keep its first coefficients: it evaluates them afresh
// every kSubsteps steps, at the steps a coupling step's first would be, and holds them between,
// where the per-step run's change (above: 1 % within a coupling step) shows it would see them
// move. The first evaluation of each block is the per-step run's at the same state only up to
// the differences the holds made before it, so each block is checked against its own start.
TEST(ForcingUpdate, AnEngineSteppedWithoutResetsEvaluatesAfreshEveryHoldPlusOneSteps) {
  Engine held = pellet_in_still_gas(kHeld);
  held.exchange().reset(1);
  std::vector<double> beta, hA;
  for (int s = 0; s < 3 * kSubsteps; ++s) {
    held.step();
    beta.push_back(held.particles().beta[0]);
    hA.push_back(held.particles().hA[0]);
  }
  for (int block = 0; block < 3; ++block) {
    const std::size_t first = static_cast<std::size_t>(block * kSubsteps);
    for (int s = 1; s < kSubsteps; ++s) {
      EXPECT_EQ(beta[first + s], beta[first]) << "block " << block << ", step " << s;
      EXPECT_EQ(hA[first + s], hA[first]) << "block " << block << ", step " << s;
    }
    if (block > 0) {
      // Evaluated afresh: the tumbling pellet's coefficients have moved since the last block.
      EXPECT_GT(std::abs(beta[first] / beta[first - kSubsteps] - 1.0), 1e-4) << "block " << block;
      EXPECT_GT(std::abs(hA[first] / hA[first - kSubsteps] - 1.0), 1e-4) << "block " << block;
    }
  }
}

// Scenario: the case key. Expectations: "coupling-step" holds the coefficients over the coupling
// step's DEM steps less one (dt_cfd / dt = 5: 4; = 1: none), "dem-step" and no key hold none,
// and another word is an error naming the file, the key and the choices.
TEST(ForcingUpdate, TheCaseKeySetsTheHoldFromTheCouplingStep) {
  auto hold = [](const std::string& coupling) {
    const std::string text = test::case_text("", "[coupling]\n" + coupling);
    return read_dem_case(toml::parse(text), "pins.toml", std::make_shared<config::Consumed>())
        .settings.forcing_hold_steps;
  };
  EXPECT_EQ(hold("dt_cfd = 1e-4\nforcing_update = \"coupling-step\"\n"), 4);
  EXPECT_EQ(hold("dt_cfd = 2e-5\nforcing_update = \"coupling-step\"\n"), 0);
  EXPECT_EQ(hold("dt_cfd = 1e-4\nforcing_update = \"dem-step\"\n"), 0);
  EXPECT_EQ(hold("dt_cfd = 1e-4\n"), 0);
  try {
    hold("dt_cfd = 1e-4\nforcing_update = \"sometimes\"\n");
    ADD_FAILURE() << "an unknown forcing_update was accepted";
  } catch (const config::CaseError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("pins.toml"), std::string::npos) << what;
    EXPECT_NE(what.find("coupling.forcing_update"), std::string::npos) << what;
    EXPECT_NE(what.find("coupling-step"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace bedsim::dem
