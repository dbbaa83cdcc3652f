// Malformed input never crashes the wire and is reported with its specific kind: random
// bytes, truncated frames, another protocol version, wrong array lengths and a Hello from
// another schema or case. Unit tests, so they also run under ASan + UBSan.
#include <string>

#include <gtest/gtest.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "wire_test_support.hpp"

namespace bedsim::wire {
namespace {

ErrorKind parse_error(const std::string& bytes) {
  pb::Envelope e;
  try {
    parse_envelope(bytes, e);
  } catch (const WireError& error) {
    return error.kind();
  }
  ADD_FAILURE() << bytes.size() << " bytes parsed as a valid envelope";
  return ErrorKind::Io;
}

// Scenario: 20,000 random byte strings of 1 to 300 bytes. Nearly all fail to parse or lack a
// version (Malformed); a few decode as a header with a random version number, which is then
// reported as such (VersionMismatch); none is accepted, none crashes.
TEST(Malformed, RandomBytesRefused) {
  testing::Random rng(0xbad5eed);
  int malformed = 0, version = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    std::string bytes(1 + rng.below(300), '\0');
    for (char& c : bytes) c = static_cast<char>(rng.bits());
    const ErrorKind kind = parse_error(bytes);
    if (kind == ErrorKind::Malformed) {
      ++malformed;
    } else if (kind == ErrorKind::VersionMismatch) {
      ++version;
    } else {
      ADD_FAILURE() << "random bytes gave " << to_string(kind);
    }
  }
  std::printf("random bytes: %d malformed, %d version mismatch\n", malformed, version);
  EXPECT_EQ(malformed + version, 20000);
  EXPECT_GT(malformed, 19000);
}

// Scenario: a 100-cell step message cut at every length short of its full size is refused as
// Malformed (the payload is the last field, so no cut leaves a complete envelope).
TEST(Malformed, TruncatedFramesRefused) {
  testing::Random rng(21);
  pb::Envelope e;
  testing::stamp_header(e, pb::ROLE_DEM, pb::ROLE_FLUID, 5);
  testing::StepToFluid::random(rng, 100, true).fill(*e.mutable_particle_to_fluid());
  const std::string bytes = testing::serialize(e);
  for (std::size_t cut = 0; cut < bytes.size(); ++cut) {
    EXPECT_EQ(parse_error(bytes.substr(0, cut)), ErrorKind::Malformed) << "cut at " << cut;
  }
  pb::Envelope whole;
  EXPECT_NO_THROW(parse_envelope(bytes, whole));
}

// Scenario: a valid envelope from protocol 2, and one without any version.
TEST(Malformed, OtherProtocolVersionRefused) {
  pb::Envelope e;
  testing::stamp_header(e, pb::ROLE_FLUID, pb::ROLE_DEM, 1);
  e.mutable_ack()->set_what("mesh accepted");
  e.set_protocol_version(2);
  pb::Envelope parsed;
  try {
    parse_envelope(testing::serialize(e), parsed);
    ADD_FAILURE() << "protocol 2 accepted";
  } catch (const WireError& error) {
    EXPECT_EQ(error.kind(), ErrorKind::VersionMismatch);
    EXPECT_NE(std::string(error.what()).find("speaks protocol 2, this build speaks 1"),
              std::string::npos)
        << error.what();
  }
  e.clear_protocol_version();
  EXPECT_EQ(parse_error(testing::serialize(e)), ErrorKind::Malformed);
}

// Scenario: a well-formed envelope that carries no payload.
TEST(Malformed, EnvelopeWithoutPayloadRefused) {
  pb::Envelope e;
  testing::stamp_header(e, pb::ROLE_FLUID, pb::ROLE_DEM, 1);
  EXPECT_EQ(parse_error(testing::serialize(e)), ErrorKind::Malformed);
}

// Scenario: a step message that parses but was built for 99 cells arrives where the mesh has
// 100: the receiver's length check names the field.
TEST(Malformed, WrongArrayLengthsAfterParse) {
  testing::Random rng(22);
  pb::Envelope e;
  testing::stamp_header(e, pb::ROLE_FLUID, pb::ROLE_DEM, 9);
  testing::StepToParticles::random(rng, 99, false).fill(*e.mutable_fluid_to_particle());
  pb::Envelope parsed;
  parse_envelope(testing::serialize(e), parsed);
  try {
    check_array_lengths(parsed, 100);
    ADD_FAILURE() << "99-cell message accepted for 100 cells";
  } catch (const WireError& error) {
    EXPECT_EQ(error.kind(), ErrorKind::ArrayLength);
    EXPECT_NE(std::string(error.what())
                  .find("FluidToParticle.velocity holds 297 values, "
                        "expected 300"),
              std::string::npos)
        << error.what();
  }
}

// Scenario: a Hello from a peer built from another coupling.proto, and one given another case,
// as they arrive on the wire.
TEST(Malformed, HelloFromOtherSchemaOrCaseRefused) {
  for (const bool schema : {true, false}) {
    pb::Envelope e;
    testing::stamp_header(e, pb::ROLE_DEM, pb::ROLE_ORCHESTRATOR, 1);
    fill_hello(*e.mutable_hello(), pb::ROLE_DEM, "bedsim-dem", "case-a");
    if (schema) e.mutable_hello()->set_schema_hash(std::string(64, 'f'));
    pb::Envelope parsed;
    parse_envelope(testing::serialize(e), parsed);
    try {
      check_hello(parsed.hello(), schema ? "case-a" : "case-b");
      ADD_FAILURE() << "mismatched Hello accepted";
    } catch (const WireError& error) {
      EXPECT_EQ(error.kind(), schema ? ErrorKind::SchemaMismatch : ErrorKind::CaseMismatch)
          << error.what();
    }
  }
}

}  // namespace
}  // namespace bedsim::wire
