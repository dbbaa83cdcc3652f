// bedsimFoam under bad input: a missing case, a missing field file, a hub that speaks another
// schema, a message of the wrong size, a value that is not finite, a step out of order and a
// hub that disappears. Each must end bedsimFoam with a non-zero status and a message that names
// the problem, within a bounded time, and report to the hub with an Error message where the hub
// is there.
#include <cmath>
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

// bedsimFoam's refusal: an Error with `code` whose message names `text`, then a non-zero
// exit within kBounded.
void expect_refusal(DemDummy& dem, Child& fluid, pb::Error::Code code, const std::string& text) {
  const pb::Error error = expect_error_from_fluid(dem);
  EXPECT_EQ(error.code(), code) << error.message();
  EXPECT_NE(error.message().find(text), std::string::npos) << error.message();
  const std::optional<int> rc = fluid.wait(kBounded);
  ASSERT_TRUE(rc.has_value()) << "bedsimFoam did not exit";
  EXPECT_NE(*rc, 0);
}

// A meshed demo case with bedsimFoam running on it and the handshake done.
struct RunningDemo {
  ScratchDir scratch;
  FoamCase foam_case{scratch.path(), "demo", CaseSettings{}};
  DemDummy dem{scratch.path()};
  std::unique_ptr<Child> fluid;
  RunningDemo() {
    foam_case.block_mesh();
    fluid = start_bedsim_foam(foam_case, dem);
    dem.handshake();
  }
};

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
  expect_refusal(dem, fluid, pb::Error::CODE_IO, "no-such-case");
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
  expect_refusal(dem, *fluid, pb::Error::CODE_IO, "0/T");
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
  expect_refusal(dem, *fluid, pb::Error::CODE_SCHEMA_MISMATCH, wire::kSchemaHash);
  EXPECT_NE(fluid->log().find("0000000000000000"), std::string::npos) << fluid->log();
  EXPECT_NE(fluid->log().find("schema"), std::string::npos) << fluid->log();
}

TEST(FluidErrors, WrongArrayLengthIsRefused) {
  // Scenario: after a good handshake the DEM sends a voidage array one value short.
  // bedsimFoam must answer with an Error CODE_BAD_MESSAGE and exit non-zero.
  BEDSIM_REQUIRE_FOAM();
  RunningDemo run;
  pb::Envelope envelope;
  *envelope.mutable_particle_to_fluid() = uniform_input(run.dem.cells() - 1, 0, 0.0, 1.0);
  run.dem.send_as_dem(envelope);
  expect_refusal(run.dem, *run.fluid, pb::Error::CODE_BAD_MESSAGE, "voidage");
}

TEST(FluidErrors, NonFiniteValueIsRefusedNamingFieldCellAndStep) {
  // Scenario: the first ParticleToFluid carries an infinite drag coefficient in cell 2 (a
  // diverged DEM). bedsimFoam must refuse it before solving, with an Error that names the
  // field, the cell and the step, and exit non-zero.
  BEDSIM_REQUIRE_FOAM();
  RunningDemo run;
  pb::Envelope envelope;
  *envelope.mutable_particle_to_fluid() = uniform_input(run.dem.cells(), 0, 0.0, 1.0);
  envelope.mutable_particle_to_fluid()->set_drag_coefficient(2, HUGE_VAL);
  run.dem.send_as_dem(envelope);
  expect_refusal(run.dem, *run.fluid, pb::Error::CODE_BAD_MESSAGE,
                 "ParticleToFluid.drag_coefficient holds +inf at cell 2 (step 0");
}

TEST(FluidErrors, StepOutOfOrderIsRefused) {
  // Scenario: the first ParticleToFluid is for step 5 (steps start at 0). bedsimFoam must
  // refuse it with an Error naming both step numbers and exit non-zero.
  BEDSIM_REQUIRE_FOAM();
  RunningDemo run;
  pb::Envelope envelope;
  *envelope.mutable_particle_to_fluid() = uniform_input(run.dem.cells(), 5, 0.0, 1.0);
  run.dem.send_as_dem(envelope);
  expect_refusal(run.dem, *run.fluid, pb::Error::CODE_BAD_MESSAGE, "step 5, expected step 0");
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
