// bedsim-fluid's checkpoint: a run stopped after a CHECKPOINT and resumed with --resume must
// continue exactly as the uninterrupted run, bit for bit (same build, same inputs).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "../fluid/sphere_bed.hpp"
#include "builtin_harness.hpp"

namespace bedsim::test {
namespace {

constexpr double kDiameter = 0.003;  // m, spheres
constexpr double kParticleT = 298.15;
constexpr double kHeatCoefficient = 3.2e4;  // W/(m^3 K)

// The DEM side's input for step k: a voidage that varies in space and time (a bed that
// breathes), drag from the last answer, heat exchange with particles at 298 K, and a
// particle velocity term (KdU) so that every exchange field is exercised.
pb::ParticleToFluid bed_input(const pb::MeshDescription& mesh, const pb::FluidToParticle& last,
                              std::uint64_t k) {
  const int n = static_cast<int>(mesh.cell_count());
  const double t = 1e-3 * static_cast<double>(k);
  pb::ParticleToFluid input = uniform_input(static_cast<std::size_t>(n), k, t, 1.0);
  for (int c = 0; c < n; ++c) {
    input.set_voidage(c, 0.45 + 0.05 * std::sin(100.0 * mesh.centres(3 * c + 2) + 200.0 * t));
  }
  if (k > 0) {
    SphereBed{kDiameter, kHeatCoefficient, kParticleT}.fill_exchange(last, input);
    for (int c = 0; c < n; ++c) {
      input.set_drag_coefficient_velocity(3 * c + 2, 0.01 * input.drag_coefficient(c));
    }
  }
  return input;
}

// The bit pattern of a double: "bit for bit" tells -0.0 from 0.0, which == does not.
std::uint64_t bits(double value) {
  std::uint64_t pattern = 0;
  std::memcpy(&pattern, &value, sizeof pattern);
  return pattern;
}

::testing::AssertionResult same_map(const google::protobuf::Map<std::string, double>& a,
                                    const google::protobuf::Map<std::string, double>& b) {
  if (a.size() != b.size()) return ::testing::AssertionFailure() << "number of diagnostics";
  for (const auto& [key, value] : a) {
    const auto other = b.find(key);
    if (other == b.end() || bits(value) != bits(other->second)) {
      return ::testing::AssertionFailure() << "diagnostic " << key << ": " << value << " vs "
                                           << (other == b.end() ? std::nan("") : other->second);
    }
  }
  return ::testing::AssertionSuccess();
}

// Two answers are the same bit for bit (every array, every diagnostic).
::testing::AssertionResult bit_identical(const pb::FluidToParticle& a,
                                         const pb::FluidToParticle& b) {
  using Array = google::protobuf::RepeatedField<double>;
  const std::pair<const char*, const Array* (*)(const pb::FluidToParticle&)> arrays[] = {
      {"velocity", [](const pb::FluidToParticle& f) { return &f.velocity(); }},
      {"temperature", [](const pb::FluidToParticle& f) { return &f.temperature(); }},
      {"density", [](const pb::FluidToParticle& f) { return &f.density(); }},
      {"viscosity", [](const pb::FluidToParticle& f) { return &f.viscosity(); }},
      {"conductivity", [](const pb::FluidToParticle& f) { return &f.conductivity(); }},
      {"heat_capacity", [](const pb::FluidToParticle& f) { return &f.heat_capacity(); }},
      {"pressure_gradient", [](const pb::FluidToParticle& f) { return &f.pressure_gradient(); }},
  };
  for (const auto& [name, get] : arrays) {
    const Array& x = *get(a);
    const Array& y = *get(b);
    if (x.size() != y.size()) return ::testing::AssertionFailure() << name << " length";
    for (int i = 0; i < x.size(); ++i) {
      if (bits(x[i]) != bits(y[i])) {
        return ::testing::AssertionFailure() << name << "[" << i << "]: " << x[i] << " vs " << y[i];
      }
    }
  }
  return same_map(a.diagnostics(), b.diagnostics());
}

TEST(BuiltinCheckpoint, ResumedRunContinuesBitForBit) {
  // Scenario: a heated, breathing bed that starts cold (298 K gas, 373 K inlet) runs 30 steps
  // uninterrupted, then an OUTPUT returns its totals. A second run stops after step 12 with a
  // CHECKPOINT, a third resumes from it (--resume) and runs steps 13-30 on the same inputs.
  // Every answer of the resumed run, and the final OUTPUT's diagnostics and totals, are
  // bit-identical to the uninterrupted run's; the checkpoint leaves no temporary file behind.
  BuiltinCase settings;
  settings.initial_temperature = 298.15;
  const std::uint64_t last_step = 30, checkpoint_step = 12;
  ScratchDir scratch;
  std::vector<pb::FluidToParticle> reference;
  pb::Ack reference_output;
  {
    const fs::path case_file = settings.write(scratch.path() / "a");
    DemDummy dem(scratch.path() / "a");
    auto fluid = start_bedsim_fluid(case_file, dem);
    dem.handshake();
    pb::FluidToParticle last;
    for (std::uint64_t k = 0; k <= last_step; ++k) {
      last = dem.step(bed_input(dem.mesh(), last, k));
      reference.push_back(last);
    }
    reference_output = dem.control(pb::Control::KIND_OUTPUT);
    dem.control(pb::Control::KIND_STOP);
    ASSERT_EQ(fluid->wait(milliseconds(30000)), std::optional<int>(0)) << fluid->log();
  }

  const fs::path checkpoint = scratch.path() / "checkpoint";
  fs::create_directories(checkpoint);
  const fs::path case_file = settings.write(scratch.path() / "b");
  {
    DemDummy dem(scratch.path() / "b");
    auto fluid = start_bedsim_fluid(case_file, dem);
    dem.handshake();
    pb::FluidToParticle last;
    for (std::uint64_t k = 0; k <= checkpoint_step; ++k) {
      last = dem.step(bed_input(dem.mesh(), last, k));
      ASSERT_TRUE(bit_identical(last, reference[k])) << "before the checkpoint, step " << k;
    }
    dem.control(pb::Control::KIND_CHECKPOINT, checkpoint.string());
    dem.control(pb::Control::KIND_STOP);
    ASSERT_EQ(fluid->wait(milliseconds(30000)), std::optional<int>(0)) << fluid->log();
  }
  ASSERT_TRUE(fs::exists(checkpoint / "builtin.state"));
  EXPECT_FALSE(fs::exists(checkpoint / "builtin.state.tmp"));

  DemDummy dem(scratch.path() / "c");
  auto fluid = start_bedsim_fluid(case_file, dem, {"--resume", checkpoint.string()});
  dem.handshake();
  pb::FluidToParticle last = reference[checkpoint_step];
  for (std::uint64_t k = checkpoint_step + 1; k <= last_step; ++k) {
    last = dem.step(bed_input(dem.mesh(), last, k));
    EXPECT_TRUE(bit_identical(last, reference[k])) << "after the resume, step " << k;
  }
  const pb::Ack output = dem.control(pb::Control::KIND_OUTPUT);
  EXPECT_TRUE(same_map(output.diagnostics(), reference_output.diagnostics()));
  EXPECT_GT(output.diagnostics().at("energy_stored"), 0.0);
  dem.control(pb::Control::KIND_STOP);
  EXPECT_EQ(fluid->wait(milliseconds(30000)), std::optional<int>(0)) << fluid->log();
}

TEST(BuiltinCheckpoint, ResumeStepsOnFromTheCheckpointOnly) {
  // Scenario: a run resumed from a checkpoint taken after step 4 receives step 3 (a DEM that
  // resumed from an older checkpoint). It must refuse: an Error naming both step numbers, a
  // non-zero exit.
  const BuiltinCase settings;
  ScratchDir scratch;
  const fs::path checkpoint = scratch.path() / "checkpoint";
  fs::create_directories(checkpoint);
  const fs::path case_file = settings.write(scratch.path() / "a");
  {
    DemDummy dem(scratch.path() / "a");
    auto fluid = start_bedsim_fluid(case_file, dem);
    dem.handshake();
    for (int k = 0; k <= 4; ++k)
      dem.step(uniform_input(dem.cells(), static_cast<std::uint64_t>(k), 1e-3 * k, 0.5));
    dem.control(pb::Control::KIND_CHECKPOINT, checkpoint.string());
    dem.control(pb::Control::KIND_STOP);
    ASSERT_EQ(fluid->wait(milliseconds(30000)), std::optional<int>(0)) << fluid->log();
  }
  DemDummy dem(scratch.path() / "b");
  auto fluid = start_bedsim_fluid(case_file, dem, {"--resume", checkpoint.string()});
  dem.handshake();
  pb::Envelope envelope;
  *envelope.mutable_particle_to_fluid() = uniform_input(dem.cells(), 3, 3e-3, 0.5);
  dem.send_as_dem(envelope);
  const pb::Envelope answer = dem.receive(milliseconds(20000));
  ASSERT_TRUE(answer.has_error()) << wire::payload_name(answer);
  EXPECT_EQ(answer.error().code(), pb::Error::CODE_BAD_MESSAGE);
  EXPECT_NE(answer.error().message().find("step 3, expected step 5"), std::string::npos)
      << answer.error().message();
  const std::optional<int> rc = fluid->wait(milliseconds(20000));
  ASSERT_TRUE(rc.has_value());
  EXPECT_NE(*rc, 0);
}

}  // namespace
}  // namespace bedsim::test
