// A single cylinder in a prescribed stream, and the momentum and heat balance of the coupling,
// through the real programs: bedsim, bedsim-dem and bedsim-fluid-prescribed over ZeroMQ.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "support/process_runner.hpp"

namespace bedsim::test {
namespace {

/// A value from `bedsim-dem shape` JSON output.
double json_number(const std::string& json, const std::string& key) {
  const std::string quoted = "\"" + key + "\":";
  const std::size_t at = json.find(quoted);
  if (at == std::string::npos) throw std::runtime_error("no " + key + " in " + json);
  return std::stod(json.substr(at + quoted.size()));
}

// Air properties of MODEL.md section 4, written out here independently of the backend.
double mu_air(double T) { return 7.21e-7 + 6.42e-8 * T - 3.65e-11 * T * T + 1.61e-14 * T * T * T; }
double k_air(double T) { return 0.0013 + 9.04e-5 * T - 1.08e-8 * T * T + 9.77e-12 * T * T * T; }
double cp_air(double T) {
  return 1002.47 + 0.0483 * T + 4.49e-4 * T * T - 3.18e-7 * T * T * T + 6.53e-11 * T * T * T * T;
}
double rho_air(double T) { return 101325.0 * 0.0289647 / (8.314462618 * T); }

/// `count` biomass cylinders with their axes vertical in a box of L x L x 3 m of prescribed
/// rising air, inserted at z = 1.0 .. 1.1 m.
std::string stream_case(double U, double T_gas, int count, double L, const std::string& cells,
                        double end_time, const std::string& heat = "") {
  const std::string l = std::to_string(L), lo = std::to_string(0.1 * L), hi = std::to_string(0.9 * L);
  return "[case]\nname = \"stream\"\n\n[run]\nend_time = " + std::to_string(end_time) +
         "\noutput_interval = 0.05\nsnapshot_interval = 0\nthreads = 1\n\n"
         "[materials.biomass]\ndensity = 700.0\nyoungs_modulus = 10e9\npoisson_ratio = 0.2\n"
         "heat_capacity = 1800.0\nconductivity = 5.0\n\n"
         "[particles.pellet]\nmaterial = \"biomass\"\na = 1e-3\nb = 1e-3\nc = 3e-3\ns1 = 20\ns2 = 2\n"
         "subparticles = 5\ncount = " + std::to_string(count) + "\ninitial_temperature = 300.0\n"
         "[particles.pellet.insertion]\nlo = [" + lo + ", " + lo + ", 1.0]\nhi = [" + hi + ", " + hi +
         ", 1.1]\nseed = 4\naxis = [0.0, 0.0, 1.0]\n\n"
         "[dem]\ndt = 4e-5\ngravity = [0, 0, -9.81]\ndomain_lo = [0, 0, 0]\ndomain_hi = [" + l + ", " + l + ", 3.0]\n"
         "[dem.particle_particle]\nk_n = 700.0\nk_t = 200.0\nrestitution = 0.9\nfriction = 0.3\n\n"
         "[coupling]\ndt_cfd = 2e-4\ndrag_area = \"projected\"\n\n" + heat +
         "[fluid]\nbackend = \"prescribed\"\n[fluid.prescribed]\nlo = [0, 0, 0]\nhi = [" + l + ", " + l +
         ", 3.0]\ncells = " + cells + "\nvelocity = [0.0, 0.0, " + std::to_string(U) + "]\ntemperature = " +
         std::to_string(T_gas) + "\n";
}

// Scenario: one cylinder, axis vertical, released in a uniform upward stream of hot air at
// 373 K, 2 % faster than the expected terminal slip (so it stays in the box). It settles to the terminal slip w at which the drag of MODEL.md section 5
// (Di Felice, Holzer-Sommerfeld, projected area along the axis) carries its weight less its
// buoyancy; w is computed here by bisection from the shape's numbers (bedsim-dem shape): within
// 1 %. Over the last two seconds, at that steady slip, it heats as the lumped solution
// T_f - (T_f - T_1) exp(-h A (t - t_1) / (m c_p)) with h from MODEL.md Eq. 26: within 1 % of
// the rise.
TEST(SingleParticle, TerminalVelocityAndLumpedHeating) {
  const ProcessResult shape = run_process({bin("bedsim-dem"), "shape", "--a", "1e-3", "--b", "1e-3",
                                           "--c", "3e-3", "--s1", "20", "--s2", "2"}, 30);
  ASSERT_EQ(shape.exit_code, 0) << shape.output;
  const double V = json_number(shape.output, "volume");
  const double A_s = json_number(shape.output, "surface_area");
  const double d = json_number(shape.output, "equivalent_diameter");
  const double phi = json_number(shape.output, "sphericity");
  const double A = json_number(shape.output, "projected_area_along_axis");
  const double phi_perp = json_number(shape.output, "crosswise_sphericity_flow_along_axis");
  const double T_gas = 373.15;
  const double rho = rho_air(T_gas), mu = mu_air(T_gas), k = k_air(T_gas), cp = cp_air(T_gas);
  const double m = 700.0 * V, g = 9.81;
  // Drag at slip w with eps = 1 - V / V_cell (one particle in a 0.1 x 0.1 x 0.5 m cell).
  const double eps = 1.0 - V / (0.1 * 0.1 * 0.5);
  auto drag = [&](double w) {
    const double Re = rho * d * eps * w / mu;
    const double gamma = 3.7 - 0.65 * std::exp(-std::pow(1.5 - std::log10(Re), 2) / 2.0);
    const double Cd = 8.0 / (Re * std::sqrt(phi_perp)) + 16.0 / (Re * std::sqrt(phi)) +
                      3.0 / (std::sqrt(Re) * std::pow(phi, 0.75)) +
                      0.42 * std::pow(10.0, 0.4 * std::pow(-std::log10(phi), 0.2)) / phi_perp;
    return 0.5 * rho * std::pow(eps, 1.0 - gamma) * Cd * A * w * w;
  };
  double lo = 0.01, hi = 50.0;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (drag(mid) > (m - rho * V) * g ? hi : lo) = mid;
  }
  const double w_terminal = 0.5 * (lo + hi);
  const double U = 1.02 * w_terminal;

