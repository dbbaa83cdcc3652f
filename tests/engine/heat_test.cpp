// Particle heat transfer in the engine: conduction between particles and with walls,
// convection from a prescribed gas, energy accounting (MODEL.md section 3).
#include <gtest/gtest.h>

#include <cmath>

#include "engine/insertion.hpp"
#include "heat/conduction.hpp"
#include "scene_support.hpp"

namespace bedsim::dem {
namespace {

using namespace bedsim::dem::test;

// A stack on an adiabatic floor: a cylinder standing on its end, a second one standing on it;
// the contact between them carries the weight of the upper one, m g.
struct Stack {
  SceneSpec spec;
  double k = 16.3e3;  // a conductive material, so the relaxation shows within a few seconds
  Engine make(WallThermal floor, double T_floor) {
    spec.materials[0].conductivity = k;
    const ContactLaw l = law(7000.0, 2000.0, 0.3, 0.3);  // strong damping: rests quickly
    spec.walls = {plane(Vec3::Zero(), Vec3::UnitZ(), floor, T_floor)};
    spec.walls[0].material = 0;
    spec.settings = settings(2e-5, Vec3(0, 0, -9.81), l, l, Vec3(-0.02, -0.02, 0), Vec3(0.02, 0.02, 0.05));
    return make_engine(spec);
  }
};

// Scenario: two cylinders pressed together by a known force (the upper one's weight). The
// conductance Q / (T_j - T_i) equals 4 k_i k_j / (k_i + k_j) R_c with R_c of Eq. 22 computed
// here; the temperature difference then decays as exp(-G t (1/(m_i c_i) + 1/(m_j c_j))).
TEST(HeatTransfer, PairConductanceAndRelaxation) {
  Stack st;
  Engine eng = st.make(WallThermal::Adiabatic, 0.0);
  const Quat up = Quat::Identity();
  eng.add_particle(0, Vec3(0, 0, 3e-3), up, Vec3::Zero(), Vec3::Zero(), 300.0);
  eng.add_particle(0, Vec3(0, 0, 9e-3), up, Vec3::Zero(), Vec3::Zero(), 300.0);
  eng.settings().heat.enabled = false;
  for (int s = 0; s < 25000; ++s) eng.step();  // come to rest
  ASSERT_LT(eng.max_speed(), 1e-5);
  eng.settings().heat.enabled = true;
  eng.temperatures()[0] = 300.0;
  eng.temperatures()[1] = 400.0;
  eng.step();
  const ParticleType& t = eng.types()[0];
  const Material& m = eng.materials()[0];
  const double F = t.mass * 9.81;
  const double R_c = std::cbrt(0.75 * (t.equivalent_radius / 2.0) * 2.0 * m.compliance() * F);
  const double G = 4.0 * m.conductivity * m.conductivity / (2.0 * m.conductivity) * R_c;
  const double dT0 = eng.particles().temperature[1] - eng.particles().temperature[0];
  const double measured = eng.particles().q_pp[0] / dT0;
  EXPECT_NEAR(measured, G, 2e-3 * G);  // the force is m g up to the residual vibration
  const double rate = G * 2.0 / (t.mass * m.heat_capacity);
  const double duration = 1.0;
  const int steps = static_cast<int>(duration / eng.settings().dt);
  for (int s = 0; s < steps; ++s) eng.step();
  const double dT = eng.particles().temperature[1] - eng.particles().temperature[0];
  const double expected = dT0 * std::exp(-rate * duration);
  EXPECT_GT(rate * duration, 0.5);  // a real decay, not a few percent
  EXPECT_NEAR(dT, expected, 2e-3 * dT0);
  // The pair's energy is conserved (adiabatic floor).
  EXPECT_NEAR(eng.particles().temperature[0] + eng.particles().temperature[1], 700.0, 1e-9);
}

// Scenario: a cylinder standing on an isothermal floor follows the analytic exponential
// T_w + (T0 - T_w) exp(-G t / (m c)), G with the wall as a sphere of infinite radius; on an
// adiabatic floor its temperature does not change at all.
TEST(HeatTransfer, ParticleOnIsothermalAndAdiabaticWalls) {
  for (WallThermal kind : {WallThermal::Isothermal, WallThermal::Adiabatic}) {
    Stack st;
    Engine eng = st.make(kind, 373.15);
    eng.add_particle(0, Vec3(0, 0, 3e-3), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), 298.15);
    eng.settings().heat.enabled = false;
    for (int s = 0; s < 25000; ++s) eng.step();
    eng.settings().heat.enabled = true;
    const ParticleType& t = eng.types()[0];
    const Material& m = eng.materials()[0];
    const double R_c = std::cbrt(0.75 * t.equivalent_radius * 2.0 * m.compliance() * t.mass * 9.81);
    const double G = 2.0 * m.conductivity * R_c;
    const double mc = t.mass * m.heat_capacity;
    const double duration = 1.0;
    const int steps = static_cast<int>(duration / eng.settings().dt);
    for (int s = 0; s < steps; ++s) eng.step();
    const double T = eng.particles().temperature[0];
    if (kind == WallThermal::Isothermal) {
      const double expected = 373.15 + (298.15 - 373.15) * std::exp(-G * duration / mc);
      EXPECT_GT(G * duration / mc, 0.5);
      EXPECT_NEAR(T, expected, 2e-3 * 75.0);
      EXPECT_NEAR(eng.heat_totals().wall_energy, mc * (T - 298.15), 1e-9 * mc * 75.0);
    } else {
      EXPECT_EQ(T, 298.15);
    }
  }
}

// Scenario: a cylinder held at rest (no drag, no gravity) in a uniform hot stream heats as
// the lumped solution T_f - (T_f - T_0) exp(-h A t / (m c_p)) with h from the Nusselt
// correlation at the stream's Reynolds number (computed here from MODEL.md Eq. 26).
TEST(HeatTransfer, ParticleInHotStreamFollowsLumpedSolution) {
  SceneSpec spec;
  const ContactLaw l = law(7000.0, 2000.0, 0.9, 0.3);
  spec.settings = settings(1e-4, Vec3::Zero(), l, l, Vec3(-0.01, -0.01, -0.01), Vec3(0.01, 0.01, 0.01));
  Engine eng = make_engine(spec);
  eng.add_particle(0, Vec3::Zero(), axis_to(Vec3::UnitX()), Vec3::Zero(), Vec3::Zero(), 298.15);
  FluidForcing& f = eng.fluid();
  f.active = true;
  f.drag = false;
  f.buoyancy = false;
  f.resize(1);
  const double u = 2.0, T_f = 373.15, rho = 0.946, mu = 2.17e-5, k_f = 0.0317, cp = 1010.0;
  f.velocity[0] = Vec3(0, 0, u);
  f.temperature[0] = T_f;
  f.density[0] = rho;
  f.viscosity[0] = mu;
  f.conductivity[0] = k_f;
  f.heat_capacity[0] = cp;
  f.voidage[0] = 1.0;
  const Shape& s = eng.types()[0].shape;
  const double d = s.equivalent_diameter(), phi = s.sphericity();
  const double phi_perp = s.crosswise_sphericity(Vec3::UnitX());  // flow across the axis
  const double Re = rho * d * u / mu, Pr = mu * cp / k_f;
  const double Nu = 1.76 + 0.55 * phi * std::cbrt(Pr) * std::sqrt(Re) / std::pow(phi_perp, 0.075) +
                    0.014 * std::cbrt(Pr) * std::pow(Re, 2.0 / 3.0) * std::pow(phi / phi_perp, 7.2);
  const double hA = Nu * k_f / d * s.surface_area();
  const double mc = eng.types()[0].mass * eng.materials()[0].heat_capacity;
  const double duration = 20.0;
  for (int step = 0; step < static_cast<int>(duration / 1e-4); ++step) eng.step();
  const double expected = T_f - (T_f - 298.15) * std::exp(-hA * duration / mc);
  EXPECT_NEAR(eng.particles().temperature[0], expected, 1e-3 * (T_f - 298.15));
  EXPECT_EQ(eng.particles().x[0], Vec3::Zero());  // held: no drag, no gravity
}

// Scenario: a random packed bed of 150 cylinders with random temperatures in a closed,
// adiabatic box, heat on, two threads: the particles' thermal energy stays constant to
// 1e-10 relative over 1e4 steps (particle-particle exchanges cancel pairwise), and the
// accounting reports the particle-particle sum as zero to round-off.
TEST(HeatTransfer, AdiabaticBedConservesThermalEnergy) {
  Engine eng = poured_box(150, 5, Vec3(0.02, 0.02, 0.05), 0.5);
  eng.settings().heat.enabled = false;
  for (int s = 0; s < 10000; ++s) eng.step();  // pour into a bed
  eng.settings().heat.enabled = true;
  std::uint64_t state = 77;
  for (double& T : eng.temperatures()) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    T = 300.0 + 100.0 * (static_cast<double>(state >> 11) * 0x1.0p-53);
  }
  const std::vector<double> T_start = eng.particles().temperature;
  eng.reset_heat_integrals();
  const double e0 = eng.thermal_energy();
  std::uint64_t contacts = 0;
  for (int s = 0; s < 10000; ++s) {
    eng.step();
    contacts += eng.counters().contacts;
  }
  EXPECT_GT(contacts, 100000u);
  EXPECT_NEAR(eng.thermal_energy(), e0, 1e-10 * e0);
  const HeatTotals h = eng.heat_totals();
  EXPECT_LT(std::abs(h.pp_sum), 1e-12 * h.pp_abs + 1e-300);
  EXPECT_GT(h.pp_abs, 0.0);
  // The particles did exchange heat.
  double changed = 0.0;
  for (std::size_t i = 0; i < T_start.size(); ++i) {
    changed = std::max(changed, std::abs(eng.particles().temperature[i] - T_start[i]));
  }
  EXPECT_GT(changed, 1e-6);
}

}  // namespace
}  // namespace bedsim::dem
