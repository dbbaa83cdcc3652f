// bedsimFoam under bad input: a missing case, a missing field file, a hub that speaks another
// schema, a message of the wrong size, a step out of order and a hub that disappears. Each
// must end bedsimFoam with a non-zero status and a message that names the problem, within a
// bounded time, and report to the hub with an Error message where the hub is there.
#include <string>

#include <gtest/gtest.h>

#include "foam_harness.hpp"

namespace bedsim::test {
namespace {

// How long any of these failures may take to end bedsimFoam: its time-outs are seconds.
constexpr milliseconds kBounded(20000);

// The Error message bedsimFoam sends before it exits (skipping its Hello if it got that far).
pb::Error expect_error_from_fluid(DemDummy& dem) {
  for (int i = 0; i < 3; ++i) {
    const pb::Envelope envelope = dem.receive(kBounded);
    if (envelope.has_error()) return envelope.error();
    if (!envelope.has_hello() && !envelope.has_mesh()) {
      ADD_FAILURE() << "expected an Error, got " << wire::payload_name(envelope);
      break;
    }
  }
  return pb::Error{};
}

TEST(FluidErrors, MissingCaseDirectoryIsReportedAndExitsNonZero) {
  // Scenario: the orchestrator names a case directory that does not exist. bedsimFoam must
  // send an Error (CODE_IO) naming the directory and exit non-zero.
  BEDSIM_REQUIRE_FOAM();
  ScratchDir scratch;
  DemDummy dem(scratch.path());
  const fs::path missing = scratch.path() / "no-such-case";
  Child fluid({bedsim_foam_program(), "-case", missing.string(), "-endpoint", dem.endpoint(),
               "-caseHash", dem.case_hash()},
              scratch.path() / "log");
  const pb::Error error = expect_error_from_fluid(dem);
  EXPECT_EQ(error.code(), pb::Error::CODE_IO);
  EXPECT_NE(error.message().find("no-such-case"), std::string::npos) << error.message();
  const std::optional<int> rc = fluid.wait(kBounded);
  ASSERT_TRUE(rc.has_value()) << "bedsimFoam did not exit";
  EXPECT_NE(*rc, 0);
  EXPECT_NE(fluid.log().find("does not exist"), std::string::npos) << fluid.log();
}

TEST(FluidErrors, MissingFieldFileIsReportedAndExitsNonZero) {
  // Scenario: the case has no 0/T. OpenFOAM's FatalIOError must reach the hub as an Error
  // naming the file, and bedsimFoam must exit non-zero.
  BEDSIM_REQUIRE_FOAM();
  ScratchDir scratch;
  FoamCase foam_case(scratch.path(), "demo", CaseSettings{});
  foam_case.block_mesh();
  fs::remove(foam_case.dir() / "0" / "T");
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_foam(foam_case, dem);
  const pb::Error error = expect_error_from_fluid(dem);
  EXPECT_EQ(error.code(), pb::Error::CODE_IO);
  EXPECT_NE(error.message().find("0/T"), std::string::npos) << error.message();
  const std::optional<int> rc = fluid->wait(kBounded);
  ASSERT_TRUE(rc.has_value()) << "bedsimFoam did not exit";
  EXPECT_NE(*rc, 0);
}

TEST(FluidErrors, SchemaMismatchAtHandshakeIsRefused) {
  // Scenario: the hub answers the Hello with another schema hash (a peer built from another
  // coupling.proto). bedsimFoam must refuse: an Error CODE_SCHEMA_MISMATCH naming both
  // hashes, a log line that says so, a non-zero exit.
  BEDSIM_REQUIRE_FOAM();
  ScratchDir scratch;
  FoamCase foam_case(scratch.path(), "demo", CaseSettings{});
  foam_case.block_mesh();
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_foam(foam_case, dem);
  const pb::Hello theirs = dem.accept_hello([](pb::Hello& hello) {
    hello.set_schema_hash("0000000000000000000000000000000000000000000000000000000000000000");
  });
  EXPECT_EQ(theirs.program(), "bedsimFoam");
  EXPECT_EQ(theirs.schema_hash(), wire::kSchemaHash);
  const pb::Error error = expect_error_from_fluid(dem);
  EXPECT_EQ(error.code(), pb::Error::CODE_SCHEMA_MISMATCH);
  EXPECT_NE(error.message().find(wire::kSchemaHash), std::string::npos) << error.message();
  const std::optional<int> rc = fluid->wait(kBounded);
  ASSERT_TRUE(rc.has_value()) << "bedsimFoam did not exit";
  EXPECT_NE(*rc, 0);
  EXPECT_NE(fluid->log().find("schema"), std::string::npos) << fluid->log();
}

TEST(FluidErrors, WrongArrayLengthIsRefused) {
  // Scenario: after a good handshake the DEM sends a voidage array one value short.
  // bedsimFoam must answer with an Error CODE_BAD_MESSAGE and exit non-zero.
  BEDSIM_REQUIRE_FOAM();
  ScratchDir scratch;
  FoamCase foam_case(scratch.path(), "demo", CaseSettings{});
  foam_case.block_mesh();
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_foam(foam_case, dem);
  dem.handshake();
  pb::Envelope envelope;
  *envelope.mutable_particle_to_fluid() = uniform_input(dem.cells() - 1, 0, 0.0, 1.0);
  dem.send_as_dem(envelope);
  const pb::Error error = expect_error_from_fluid(dem);
  EXPECT_EQ(error.code(), pb::Error::CODE_BAD_MESSAGE);
  EXPECT_NE(error.message().find("voidage"), std::string::npos) << error.message();
  const std::optional<int> rc = fluid->wait(kBounded);
  ASSERT_TRUE(rc.has_value()) << "bedsimFoam did not exit";
  EXPECT_NE(*rc, 0);
}

TEST(FluidErrors, StepOutOfOrderIsRefused) {
  // Scenario: the first ParticleToFluid is for step 5 (steps start at 0). bedsimFoam must
  // refuse it with an Error naming both step numbers and exit non-zero.
  BEDSIM_REQUIRE_FOAM();
  ScratchDir scratch;
  FoamCase foam_case(scratch.path(), "demo", CaseSettings{});
  foam_case.block_mesh();
  DemDummy dem(scratch.path());
  auto fluid = start_bedsim_foam(foam_case, dem);
  dem.handshake();
  pb::Envelope envelope;
  *envelope.mutable_particle_to_fluid() = uniform_input(dem.cells(), 5, 0.0, 1.0);
  dem.send_as_dem(envelope);
  const pb::Error error = expect_error_from_fluid(dem);
  EXPECT_EQ(error.code(), pb::Error::CODE_BAD_MESSAGE);
  EXPECT_NE(error.message().find("step 5, expected step 0"), std::string::npos) << error.message();
  const std::optional<int> rc = fluid->wait(kBounded);
  ASSERT_TRUE(rc.has_value()) << "bedsimFoam did not exit";
  EXPECT_NE(*rc, 0);
}

TEST(FluidErrors, VanishedHubEndsTheRun) {
  // Scenario: the hub (the orchestrator) disappears after the handshake while bedsimFoam
  // waits for the next step. Its heartbeats (every 400 ms here, gone after 2 s) must notice
  // and bedsimFoam must exit non-zero instead of waiting for the step deadline (60 s).
  BEDSIM_REQUIRE_FOAM();
  ScratchDir scratch;
  FoamCase foam_case(scratch.path(), "demo", CaseSettings{});
  foam_case.block_mesh();
  std::unique_ptr<Child> fluid;
  {
    DemDummy dem(scratch.path());
    fluid = start_bedsim_foam(foam_case, dem, 1, {}, 400);
    dem.handshake();
    dem.step(uniform_input(dem.cells(), 0, 0.0, 1.0));
  }
  const auto start = std::chrono::steady_clock::now();
  const std::optional<int> rc = fluid->wait(kBounded);
  ASSERT_TRUE(rc.has_value()) << "bedsimFoam did not notice that the hub is gone";
  EXPECT_NE(*rc, 0);
  EXPECT_LT(std::chrono::steady_clock::now() - start, milliseconds(10000));
  const std::string reason =
      std::string("wire error (") + wire::to_string(wire::ErrorKind::PeerGone) + ")";
  EXPECT_NE(fluid->log().find(reason), std::string::npos) << fluid->log();
}

}  // namespace
}  // namespace bedsim::test
