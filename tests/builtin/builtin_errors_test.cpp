// bedsim-fluid under bad input, and its `check` report: a missing or unknown [fluid.builtin]
// key is refused (exit 2, a message naming the file and the key); messages out of order or of
// the wrong size are refused with an Error to the hub and a non-zero exit; `check` states
// where the column model stops being valid (Wen & Yu's minimum fluidization velocity).
#include <cmath>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "builtin_harness.hpp"

namespace bedsim::test {
namespace {

constexpr milliseconds kBounded(20000);

// `bedsim-fluid check FILE`, run to the end.
Finished check(const fs::path& case_file) {
  return run_to_end({bedsim_fluid_program(), "check", case_file.string()},
                    case_file.parent_path() / "log.check");
}

// The number after `tag` in a text (NaN if absent).
double number_after(const std::string& text, const std::string& tag) {
  const std::size_t at = text.find(tag);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(text.c_str() + at + tag.size(), nullptr);
}

TEST(BuiltinErrors, MissingRequiredKeyIsRefusedNamingTheFileAndTheKey) {
  // Scenario: [fluid.builtin] without inlet_velocity. Both `check` and `serve` must exit
  // with status 2 and a message that names the case file and fluid.builtin.inlet_velocity.
  ScratchDir scratch;
  BuiltinCase settings;
  std::string text = settings.toml();
  const std::string line = "inlet_velocity = 2\n";
  ASSERT_NE(text.find(line), std::string::npos) << text;
  text.erase(text.find(line), line.size());
  const fs::path case_file = scratch.path() / "no-velocity.toml";
  write_file(case_file, text);

  const Finished checked = check(case_file);
  EXPECT_EQ(checked.code, 2) << checked.output;
  EXPECT_NE(checked.output.find(case_file.string()), std::string::npos) << checked.output;
  EXPECT_NE(checked.output.find("fluid.builtin.inlet_velocity"), std::string::npos)
      << checked.output;
  EXPECT_NE(checked.output.find("required key is missing"), std::string::npos) << checked.output;

  const Finished served =
      run_to_end({bedsim_fluid_program(), "serve", "--endpoint",
                  "ipc://" + (scratch.path() / "nobody").string(), "--case", case_file.string(),
                  "--case-hash", "h", "--out", scratch.path().string()},
                 scratch.path() / "log.serve");
  EXPECT_EQ(served.code, 2) << served.output;
  EXPECT_NE(served.output.find(case_file.string()), std::string::npos) << served.output;
  EXPECT_NE(served.output.find("fluid.builtin.inlet_velocity"), std::string::npos) << served.output;
}

TEST(BuiltinErrors, UnknownKeyAndBadValuesAreRefused) {
  // Scenario: a misspelt key (inlet_speed), a grid of 2.5 cells and a negative temperature.
  // Each must give exit 2 and a message naming the key (for the unknown key, the accepted
  // keys too).
  ScratchDir scratch;
  BuiltinCase settings;
  settings.extra = "inlet_speed = 3.0\n";
  const Finished unknown = check(settings.write(scratch.path() / "a"));
  EXPECT_EQ(unknown.code, 2) << unknown.output;
  EXPECT_NE(unknown.output.find("fluid.builtin.inlet_speed"), std::string::npos) << unknown.output;
  EXPECT_NE(unknown.output.find("unknown key"), std::string::npos) << unknown.output;
  EXPECT_NE(unknown.output.find("inlet_velocity"), std::string::npos) << unknown.output;

  std::string text = BuiltinCase{}.toml();
  text.replace(text.find("cells = [4, 4, 12]"), 18, "cells = [4, 4, 2.5]");
  write_file(scratch.path() / "cells.toml", text);
  const Finished cells = check(scratch.path() / "cells.toml");
  EXPECT_EQ(cells.code, 2) << cells.output;
  EXPECT_NE(cells.output.find("fluid.builtin.cells"), std::string::npos) << cells.output;

  BuiltinCase cold;
  cold.inlet_temperature = -10.0;
  const Finished negative = check(cold.write(scratch.path() / "b"));
  EXPECT_EQ(negative.code, 2) << negative.output;
  EXPECT_NE(negative.output.find("fluid.builtin.inlet_temperature"), std::string::npos)
      << negative.output;
}

// The demo's particles (MODEL.md 7.1: steel cylinders, 1 x 1 x 3 mm semi-axes, s1 = 20,
// s2 = 2, 7874 kg/m^3) or spheres of radius `sphere_radius` when it is > 0.
std::string particles_toml(double sphere_radius = 0.0) {
  std::string t =
      "\n[materials.steel]\ndensity = 7874.0\nyoungs_modulus = 194.02e9\n"
      "poisson_ratio = 0.3\nheat_capacity = 500.0\nconductivity = 16.3\n\n"
      "[particles.pins]\nmaterial = \"steel\"\ncount = 150\n";
  if (sphere_radius > 0.0) {
    const std::string r = std::to_string(sphere_radius);
    t += "a = " + r + "\nb = " + r + "\nc = " + r + "\ns1 = 2.0\ns2 = 2.0\n";
  } else {
    t += "a = 1e-3\nb = 1e-3\nc = 3e-3\ns1 = 20.0\ns2 = 2.0\n";
  }
  return t;
}

TEST(BuiltinErrors, CheckReportsTheFluidizationLimitOfTheParticles) {
  // Scenario: `check` on the demo's stream (2 m/s, 373 K) and particles. MODEL.md section 8
  // puts the minimum fluidization of the steel cylinders at 373 K at about 3 m/s (Wen-Yu): the
  // reported U_mf must be within 5 % of 3.1 m/s and no WARNING printed, exit 0. For 2 mm steel
  // spheres the report must match an independent Wen & Yu (1966) calculation here within
  // 0.1 % (it prints 4 digits). At 4 m/s the bed fluidizes: a WARNING that the column model is
  // not valid, still exit 0 (a warning, not an error). Every report names the cell Peclet
  // number and the independence of the columns.
  ScratchDir scratch;
  BuiltinCase demo;
  demo.extra = particles_toml();
  const Finished fixed = check(demo.write(scratch.path() / "demo"));
  EXPECT_EQ(fixed.code, 0) << fixed.output;
  const double U_mf = number_after(fixed.output, "U_mf = ");
  std::printf("steel cylinders: U_mf = %.4g m/s (MODEL.md: about 3 m/s)\n", U_mf);
  EXPECT_NEAR(U_mf, 3.1, 0.05 * 3.1) << fixed.output;
  EXPECT_EQ(fixed.output.find("WARNING"), std::string::npos) << fixed.output;
  EXPECT_NE(fixed.output.find("cell Peclet number"), std::string::npos) << fixed.output;
  EXPECT_NE(fixed.output.find("columns are independent"), std::string::npos) << fixed.output;

  BuiltinCase spheres;
  spheres.extra = particles_toml(1e-3);
  const Finished sphere_report = check(spheres.write(scratch.path() / "spheres"));
  EXPECT_EQ(sphere_report.code, 0) << sphere_report.output;
  const ReferenceAir air = builtin_air();
  const double T = spheres.inlet_temperature, d = 2e-3, rho_p = 7874.0;
  const double rho = air.rho(T), mu = ReferenceAir::mu(T);
  const double Ar = d * d * d * rho * (rho_p - rho) * 9.81 / (mu * mu);
  const double expected = (std::sqrt(33.7 * 33.7 + 0.0408 * Ar) - 33.7) * mu / (rho * d);
  const double reported = number_after(sphere_report.output, "U_mf = ");
  std::printf("2 mm steel spheres: U_mf = %.4g m/s reported, %.5g m/s by Wen & Yu here\n", reported,
              expected);
  EXPECT_NEAR(reported, expected, 1e-3 * expected) << sphere_report.output;
  EXPECT_NE(sphere_report.output.find("equal-volume diameter 2 mm"), std::string::npos)
      << sphere_report.output;

  BuiltinCase fast = demo;
  fast.inlet_velocity = 4.0;
  const Finished fluidized = check(fast.write(scratch.path() / "fast"));
  EXPECT_EQ(fluidized.code, 0) << fluidized.output;
  EXPECT_NE(fluidized.output.find("WARNING"), std::string::npos) << fluidized.output;
  EXPECT_NE(fluidized.output.find("not valid"), std::string::npos) << fluidized.output;
  EXPECT_NE(fluidized.output.find("openfoam"), std::string::npos) << fluidized.output;
}

TEST(BuiltinErrors, StepOutOfOrderAndWrongArrayLengthAreRefused) {
  // Scenario: after a good handshake the DEM sends (a) step 5 first (steps start at 0),
  // (b) a voidage array one value short, (c) a voidage of 1.5, (d) a NaN heat
  // coefficient in cell 3. Each time bedsim-fluid must send
  // the hub an Error CODE_BAD_MESSAGE that names the problem and exit non-zero.
  struct Bad {
    const char* name;
    std::function<pb::ParticleToFluid(std::size_t)> input;
    const char* text;
  };
  const Bad cases[] = {
      {"out of order", [](std::size_t n) { return uniform_input(n, 5, 0.0, 1.0); },
       "step 5, expected step 0"},
      {"short array", [](std::size_t n) { return uniform_input(n - 1, 0, 0.0, 1.0); }, "voidage"},
      {"over-full cell",
       [](std::size_t n) {
         pb::ParticleToFluid p = uniform_input(n, 0, 0.0, 1.0);
         p.set_voidage(7, 1.5);
         return p;
       },
       "voidage of 1.5 in cell 7"},
      {"not a number",
       [](std::size_t n) {
         pb::ParticleToFluid p = uniform_input(n, 0, 0.0, 1.0);
         p.set_heat_coefficient(3, std::nan(""));
         return p;
       },
       "ParticleToFluid.heat_coefficient holds nan at cell 3 (step 0"},
  };
  for (const Bad& bad : cases) {
    ScratchDir scratch;
    const fs::path case_file = BuiltinCase{}.write(scratch.path());
    DemDummy dem(scratch.path());
    auto fluid = start_bedsim_fluid(case_file, dem);
    dem.handshake();
    pb::Envelope envelope;
    *envelope.mutable_particle_to_fluid() = bad.input(dem.cells());
    dem.send_as_dem(envelope);
    const pb::Envelope answer = dem.receive(kBounded);
    ASSERT_TRUE(answer.has_error()) << bad.name << ": " << wire::payload_name(answer);
    EXPECT_EQ(answer.error().code(), pb::Error::CODE_BAD_MESSAGE) << bad.name;
    EXPECT_NE(answer.error().message().find(bad.text), std::string::npos)
        << bad.name << ": " << answer.error().message();
    const std::optional<int> rc = fluid->wait(kBounded);
    ASSERT_TRUE(rc.has_value()) << bad.name << ": bedsim-fluid did not exit";
    EXPECT_EQ(*rc, 5) << bad.name << ": " << fluid->log();
  }
}

TEST(BuiltinErrors, VanishedHubEndsTheRun) {
  // Scenario: the hub disappears after the handshake while bedsim-fluid waits for the next
  // step. Its heartbeats (every 200 ms, gone after 2 s) must notice: exit status 4 (the hub
  // went away) within 10 s, with a log line that says so.
  ScratchDir scratch;
  const fs::path case_file = BuiltinCase{}.write(scratch.path());
  std::unique_ptr<Child> fluid;
  {
    DemDummy dem(scratch.path());
    fluid = start_bedsim_fluid(case_file, dem, {}, 200);
    dem.handshake();
    dem.step(uniform_input(dem.cells(), 0, 0.0, 1.0));
  }
  const auto start = std::chrono::steady_clock::now();
  const std::optional<int> rc = fluid->wait(kBounded);
  ASSERT_TRUE(rc.has_value()) << "bedsim-fluid did not notice that the hub is gone";
  EXPECT_EQ(*rc, 4) << fluid->log();
  EXPECT_LT(std::chrono::steady_clock::now() - start, milliseconds(10000));
  const std::string reason =
      std::string("wire error (") + wire::to_string(wire::ErrorKind::PeerGone) + ")";
  EXPECT_NE(fluid->log().find(reason), std::string::npos) << fluid->log();
}

}  // namespace
}  // namespace bedsim::test
