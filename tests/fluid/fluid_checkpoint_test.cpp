// bedsimFoam's checkpoint: a run stopped after a CHECKPOINT and resumed with -resumeFrom must
// continue exactly as the uninterrupted run, bit for bit (same build, same inputs).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "foam_harness.hpp"
#include "gas_reference.hpp"
#include "sphere_bed.hpp"

namespace bedsim::test {
namespace {

constexpr double kDiameter = 0.003;  // m, spheres
constexpr double kParticleT = 298.15;
constexpr double kHeatCoefficient = 3.2e4;  // W/(m^3 K)

// The DEM side's input for step k: a voidage that varies in space and time (a bed that
// breathes), drag from the last answer, heat exchange with particles at 298 K.
pb::ParticleToFluid bed_input(const pb::MeshDescription& mesh, const pb::FluidToParticle& last,
                              std::uint64_t k) {
  const int n = static_cast<int>(mesh.cell_count());
  const double t = 1e-3 * static_cast<double>(k);
  pb::ParticleToFluid input = uniform_input(static_cast<std::size_t>(n), k, t, 1.0);
  for (int c = 0; c < n; ++c) {
    input.set_voidage(c, 0.45 + 0.05 * std::sin(100.0 * mesh.centres(3 * c + 2) + 200.0 * t));
  }
  if (k > 0) SphereBed{kDiameter, kHeatCoefficient, kParticleT}.fill_exchange(last, input);
  return input;
}

// The bit pattern of a double: "bit for bit" tells -0.0 from 0.0, which == does not.
std::uint64_t bits(double value) {
  std::uint64_t pattern = 0;
  std::memcpy(&pattern, &value, sizeof pattern);
  return pattern;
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
  if (a.diagnostics().size() != b.diagnostics().size()) {
    return ::testing::AssertionFailure() << "number of diagnostics";
  }
  for (const auto& [key, value] : a.diagnostics()) {
    const auto other = b.diagnostics().find(key);
    if (other == b.diagnostics().end() || bits(value) != bits(other->second)) {
      return ::testing::AssertionFailure() << "diagnostic " << key;
    }
  }
  return ::testing::AssertionSuccess();
}

// Runs steps 0..last uninterrupted, then 0..checkpoint + CHECKPOINT + STOP, then resumes
// and runs checkpoint+1..last; every answer after the resume must be bit-identical.
void expect_bit_identical_resume(int ranks, std::uint64_t last_step,
                                 std::uint64_t checkpoint_step) {
  ScratchDir scratch;
  const auto prepare = [ranks](const FoamCase& foam_case) {
    foam_case.block_mesh();
    if (ranks > 1) foam_case.decompose();
  };
  std::vector<pb::FluidToParticle> reference;
  {
    FoamCase foam_case(scratch.path() / "a", "demo", CaseSettings{});
    prepare(foam_case);
    DemDummy dem(scratch.path() / "a");
    auto fluid = start_bedsim_foam(foam_case, dem, ranks);
    dem.handshake();
    pb::FluidToParticle last;
    for (std::uint64_t k = 0; k <= last_step; ++k) {
      last = dem.step(bed_input(dem.mesh(), last, k));
      reference.push_back(last);
    }
    dem.control(pb::Control::KIND_STOP);
    ASSERT_EQ(fluid->wait(milliseconds(60000)), std::optional<int>(0)) << fluid->log();
  }

  const fs::path checkpoint = scratch.path() / "checkpoint";
  FoamCase foam_case(scratch.path() / "b", "demo", CaseSettings{});
  prepare(foam_case);
  {
    DemDummy dem(scratch.path() / "b");
    auto fluid = start_bedsim_foam(foam_case, dem, ranks);
    dem.handshake();
    pb::FluidToParticle last;
    for (std::uint64_t k = 0; k <= checkpoint_step; ++k) {
      last = dem.step(bed_input(dem.mesh(), last, k));
      ASSERT_TRUE(bit_identical(last, reference[k])) << "before the checkpoint, step " << k;
    }
    dem.control(pb::Control::KIND_CHECKPOINT, checkpoint.string());
    dem.control(pb::Control::KIND_STOP);
    ASSERT_EQ(fluid->wait(milliseconds(60000)), std::optional<int>(0)) << fluid->log();
  }
  ASSERT_TRUE(fs::exists(checkpoint / "bedsimFoamState"));

  DemDummy dem(scratch.path() / "c");
  auto fluid = start_bedsim_foam(foam_case, dem, ranks, {"-resumeFrom", checkpoint.string()});
  dem.handshake();
  pb::FluidToParticle last = reference[checkpoint_step];
  for (std::uint64_t k = checkpoint_step + 1; k <= last_step; ++k) {
    last = dem.step(bed_input(dem.mesh(), last, k));
    EXPECT_TRUE(bit_identical(last, reference[k])) << "after the resume, step " << k;
  }
  dem.control(pb::Control::KIND_STOP);
  EXPECT_EQ(fluid->wait(milliseconds(60000)), std::optional<int>(0)) << fluid->log();
}

TEST(FluidCheckpoint, ResumedRunContinuesBitForBit) {
  // Scenario: a heated, breathing bed runs 30 steps uninterrupted. A second run stops after
  // step 12 with a CHECKPOINT, a third resumes from it (-resumeFrom) and runs steps 13-30 on
  // the same inputs. Every answer of the resumed run is bit-identical to the uninterrupted
  // run's (the Crank-Nicolson history, old-time levels and time steps all restored).
  BEDSIM_REQUIRE_FOAM();
  expect_bit_identical_resume(1, 30, 12);
}

TEST(FluidCheckpoint, ResumedParallelRunContinuesBitForBit) {
  // Scenario: the same on two ranks (each rank writes and reads its own part of the
  // checkpoint): 12 steps uninterrupted against 6 + checkpoint + resume + 6.
  BEDSIM_REQUIRE_FOAM();
  expect_bit_identical_resume(2, 12, 6);
}

}  // namespace
}  // namespace bedsim::test
