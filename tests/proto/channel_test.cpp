// The transport in one process: a Hub and Peers on ipc, the handshake and a forward, the
// deadlines, the loss of either end, remote errors, and peers that break the protocol.
#include "bedsim/wire/channel.hpp"

#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <zmq.h>

#include "bedsim/wire/message.hpp"
#include "raw_socket.hpp"
#include "wire_test_support.hpp"

namespace bedsim::wire {
namespace {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

constexpr milliseconds kPatience(5000);  // generous: the machine is shared

ChannelOptions short_heartbeats() {
  ChannelOptions o;
  o.heartbeat_interval_ms = 100;
  o.heartbeat_timeout_ms = 500;
  o.linger_ms = 200;
  o.poll_slice_ms = 20;
  return o;
}

template <typename F>
ErrorKind error_of(F&& f, std::string* message = nullptr) {
  try {
    f();
  } catch (const WireError& e) {
    if (message != nullptr) *message = e.what();
    return e.kind();
  }
  ADD_FAILURE() << "no WireError";
  return ErrorKind::Io;
}

void send_hello(Peer& peer, const std::string& case_hash = "case") {
  pb::Envelope e;
  fill_hello(*e.mutable_hello(), peer.role(), "channel_test", case_hash);
  peer.send(e, pb::ROLE_ORCHESTRATOR);
}

class Channel : public ::testing::Test {
 protected:
  testing::TempDir dir;
  std::string endpoint = ipc_endpoint(dir.path(), "hub");
};

// Scenario: both peers say Hello, the hub checks each and answers with its own; the DEM then
// sends a step addressed to the fluid, which the hub forwards as bytes. Sequence numbers
// start at 1 per sender and the header names sender and receiver.
TEST_F(Channel, HandshakeThenForward) {
  Hub hub(endpoint);
  Peer dem(endpoint, pb::ROLE_DEM);
  Peer fluid(endpoint, pb::ROLE_FLUID);
  send_hello(dem);
  send_hello(fluid);
  pb::Envelope e;
  for (int i = 0; i < 2; ++i) {
    const Frame frame = hub.receive(kPatience);
    parse_envelope(frame.bytes, e);
    ASSERT_TRUE(e.has_hello());
    EXPECT_EQ(e.sender(), frame.from);
    EXPECT_EQ(e.hello().role(), frame.from);
    EXPECT_EQ(e.receiver(), pb::ROLE_ORCHESTRATOR);
    EXPECT_EQ(e.sequence(), 1u);
    EXPECT_NO_THROW(check_hello(e.hello(), "case"));
    EXPECT_TRUE(hub.connected(frame.from));
    pb::Envelope ours;
    fill_hello(*ours.mutable_hello(), pb::ROLE_ORCHESTRATOR, "bedsim", "case");
    hub.send(frame.from, ours);
  }
  for (Peer* p : {&dem, &fluid}) {
    p->receive(e, kPatience);
    ASSERT_TRUE(e.has_hello());
    EXPECT_EQ(e.sender(), pb::ROLE_ORCHESTRATOR);
    EXPECT_EQ(e.receiver(), p->role());
    EXPECT_EQ(e.hello().role(), pb::ROLE_ORCHESTRATOR);
  }

  testing::Random rng(31);
  const testing::StepToFluid step = testing::StepToFluid::random(rng, 5000, true);
  pb::Envelope out;
  step.fill(*out.mutable_particle_to_fluid());
  dem.send(out, pb::ROLE_FLUID);
  EXPECT_EQ(out.sequence(), 2u);
  const Frame frame = hub.receive(kPatience);
  EXPECT_EQ(frame.from, pb::ROLE_DEM);
  hub.send_bytes(pb::ROLE_FLUID, frame.bytes);
  pb::Envelope in;
  fluid.receive(in, kPatience);
  ASSERT_TRUE(in.has_particle_to_fluid());
  step.expect_in(in.particle_to_fluid());
  EXPECT_EQ(in.sender(), pb::ROLE_DEM);
  EXPECT_EQ(in.receiver(), pb::ROLE_FLUID);
  EXPECT_EQ(in.sequence(), 2u);
}

// Scenario: 40 steps of 2e4 cells sent back to back, more than the persistent send buffers,
// so some go out while earlier ones are still in flight; each arrives intact and in order.
TEST_F(Channel, BackToBackSendsStayIntact) {
  Hub hub(endpoint);
  Peer dem(endpoint, pb::ROLE_DEM);
  testing::Random rng(32);
  std::vector<testing::StepToFluid> steps;
  pb::Envelope out;
  for (int i = 0; i < 40; ++i) {
    steps.push_back(testing::StepToFluid::random(rng, 20000 + 100 * i, i % 2 == 0));
    steps.back().fill(*out.mutable_particle_to_fluid());
    dem.send(out, pb::ROLE_ORCHESTRATOR);
  }
  Frame frame;
  pb::Envelope in;
  for (int i = 0; i < 40; ++i) {
    hub.receive(frame, kPatience);
    parse_envelope(frame.bytes, in);
    EXPECT_EQ(in.sequence(), static_cast<std::uint64_t>(i + 1));
    steps[static_cast<std::size_t>(i)].expect_in(in.particle_to_fluid());
  }
  // And the other way, hub to peer.
  for (int i = 0; i < 40; ++i) {
    steps[static_cast<std::size_t>(i)].fill(*out.mutable_particle_to_fluid());
    hub.send(pb::ROLE_DEM, out);
  }
  for (int i = 0; i < 40; ++i) {
    dem.receive(in, kPatience);
    steps[static_cast<std::size_t>(i)].expect_in(in.particle_to_fluid());
  }
}

// Scenario: the DEM sends ten steps before the hub exists; ZeroMQ holds them all, so the
// persistent send buffers run out and the later steps go in ZeroMQ-owned frames. Once the hub
// binds, all ten arrive intact and in order.
TEST_F(Channel, StepsQueuedBeforeTheHubBindsArriveIntact) {
  Peer dem(endpoint, pb::ROLE_DEM);
  testing::Random rng(34);
  std::vector<testing::StepToFluid> steps;
  pb::Envelope out;
  for (int i = 0; i < 10; ++i) {
    steps.push_back(testing::StepToFluid::random(rng, 1000 + 10 * i, true));
    steps.back().fill(*out.mutable_particle_to_fluid());
    dem.send(out, pb::ROLE_ORCHESTRATOR);
  }
  Hub hub(endpoint);
  Frame frame;
  pb::Envelope in;
  for (int i = 0; i < 10; ++i) {
    hub.receive(frame, kPatience);
    parse_envelope(frame.bytes, in);
    EXPECT_EQ(in.sequence(), static_cast<std::uint64_t>(i + 1));
    steps[static_cast<std::size_t>(i)].expect_in(in.particle_to_fluid());
  }
}

// Scenario: with nothing to receive, both ends give up at their deadline, not earlier and
// not much later (one poll slice plus scheduling).
TEST_F(Channel, ReceiveHonoursDeadline) {
  ChannelOptions o = short_heartbeats();
  Hub hub(endpoint, o);
  Peer dem(endpoint, pb::ROLE_DEM, o);
  for (int side = 0; side < 2; ++side) {
    const auto start = Clock::now();
    std::string message;
    const ErrorKind kind = error_of(
        [&] {
          if (side == 0) {
            hub.receive(milliseconds(300));
          } else {
            pb::Envelope e;
            dem.receive(e, milliseconds(300));
          }
        },
        &message);
    const auto elapsed = std::chrono::duration_cast<milliseconds>(Clock::now() - start);
    EXPECT_EQ(kind, ErrorKind::Timeout) << message;
    EXPECT_GE(elapsed.count(), 300);
    EXPECT_LT(elapsed.count(), 300 + 250);
  }
}

// Scenario: the hub sends to a role that never connected: PeerGone naming it, at once.
TEST_F(Channel, SendToAbsentPeerIsPeerGone) {
  Hub hub(endpoint);
  std::string message;
  EXPECT_EQ(error_of([&] { hub.send_bytes(pb::ROLE_FLUID, "x"); }, &message), ErrorKind::PeerGone);
  EXPECT_NE(message.find("fluid"), std::string::npos) << message;
  EXPECT_FALSE(hub.connected(pb::ROLE_FLUID));
}

// Scenario: the DEM peer says Hello and closes its socket: the hub's next receive reports
// PeerGone naming "dem" (once), connected() turns false, and a send to it fails the same way.
TEST_F(Channel, ClosedPeerIsReportedOnce) {
  Hub hub(endpoint, short_heartbeats());
  auto dem = std::make_unique<Peer>(endpoint, pb::ROLE_DEM, short_heartbeats());
  send_hello(*dem);
  EXPECT_EQ(hub.receive(kPatience).from, pb::ROLE_DEM);
  EXPECT_TRUE(hub.connected(pb::ROLE_DEM));
  dem.reset();
  const auto start = Clock::now();
  std::string message;
  EXPECT_EQ(error_of([&] { hub.receive(kPatience); }, &message), ErrorKind::PeerGone);
  EXPECT_LT(Clock::now() - start, milliseconds(1000));
  EXPECT_NE(message.find("dem peer disconnected"), std::string::npos) << message;
  EXPECT_FALSE(hub.connected(pb::ROLE_DEM));
  EXPECT_EQ(error_of([&] { hub.receive(milliseconds(100)); }), ErrorKind::Timeout);
  EXPECT_EQ(error_of([&] { hub.send_bytes(pb::ROLE_DEM, "x"); }), ErrorKind::PeerGone);
}

// Scenario: a DEM says Hello, reports an Error and closes at once; the hub notices the close
// before it reads either message. Both messages are still delivered, in order, the peer does
// not look connected again because of them, and the loss is reported once, after them.
TEST_F(Channel, MessagesBeforeDisconnectDeliveredThenLoss) {
  Hub hub(endpoint, short_heartbeats());
  {
    Peer dem(endpoint, pb::ROLE_DEM, short_heartbeats());
    send_hello(dem);
    pb::Envelope last;
    last.mutable_error()->set_code(pb::Error::CODE_NUMERICAL);
    last.mutable_error()->set_message("voidage below zero in cell 17");
    dem.send(last, pb::ROLE_ORCHESTRATOR);
  }
  std::this_thread::sleep_for(milliseconds(200));
  EXPECT_FALSE(hub.connected(pb::ROLE_DEM));  // reads the monitor's events
  pb::Envelope e;
  parse_envelope(hub.receive(kPatience).bytes, e);
  EXPECT_TRUE(e.has_hello());
  EXPECT_FALSE(hub.connected(pb::ROLE_DEM));
  parse_envelope(hub.receive(kPatience).bytes, e);
  ASSERT_TRUE(e.has_error());
  EXPECT_EQ(e.error().message(), "voidage below zero in cell 17");
  EXPECT_FALSE(hub.connected(pb::ROLE_DEM));
  EXPECT_EQ(error_of([&] { hub.receive(kPatience); }), ErrorKind::PeerGone);
  EXPECT_EQ(error_of([&] { hub.receive(milliseconds(100)); }), ErrorKind::Timeout);
}

// Scenario: the hub goes away under a connected peer: receive and send report PeerGone.
TEST_F(Channel, ClosedHubIsPeerGoneForPeer) {
  auto hub = std::make_unique<Hub>(endpoint, short_heartbeats());
  Peer fluid(endpoint, pb::ROLE_FLUID, short_heartbeats());
  send_hello(fluid);
  const Frame frame = hub->receive(kPatience);
  hub->send_bytes(pb::ROLE_FLUID, frame.bytes);
  pb::Envelope e;
  fluid.receive(e, kPatience);
  hub.reset();
  const auto start = Clock::now();
  std::string message;
  EXPECT_EQ(error_of([&] { fluid.receive(e, kPatience); }, &message), ErrorKind::PeerGone);
  EXPECT_LT(Clock::now() - start, milliseconds(1000));
  EXPECT_NE(message.find("lost its connection to the hub"), std::string::npos) << message;
  EXPECT_EQ(error_of([&] { send_hello(fluid); }), ErrorKind::PeerGone);
}

// Scenario: the orchestrator sends an Error; the peer's receive raises Remote with its code
// and text.
TEST_F(Channel, ErrorPayloadIsRemote) {
  Hub hub(endpoint);
  Peer dem(endpoint, pb::ROLE_DEM);
  send_hello(dem);
  hub.receive(kPatience);
  pb::Envelope error;
  error.mutable_error()->set_code(pb::Error::CODE_CASE_MISMATCH);
  error.mutable_error()->set_message("fluid was given another case");
  hub.send(pb::ROLE_DEM, error);
  pb::Envelope e;
  std::string message;
  EXPECT_EQ(error_of([&] { dem.receive(e, kPatience); }, &message), ErrorKind::Remote);
  EXPECT_NE(message.find("CODE_CASE_MISMATCH"), std::string::npos) << message;
  EXPECT_NE(message.find("fluid was given another case"), std::string::npos) << message;
  EXPECT_NE(message.find("orchestrator"), std::string::npos) << message;
}

// Scenario: a DEALER with a foreign routing id reaches the hub: Protocol naming it; then a
// "dem" sends a valid Hello split over three frames at arbitrary points, which the hub joins
// (frames carry chunks of one message); the hub goes on serving a proper peer afterwards.
TEST_F(Channel, ForeignPeerIsProtocolAndFramesAreJoined) {
  Hub hub(endpoint);
  testing::RawSocket stranger(ZMQ_DEALER);
  stranger.connect_as("xyz", endpoint);
  stranger.send("hello?");
  std::string message;
  EXPECT_EQ(error_of([&] { hub.receive(kPatience); }, &message), ErrorKind::Protocol);
  EXPECT_NE(message.find("'xyz'"), std::string::npos) << message;

  pb::Envelope hello;
  testing::stamp_header(hello, pb::ROLE_DEM, pb::ROLE_ORCHESTRATOR, 1);
  fill_hello(*hello.mutable_hello(), pb::ROLE_DEM, "raw", "case");
  const std::string bytes = testing::serialize(hello);
  testing::RawSocket chunked(ZMQ_DEALER);
  chunked.connect_as("dem", endpoint);
  chunked.send_in_three_frames(bytes);
  const Frame frame = hub.receive(kPatience);
  EXPECT_EQ(frame.from, pb::ROLE_DEM);
  EXPECT_EQ(frame.bytes, bytes);

  Peer fluid(endpoint, pb::ROLE_FLUID);
  send_hello(fluid);
  EXPECT_EQ(hub.receive(kPatience).from, pb::ROLE_FLUID);
}

// Scenario: a 150,000-cell step (12 MB, two frames of at most 8 MiB) from the DEM to the hub
// and back: joined and parsed exactly at both ends.
TEST_F(Channel, LargeMessageSpansFrames) {
  Hub hub(endpoint);
  Peer dem(endpoint, pb::ROLE_DEM);
  testing::Random rng(33);
  const testing::StepToFluid step = testing::StepToFluid::random(rng, 150000, true);
  pb::Envelope out, in;
  step.fill(*out.mutable_particle_to_fluid());
  dem.send(out, pb::ROLE_ORCHESTRATOR);
  EXPECT_GT(out.ByteSizeLong(), std::size_t{8} << 20);
  Frame frame;
  hub.receive(frame, kPatience);
  parse_envelope(frame.bytes, in);
  step.expect_in(in.particle_to_fluid());
  hub.send_bytes(pb::ROLE_DEM, frame.bytes);
  dem.receive(in, kPatience);
  step.expect_in(in.particle_to_fluid());
}

// Scenario: a fake hub (a raw ROUTER) sends a peer garbage, a message from protocol 2 and
// garbage in two frames: Malformed, VersionMismatch, Malformed; then a valid message split
// over two frames is received.
TEST_F(Channel, PeerRefusesBadMessagesFromHub) {
  testing::RawSocket fake_hub(ZMQ_ROUTER);
  ASSERT_EQ(zmq_bind(fake_hub.get(), endpoint.c_str()), 0);
  Peer dem(endpoint, pb::ROLE_DEM);
  send_hello(dem);
  EXPECT_EQ(fake_hub.receive(), "dem");
  fake_hub.receive();

  pb::Envelope e;
  fake_hub.send("dem", true);
  fake_hub.send(std::string("\xff\xff\xff\xff garbage", 12));
  EXPECT_EQ(error_of([&] { dem.receive(e, kPatience); }), ErrorKind::Malformed);

  pb::Envelope future;
  testing::stamp_header(future, pb::ROLE_ORCHESTRATOR, pb::ROLE_DEM, 1);
  future.set_protocol_version(2);
  future.mutable_ack();
  fake_hub.send("dem", true);
  fake_hub.send(testing::serialize(future));
  EXPECT_EQ(error_of([&] { dem.receive(e, kPatience); }), ErrorKind::VersionMismatch);

  fake_hub.send("dem", true);
  fake_hub.send("a", true);
  fake_hub.send("b");
  EXPECT_EQ(error_of([&] { dem.receive(e, kPatience); }), ErrorKind::Malformed);

  future.set_protocol_version(kProtocolVersion);
  future.mutable_ack()->set_what("fine");
  const std::string valid = testing::serialize(future);
  fake_hub.send("dem", true);
  fake_hub.send(valid.substr(0, 5), true);
  fake_hub.send(valid.substr(5));
  dem.receive(e, kPatience);
  EXPECT_EQ(e.ack().what(), "fine");
}

// Scenario: roles and options outside the contract are refused at construction or send.
TEST_F(Channel, InvalidRolesAndOptionsRefused) {
  EXPECT_EQ(error_of([&] { Peer p(endpoint, pb::ROLE_ORCHESTRATOR); }), ErrorKind::Protocol);
  EXPECT_EQ(error_of([&] { Peer p(endpoint, pb::ROLE_UNSPECIFIED); }), ErrorKind::Protocol);
  ChannelOptions bad;
  bad.heartbeat_timeout_ms = 0;
  EXPECT_EQ(error_of([&] { Hub h(endpoint, bad); }), ErrorKind::Io);
  Hub hub(endpoint);
  pb::Envelope e;
  e.mutable_ack();
  EXPECT_EQ(error_of([&] { hub.send(pb::ROLE_ORCHESTRATOR, e); }), ErrorKind::Protocol);
  EXPECT_FALSE(hub.connected(pb::ROLE_ORCHESTRATOR));
}

}  // namespace
}  // namespace bedsim::wire
