// Two and three real processes exchanging step messages through the wire over ipc and tcp
// loopback; every value of both directions checked against echo::answer(), computed here
// without the wire.
#include <chrono>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "bedsim/wire/recording.hpp"
#include "child_process.hpp"
#include "echo.hpp"
#include "wire_test_support.hpp"

namespace bedsim::wire {
namespace {

using std::chrono::milliseconds;
constexpr milliseconds kPatience(20000);  // generous: the machine is shared

std::string bind_endpoint(const std::string& transport, const testing::TempDir& dir) {
  return transport == "ipc" ? ipc_endpoint(dir.path(), "hub") : tcp_endpoint();
}

// Receives one Hello at the hub and checks it; returns the role that sent it.
pb::Role receive_hello(Hub& hub, const std::string& case_hash) {
  pb::Envelope e;
  const Frame frame = hub.receive(kPatience);
  parse_envelope(frame.bytes, e);
  EXPECT_TRUE(e.has_hello()) << payload_name(e);
  EXPECT_EQ(e.hello().role(), frame.from);
  EXPECT_EQ(e.hello().program(), "wire_test_peer");
  check_hello(e.hello(), case_hash);
  return frame.from;
}

// The hub's answer to a Hello: its own.
void answer_hello(Hub& hub, pb::Role to, const std::string& case_hash) {
  pb::Envelope ours;
  fill_hello(*ours.mutable_hello(), pb::ROLE_ORCHESTRATOR, "exchange_test", case_hash);
  hub.send(to, ours);
}

void stop(Hub& hub, pb::Role role) {
  pb::Envelope e;
  e.mutable_control()->set_kind(pb::Control::KIND_STOP);
  hub.send(role, e);
}

class Exchange : public ::testing::TestWithParam<std::string> {};

// Scenario: the hub (this process) and an echoing fluid (wire_test_peer) shake hands, then
// exchange 1000 steps of 1 to 2000 cells: the hub sends ParticleToFluid(k), the fluid answers
// FluidToParticle(k), which must equal echo::answer() of what was sent, bit for bit, with the
// fluid's sequence numbers running 2, 3, ... after its Hello. Then STOP, Ack, exit 0.
TEST_P(Exchange, ThousandStepsBothDirectionsExact) {
  testing::TempDir dir;
  const testing::TransportParam param(GetParam());
  Hub hub(bind_endpoint(param.transport(), dir));
  testing::Child fluid({testing::peer_program(), "--mode", "echo", "--role", "fluid", "--endpoint",
                        hub.endpoint(), "--case-hash", "case-x"});
  ASSERT_EQ(receive_hello(hub, "case-x"), pb::ROLE_FLUID);
  answer_hello(hub, pb::ROLE_FLUID, "case-x");

  pb::Envelope out, in;
  pb::FluidToParticle expected;
  Frame frame;
  std::string why;
  for (std::uint64_t k = 0; k < 1000; ++k) {
    echo::make_step(7, k, *out.mutable_particle_to_fluid());
    hub.send(pb::ROLE_FLUID, out);
    hub.receive(frame, kPatience);
    ASSERT_EQ(frame.from, pb::ROLE_FLUID);
    parse_envelope(frame.bytes, in);
    ASSERT_TRUE(in.has_fluid_to_particle()) << "step " << k << ": " << payload_name(in);
    check_array_lengths(in, static_cast<std::uint64_t>(out.particle_to_fluid().voidage_size()));
    echo::answer(out.particle_to_fluid(), expected);
    ASSERT_TRUE(echo::same(in.fluid_to_particle(), expected, why)) << "step " << k << ": " << why;
    ASSERT_EQ(in.sequence(), k + 2);
    ASSERT_EQ(in.receiver(), pb::ROLE_ORCHESTRATOR);
  }
  stop(hub, pb::ROLE_FLUID);
  parse_envelope(hub.receive(kPatience).bytes, in);
  EXPECT_TRUE(in.has_ack());
  EXPECT_EQ(fluid.wait(kPatience), 0);
  // Through shared memory: every message both ways but the peer's closing Ack, which always
  // goes inline (docs/transport.md): Hello and 1000 steps; the hub's Hello, 1000 steps, STOP;
  // each read before the next was sent, so none had to go inline for want of a region.
  const TransferCounts counts = hub.counts();
  const std::uint64_t received = param.shared() ? 1001 : 0, sent = param.shared() ? 1002 : 0;
  EXPECT_EQ(counts.received_shared, received);
  EXPECT_EQ(counts.sent_shared, sent);
  EXPECT_EQ(counts.received_inline, 1002 - received);
  EXPECT_EQ(counts.sent_inline, 1002 - sent);
}

// With "_shm" the peer process sends through shared memory, and the hub answers the same way.
INSTANTIATE_TEST_SUITE_P(Transports, Exchange,
                         ::testing::Values("ipc", "tcp", "ipc_shm", "tcp_shm"),
                         [](const auto& param_info) { return param_info.param; });

// Scenario: three processes: a driving DEM and an echoing fluid connect to the hub, which
// forwards every step between them as bytes and records each message. The DEM checks all
// 300 answers bit for bit itself (exit 0 only if all matched); the recording read back holds
// exactly the bytes the hub forwarded, in order.
class Forward : public ::testing::TestWithParam<std::string> {};

TEST_P(Forward, DemAndFluidThroughHubRecordedAsBytes) {
  testing::TempDir dir;
  const testing::TransportParam param(GetParam());
  Hub hub(ipc_endpoint(dir.path(), "hub"));
  const std::vector<std::string> common = {"--endpoint", hub.endpoint(), "--case-hash", "c"};
  std::vector<std::string> dem_args = {
      testing::peer_program(), "--mode", "drive", "--role", "dem", "--steps", "300", "--seed", "3"};
  std::vector<std::string> fluid_args = {testing::peer_program(), "--mode", "echo", "--role",
                                         "fluid"};
  dem_args.insert(dem_args.end(), common.begin(), common.end());
  fluid_args.insert(fluid_args.end(), common.begin(), common.end());
  testing::Child dem(dem_args);
  testing::Child fluid(fluid_args);
  // Both peers say Hello before either is answered, so neither steps before the other is
  // connected.
  const pb::Role first = receive_hello(hub, "c");
  const pb::Role second = receive_hello(hub, "c");
  ASSERT_NE(first, second);
  answer_hello(hub, first, "c");
  answer_hello(hub, second, "c");

  const std::string path = dir.path() + "/run.rec";
  std::vector<std::string> forwarded;
  {
    rec::RecordingHeader header;
    header.set_case_hash("c");
    RecordingWriter recorder(path, header);
    Frame frame;
    pb::Envelope e;
    for (;;) {
      hub.receive(frame, kPatience);
      parse_envelope(frame.bytes, e);
      ASSERT_EQ(e.sender(), frame.from);
      if (e.receiver() == pb::ROLE_ORCHESTRATOR) {
        ASSERT_TRUE(e.has_ack()) << payload_name(e);
        EXPECT_EQ(e.ack().what(), "done");
        break;
      }
      recorder.write(e.sequence(), e.sender(), e.receiver(), frame.bytes);
      hub.send_bytes(e.receiver(), frame.bytes);
      forwarded.push_back(frame.bytes);
    }
    recorder.flush();
  }
  EXPECT_EQ(forwarded.size(), 600u);
  // Both Hellos and the 600 steps came through shared memory (or none did); the DEM's "done"
  // Ack came inline, as every Ack does.
  EXPECT_EQ(hub.counts().received_shared, param.shared() ? 602u : 0u);
  stop(hub, pb::ROLE_DEM);
  stop(hub, pb::ROLE_FLUID);
  // Each peer answers STOP with an Ack and exits; the first to exit may be reported gone
  // before the other's Ack arrives, which is no failure once it has acknowledged.
  std::vector<pb::Role> acknowledged;
  pb::Envelope ack;
  while (acknowledged.size() < 2) {
    try {
      const Frame frame = hub.receive(kPatience);
      parse_envelope(frame.bytes, ack);
      EXPECT_TRUE(ack.has_ack()) << payload_name(ack);
      acknowledged.push_back(frame.from);
    } catch (const WireError& error) {
      ASSERT_EQ(error.kind(), ErrorKind::PeerGone) << error.what();
      ASSERT_EQ(acknowledged.size(), 1u) << error.what();
      EXPECT_NE(std::string(error.what()).find(role_name(acknowledged[0])), std::string::npos)
          << error.what();
    }
  }
  EXPECT_EQ(dem.wait(kPatience), 0);
  EXPECT_EQ(fluid.wait(kPatience), 0);

  RecordingReader reader(path);
  rec::Record record;
  std::size_t i = 0;
  for (; reader.next(record); ++i) {
    ASSERT_LT(i, forwarded.size());
    ASSERT_TRUE(record.message() == forwarded[i]) << "record " << i;
    EXPECT_EQ(record.sender(), i % 2 == 0 ? pb::ROLE_DEM : pb::ROLE_FLUID);
  }
  EXPECT_EQ(i, forwarded.size());
}

// "ipc_shm": both peer processes send through shared memory; the hub copies each step out of
// the sender's memory and into its own for the receiver.
INSTANTIATE_TEST_SUITE_P(Transports, Forward, ::testing::Values("ipc", "ipc_shm"),
                         [](const auto& param_info) { return param_info.param; });

}  // namespace
}  // namespace bedsim::wire