  TempDir tmp;
  write_file(tmp.path() / "case.toml", stream_case(U, T_gas, 1, 0.1, "[1, 1, 6]", 6.0));
  const ProcessResult r = run_process({bin("bedsim"), "run", tmp.str("case.toml"), "--out", tmp.str("run")}, 600);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Csv s = read_csv(tmp.path() / "run" / "series.csv");
  const std::size_t last = s.rows - 1;
  const double v = s["momentum_z"][last] / s["mass"][last];
  std::printf("  terminal slip: simulated %.5f m/s, expected %.5f m/s\n", U - v, w_terminal);
  EXPECT_NEAR(U - v, w_terminal, 0.01 * w_terminal);
  // The slip has been steady for the last 2 s: heating there follows the lumped solution.
  const std::size_t first = last - 40;  // 2 s of 0.05 s rows
  const double v1 = s["momentum_z"][first] / s["mass"][first];
  ASSERT_NEAR(v1, v, 0.002 * w_terminal);
  const double w = U - v;
  const double Re = rho * d * eps * w / mu, Pr = mu * cp / k;
  const double Nu = 1.76 + 0.55 * phi * std::cbrt(Pr) * std::sqrt(Re) / std::pow(phi_perp, 0.075) +
                    0.014 * std::cbrt(Pr) * std::pow(Re, 2.0 / 3.0) * std::pow(phi / phi_perp, 7.2);
  const double hA = Nu * k / d * A_s;
  const double T1 = s["T_mean"][first], T2 = s["T_mean"][last];
  const double t = s["time"][last] - s["time"][first];
  const double expected = T_gas - (T_gas - T1) * std::exp(-hA * t / (m * 1800.0));
  std::printf("  heating over %.2f s: %.4f K -> %.4f K, expected %.4f K\n", t, T1, T2, expected);
  EXPECT_NEAR(T2 - T1, expected - T1, 0.01 * (expected - T1));
  EXPECT_GT(T2 - T1, 1.0);  // it does heat noticeably
}

// Scenario: five cylinders in a stream slower than their terminal velocity, on 4 mm cells so
// that their sub-particles spread over several cells. What the gas would gain (the prescribed
// backend sums the exchange fields it receives over every cell and interval) equals what the
// particles lose, to round-off: momentum: sum m v(t) - sum m v(0) - M g t = -(gas gain);
// heat: the particles' thermal energy change = -(gas heat gain).
TEST(SingleParticle, MomentumAndHeatExchangedBalance) {
  TempDir tmp;
  write_file(tmp.path() / "case.toml", stream_case(2.0, 450.0, 5, 0.02, "[5, 5, 750]", 0.1,
                                                  "[heat]\nnusselt = \"ranz-marshall\"\n\n"));
  const ProcessResult r = run_process({bin("bedsim"), "run", tmp.str("case.toml"), "--out", tmp.str("run")}, 600);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Csv s = read_csv(tmp.path() / "run" / "series.csv");
  const std::size_t last = s.rows - 1;
  const double t = s["time"][last];
  const double M = s["mass"][last];
  const double particle_gain = s["momentum_z"][last] - s["momentum_z"][0] - M * (-9.81) * t;
  const double gas_gain = s["fluid_momentum_gain_z"][last];
  std::printf("  momentum: particles %.12g N s, gas %.12g N s\n", particle_gain, gas_gain);
  EXPECT_GT(std::abs(particle_gain), 1e-6);
  EXPECT_NEAR(particle_gain, -gas_gain, 1e-9 * std::abs(particle_gain));
  EXPECT_NEAR(s["momentum_x"][last] - s["momentum_x"][0], -s["fluid_momentum_gain_x"][last], 1e-12);
  const double heat_particles = s["E_thermal_change"][last];
  std::printf("  heat: particles %.12g J, gas %.12g J\n", heat_particles, s["fluid_heat_gain"][last]);
  EXPECT_GT(heat_particles, 1e-3);
  EXPECT_NEAR(heat_particles, -s["fluid_heat_gain"][last], 1e-9 * heat_particles);
}

// Scenario: the five pellets of the balance test above in 2 m/s of 450 K air, of a poor
// conductor (k = 0.2 W/(m K): Biot number h d_p / k about 1), once lumped and once with
// heat.intra_particle = "auto". The auto run switches the material to radial shells at the
// first coupling step and says so; the particles' thermal energy (over the shells) still
// changes by exactly what the gas gave (1e-9 relative, the coupling's balance); and their
// volume-mean temperature rises less than the lumped model's, which heats the core as fast
// as the surface (MODEL.md 3: the lumped model overstates the heating of the cores).
TEST(SingleParticle, ShellsSwitchOnByBiotAndTheHeatBalanceHolds) {
  TempDir tmp;
  for (const char* model : {"lumped", "auto"}) {
    write_file(tmp.path() / (std::string(model) + ".toml"),
               stream_case(2.0, 450.0, 5, 0.02, "[5, 5, 750]", 0.1,
                           std::string("[heat]\nintra_particle = \"") + model + "\"\n\n"));
  }
  const ProcessResult lumped =
      run_process({bin("bedsim"), "run", tmp.str("lumped.toml"), "--out", tmp.str("lumped"), "--set",
                   "materials.biomass.conductivity=0.2"}, 600);
  ASSERT_EQ(lumped.exit_code, 0) << lumped.output;
  const ProcessResult shells =
      run_process({bin("bedsim"), "run", tmp.str("auto.toml"), "--out", tmp.str("auto"), "--set",
                   "materials.biomass.conductivity=0.2"}, 600);
  ASSERT_EQ(shells.exit_code, 0) << shells.output;
  EXPECT_NE(shells.output.find("its particles now carry 8 radial shells"), std::string::npos)
      << shells.output;
  EXPECT_NE(lumped.output.find("above the lumped-model limit 0.1"), std::string::npos) << lumped.output;
  const Csv a = read_csv(tmp.path() / "lumped" / "series.csv");
  const Csv b = read_csv(tmp.path() / "auto" / "series.csv");
  const std::size_t last = b.rows - 1;
  ASSERT_EQ(a.rows, b.rows);
  const double heat = b["E_thermal_change"][last];
  EXPECT_GT(heat, 1e-3);
  EXPECT_NEAR(heat, -b["fluid_heat_gain"][last], 1e-9 * heat);
  EXPECT_GT(b["Biot_max"][last], 0.5);
  const double rise_lumped = a["T_mean"][last] - 300.0, rise_shells = b["T_mean"][last] - 300.0;
  std::printf("  T_mean rise: lumped %.6g K, shells %.6g K; Biot %.3g\n", rise_lumped, rise_shells,
              b["Biot_max"][last]);
  EXPECT_GT(rise_shells, 0.0);
  EXPECT_LT(rise_shells, rise_lumped);
}

}  // namespace
}  // namespace bedsim::test
