// Every message type survives serialize -> parse_envelope with every value bit for bit, for
// 0, 1, 1e3 and 1e6 cells, both into a fresh envelope and into one reused across messages
// (the receive path keeps the payload's arrays between steps, so stale values must not leak).
#include <cstdint>
#include <string>

#include <gtest/gtest.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "wire_test_support.hpp"

namespace bedsim::wire {
namespace {

using testing::Mesh;
using testing::Random;
using testing::StepToFluid;
using testing::StepToParticles;

class RoundTrip : public ::testing::TestWithParam<std::size_t> {};

// Scenario: the DEM sends a ParticleToFluid for n cells (explicit force present, then absent);
// the parsed message must hold exactly the values put in, and the reused envelope must hold
// the second message only.
TEST_P(RoundTrip, ParticleToFluidEveryValueExact) {
  const std::size_t n = GetParam();
  Random rng(0x5eed0001 + n);
  pb::Envelope reused;
  for (const bool with_force : {true, false}) {
    const StepToFluid expected = StepToFluid::random(rng, n, with_force);
    pb::Envelope sent;
    testing::stamp_header(sent, pb::ROLE_DEM, pb::ROLE_FLUID, 7);
    expected.fill(*sent.mutable_particle_to_fluid());
    const std::string bytes = testing::serialize(sent);

    pb::Envelope fresh;
    parse_envelope(bytes, fresh);
    ASSERT_TRUE(fresh.has_particle_to_fluid());
    expected.expect_in(fresh.particle_to_fluid());
    EXPECT_NO_THROW(check_array_lengths(fresh, n));

    parse_envelope(bytes, reused);
    ASSERT_TRUE(reused.has_particle_to_fluid());
    expected.expect_in(reused.particle_to_fluid());
    EXPECT_EQ(reused.sender(), pb::ROLE_DEM);
    EXPECT_EQ(reused.receiver(), pb::ROLE_FLUID);
    EXPECT_EQ(reused.sequence(), 7u);
  }
}

// Scenario: the fluid answers with its gas state for n cells (pressure gradient present, then
// absent).
TEST_P(RoundTrip, FluidToParticleEveryValueExact) {
  const std::size_t n = GetParam();
  Random rng(0x5eed0002 + n);
  pb::Envelope reused;
  for (const bool with_gradient : {true, false}) {
    const StepToParticles expected = StepToParticles::random(rng, n, with_gradient);
    pb::Envelope sent;
    testing::stamp_header(sent, pb::ROLE_FLUID, pb::ROLE_DEM, 8);
    expected.fill(*sent.mutable_fluid_to_particle());
    const std::string bytes = testing::serialize(sent);

    pb::Envelope fresh;
    parse_envelope(bytes, fresh);
    ASSERT_TRUE(fresh.has_fluid_to_particle());
    expected.expect_in(fresh.fluid_to_particle());
    EXPECT_NO_THROW(check_array_lengths(fresh, n));

    parse_envelope(bytes, reused);
    ASSERT_TRUE(reused.has_fluid_to_particle());
    expected.expect_in(reused.fluid_to_particle());
  }
}

// Scenario: the fluid describes a mesh of n cells with a lattice of about n voxels; parsed
// twice into the same envelope, with different content.
TEST_P(RoundTrip, MeshDescriptionEveryValueExact) {
  const std::size_t n = GetParam();
  Random rng(0x5eed0003 + n);
  pb::Envelope reused;
  for (int repeat = 0; repeat < 2; ++repeat) {
    const Mesh expected = Mesh::random(rng, n);
    pb::Envelope sent;
    testing::stamp_header(sent, pb::ROLE_FLUID, pb::ROLE_DEM, 2);
    expected.fill(*sent.mutable_mesh());
    const std::string bytes = testing::serialize(sent);

    pb::Envelope fresh;
    parse_envelope(bytes, fresh);
    ASSERT_TRUE(fresh.has_mesh());
    expected.expect_in(fresh.mesh());
    EXPECT_NO_THROW(check_array_lengths(fresh, n));

    parse_envelope(bytes, reused);
    ASSERT_TRUE(reused.has_mesh());
    expected.expect_in(reused.mesh());
  }
}

INSTANTIATE_TEST_SUITE_P(Cells, RoundTrip, ::testing::Values(0, 1, 1000, 1000000),
                         [](const auto& param_info) {
                           return std::to_string(param_info.param) + "cells";
                         });

// Scenario: the small messages (Hello, Control, Error, Ack) with random content, each parsed
// into an envelope that last held a 1000-cell step, so the payload kind switches.
TEST(RoundTripSmall, HelloControlErrorAckEveryValueExact) {
  Random rng(0x5eed0004);
  pb::Envelope reused;
  {
    pb::Envelope step;
    testing::stamp_header(step, pb::ROLE_DEM, pb::ROLE_FLUID, 1);
    StepToFluid::random(rng, 1000, true).fill(*step.mutable_particle_to_fluid());
    parse_envelope(testing::serialize(step), reused);
  }
  for (int repeat = 0; repeat < 20; ++repeat) {
    pb::Envelope sent;
    testing::stamp_header(sent, pb::ROLE_ORCHESTRATOR, pb::ROLE_DEM, rng.bits());
    const std::string a = rng.text(40), b = rng.text(80), c = rng.text(64);
    const std::uint64_t u = rng.bits();
    const double t = rng.any_double();
    switch (repeat % 4) {
      case 0: {
        pb::Hello& h = *sent.mutable_hello();
        h.set_role(pb::ROLE_FLUID);
        h.set_protocol_version(static_cast<std::uint32_t>(u));
        h.set_software_version(a);
        h.add_capabilities(b);
        h.add_capabilities(c);
        h.set_schema_hash(c);
        h.set_case_hash(b);
        h.set_pid(static_cast<std::int64_t>(u));
        h.set_program(a);
        break;
      }
      case 1: {
        pb::Control& k = *sent.mutable_control();
        k.set_kind(pb::Control::KIND_CHECKPOINT);
        k.set_step(u);
        k.set_time(t);
        k.set_path(b);
        break;
      }
      case 2: {
        pb::Error& e = *sent.mutable_error();
        e.set_code(pb::Error::CODE_NUMERICAL);
        e.set_message(b);
        break;
      }
      default: {
        pb::Ack& k = *sent.mutable_ack();
        k.set_of_sequence(u);
        k.set_what(a);
        break;
      }
    }
    const std::string bytes = testing::serialize(sent);
    parse_envelope(bytes, reused);
    // Field by field through the generated accessors, against the values set above.
    EXPECT_EQ(reused.payload_case(), sent.payload_case());
    EXPECT_EQ(reused.sequence(), sent.sequence());
    switch (reused.payload_case()) {
      case pb::Envelope::kHello:
        EXPECT_EQ(reused.hello().software_version(), a);
        ASSERT_EQ(reused.hello().capabilities_size(), 2);
        EXPECT_EQ(reused.hello().capabilities(0), b);
        EXPECT_EQ(reused.hello().capabilities(1), c);
        EXPECT_EQ(reused.hello().schema_hash(), c);
        EXPECT_EQ(reused.hello().case_hash(), b);
        EXPECT_EQ(reused.hello().pid(), static_cast<std::int64_t>(u));
        EXPECT_EQ(reused.hello().protocol_version(), static_cast<std::uint32_t>(u));
        EXPECT_EQ(reused.hello().program(), a);
        EXPECT_EQ(reused.hello().role(), pb::ROLE_FLUID);
        break;
      case pb::Envelope::kControl:
        EXPECT_EQ(reused.control().kind(), pb::Control::KIND_CHECKPOINT);
        EXPECT_EQ(reused.control().step(), u);
        EXPECT_TRUE(testing::same_bits(reused.control().time(), t));
        EXPECT_EQ(reused.control().path(), b);
        break;
      case pb::Envelope::kError:
        EXPECT_EQ(reused.error().code(), pb::Error::CODE_NUMERICAL);
        EXPECT_EQ(reused.error().message(), b);
        break;
      case pb::Envelope::kAck:
        EXPECT_EQ(reused.ack().of_sequence(), u);
        EXPECT_EQ(reused.ack().what(), a);
        break;
      default:
        ADD_FAILURE() << "payload " << payload_name(reused);
    }
  }
}

}  // namespace
}  // namespace bedsim::wire
