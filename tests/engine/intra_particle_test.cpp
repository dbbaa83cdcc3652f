// Temperature inside a particle: radial shells on the equal-volume sphere (engine.hpp,
// docs/heat.md "Inside a particle") against the analytic series for a sphere in a convective
// stream.
#include <gtest/gtest.h>

#include <cmath>

#include "scene_support.hpp"

namespace bedsim::dem {
namespace {

using namespace bedsim::dem::test;

/// The transient conduction in a sphere (radius R, conductivity k, diffusivity alpha) that
/// starts uniform and meets a stream through h: theta = (T - T_f) / (T_0 - T_f) as the series
/// sum_n C_n exp(-z_n^2 Fo) f_n with 1 - z_n cot z_n = Bi = h R / k, C_n = 4 (sin z - z cos z) /
/// (2 z - sin 2 z) (Incropera et al., Fundamentals of Heat and Mass Transfer, 6th ed., 5.6.3).
struct SphereSeries {
  std::vector<double> z, C;
  explicit SphereSeries(double bi, int terms = 60) {
    for (int n = 1; n <= terms; ++n) {
      // g(z) = z cos z - (1 - Bi) sin z changes sign once in ((n - 1) pi, n pi).
      double lo = (n - 1) * M_PI + 1e-12, hi = n * M_PI - 1e-12;
      const auto g = [bi](double x) { return x * std::cos(x) - (1.0 - bi) * std::sin(x); };
      for (int it = 0; it < 200; ++it) {
        const double mid = 0.5 * (lo + hi);
        ((g(lo) > 0.0) == (g(mid) > 0.0) ? lo : hi) = mid;
      }
      const double x = 0.5 * (lo + hi);
      z.push_back(x);
      C.push_back(4.0 * (std::sin(x) - x * std::cos(x)) / (2.0 * x - std::sin(2.0 * x)));
    }
  }
  double surface(double fo) const {
    double s = 0.0;
    for (std::size_t n = 0; n < z.size(); ++n) s += C[n] * std::exp(-z[n] * z[n] * fo) * std::sin(z[n]) / z[n];
    return s;
  }
  double centre(double fo) const {
    double s = 0.0;
    for (std::size_t n = 0; n < z.size(); ++n) s += C[n] * std::exp(-z[n] * z[n] * fo);
    return s;
  }
  double mean(double fo) const {
    double s = 0.0;
    for (std::size_t n = 0; n < z.size(); ++n) {
      s += C[n] * std::exp(-z[n] * z[n] * fo) * 3.0 * (std::sin(z[n]) - z[n] * std::cos(z[n])) /
           (z[n] * z[n] * z[n]);
    }
    return s;
  }
};

constexpr double kR = 5e-3, kT0 = 298.15, kTf = 373.15;

/// A 10 mm sphere of a wood-like material (700 kg/m^3, 1500 J/(kg K), k = 0.2 W/(m K)) held in
/// 2 m/s of 373 K air: h from the engine's correlation, Bi = h R / k about 1.2.
Engine sphere_in_stream(IntraParticle model, int shells) {
  SceneSpec spec;
  spec.shape = ShapeParams{kR, kR, kR, 2.0, 2.0};
  spec.materials[0].density = 700.0;
  spec.materials[0].heat_capacity = 1500.0;
  spec.materials[0].conductivity = 0.2;
  const ContactLaw l = law(7000.0, 2000.0, 0.9, 0.3);
  spec.settings = settings(1e-2, Vec3::Zero(), l, l, Vec3(-0.02, -0.02, -0.02), Vec3(0.02, 0.02, 0.02));
  spec.settings.heat.intra_particle = model;
  spec.settings.heat.shells = shells;
  Engine eng = make_engine(spec);
  eng.add_particle(0, Vec3::Zero(), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), kT0);
  uniform_gas(eng, GasState{Vec3(0, 0, 2.0), kTf, 0.946, 2.17e-5, 0.0317, 1010.0, 1.0}, false, false);
  return eng;
}

struct Errors {
  double surface = 0.0, centre = 0.0, mean = 0.0;  // largest |theta - theta_exact|
  double bi = 0.0;
};

/// Runs to Fo = 0.6 and compares with the series at Fo = 0.05, 0.1, 0.2, 0.4, 0.6.
Errors run(IntraParticle model, int shells) {
  Engine eng = sphere_in_stream(model, shells);
  const Material& m = eng.materials()[0];
  const double alpha = m.conductivity / (m.density * m.heat_capacity);
  eng.step();  // the first evaluation gives h A (constant: the gas and the slip do not change)
  const double h = eng.particles().hA[0] / (4.0 * M_PI * kR * kR);  // on the equal-volume sphere
  Errors e;
  e.bi = h * kR / m.conductivity;
  const SphereSeries series(e.bi);
  const double dt = eng.settings().dt;
  const auto theta = [](double T) { return (T - kTf) / (kT0 - kTf); };
  for (double fo : {0.05, 0.1, 0.2, 0.4, 0.6}) {
    const double t = fo * kR * kR / alpha;
    while (eng.time() < t - 0.5 * dt) eng.step();
    const double fo_now = eng.time() * alpha / (kR * kR);
    e.surface = std::max(e.surface, std::abs(theta(eng.particles().temperature[0]) - series.surface(fo_now)));
    e.mean = std::max(e.mean, std::abs(theta(eng.mean_temperature(0)) - series.mean(fo_now)));
    if (model == IntraParticle::Shells) {
      e.centre = std::max(e.centre, std::abs(theta(eng.particles().shell[0].T[0]) - series.centre(fo_now)));
    }
  }
  return e;
}

// Scenario: the sphere above (Bi = 1.37), with 8 and with 16 shells, against the series
// solution. With 8 shells the surface, centre and mean temperatures stay within 0.5 % of the
// initial difference T_f - T_0 of the series at Fo = 0.05 .. 0.6 (measured 0.14, 0.19, 0.17 %);
// 16 shells are at least 2.5 times closer on the surface (measured 4.9: second order in the
// shell thickness); the lumped model at the same h A is off by more than 5 % on the mean
// (measured 8.3 %), the reason for shells at this Biot number. The
// particle's thermal energy changes by exactly the convected heat (1e-12 relative).
TEST(IntraParticle, ShellsFollowTheSeriesSolutionOfASphereInAStream) {
  const Errors s8 = run(IntraParticle::Shells, 8);
  const Errors s16 = run(IntraParticle::Shells, 16);
  const Errors lumped = run(IntraParticle::Lumped, 8);
  ASSERT_GT(s8.bi, 0.5) << "the scene is meant to be far from lumped";
  ASSERT_LT(s8.bi, 3.0);
  EXPECT_LT(s8.surface, 0.005);
  EXPECT_LT(s8.centre, 0.005);
  EXPECT_LT(s8.mean, 0.005);
  EXPECT_LT(s16.surface * 2.5, s8.surface) << s16.surface << " vs " << s8.surface;
  EXPECT_GT(lumped.mean, 0.05);
  EXPECT_GT(lumped.mean, 5.0 * s8.mean);
  std::printf("Bi %.4g; 8 shells: surface %.3g centre %.3g mean %.3g; 16 shells: surface %.3g "
              "centre %.3g mean %.3g; lumped mean %.3g\n", s8.bi, s8.surface, s8.centre, s8.mean,
              s16.surface, s16.centre, s16.mean, lumped.mean);

  Engine eng = sphere_in_stream(IntraParticle::Shells, 8);
  eng.reset_heat_integrals();
  const double e0 = eng.thermal_energy();
  for (int k = 0; k < 2000; ++k) eng.step();
  EXPECT_NEAR(eng.thermal_energy() - e0, eng.heat_totals().convection_energy, 1e-12 * e0);
}

// Scenario: "auto" in the engine's terms: a lumped particle switched to shells keeps its energy
// (the nodes start at its temperature) and from then on follows the shell model: the same
// sphere switched at t = 0 matches a run with shells from the start bit for bit.
TEST(IntraParticle, SwitchingToShellsKeepsTheEnergyAndTheModel) {
  Engine a = sphere_in_stream(IntraParticle::Auto, 8);
  Engine b = sphere_in_stream(IntraParticle::Shells, 8);
  EXPECT_FALSE(a.has_shells(0));
  EXPECT_TRUE(b.has_shells(0));
  const double e0 = a.thermal_energy();
  a.enable_shells(0);
  EXPECT_NEAR(a.thermal_energy(), e0, 1e-13 * e0);
  for (int k = 0; k < 500; ++k) {
    a.step();
    b.step();
  }
  EXPECT_EQ(a.particles().temperature[0], b.particles().temperature[0]);
  EXPECT_EQ(a.mean_temperature(0), b.mean_temperature(0));
  EXPECT_LT(a.mean_temperature(0), a.particles().temperature[0]);  // heated from outside
}

}  // namespace
}  // namespace bedsim::dem
