// Liveness across real processes: a peer killed (SIGKILL) or stopped (SIGSTOP) mid-exchange is
// reported to the hub as PeerGone, and a hub killed or stopped is reported to its peer, within
// two heartbeat time-outs, with short heartbeats (100 ms interval, 500 ms time-out). A killed
// process closes its sockets at once; a stopped one keeps them open, so only the heartbeat
// time-out can tell, which the elapsed time shows (at least the time-out minus an interval).
#include <chrono>
#include <signal.h>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "child_process.hpp"
#include "echo.hpp"
#include "wire_test_support.hpp"

namespace bedsim::wire {
namespace {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

constexpr int kInterval = 100;
constexpr int kTimeout = 500;
constexpr milliseconds kPatience(20000);

ChannelOptions short_heartbeats() {
  ChannelOptions o;
  o.heartbeat_interval_ms = kInterval;
  o.heartbeat_timeout_ms = kTimeout;
  o.linger_ms = 200;
  o.poll_slice_ms = 20;
  return o;
}

std::vector<std::string> heartbeat_args() {
  return {"--heartbeat-interval-ms", std::to_string(kInterval), "--heartbeat-timeout-ms",
          std::to_string(kTimeout),  "--poll-slice-ms",         "20"};
}

std::vector<std::string> concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

long elapsed_ms(Clock::time_point since) {
  return static_cast<long>(std::chrono::duration_cast<milliseconds>(Clock::now() - since).count());
}

struct Loss {
  bool gone = false;
  std::string message;
  long after_ms = 0;
  int messages_before = 0;  // answers delivered between the signal and the loss
};

// Calls `receive` (from the moment the other process was signalled) until it throws: at most
// two messages that were already on their way, then the loss, or another error that ends it.
template <typename Receive>
Loss receive_until_loss(Receive&& receive) {
  const auto start = Clock::now();
  Loss loss;
  for (int attempt = 0; attempt < 3 && !loss.gone; ++attempt) {
    try {
      receive();
      ++loss.messages_before;
    } catch (const WireError& error) {
      loss.after_ms = elapsed_ms(start);
      loss.gone = error.kind() == ErrorKind::PeerGone;
      loss.message = error.what();
      if (!loss.gone) break;
    }
  }
  return loss;
}

// Hub side: an echoing fluid peer, ten steps, then `sig` to the peer right after step 11 is
// sent; receives until PeerGone (accepting the one answer that may have left in time).
Loss hub_survives(const std::string& param, int sig) {
  testing::TempDir dir;
  const testing::TransportParam transport_param(param);
  const std::string& transport = transport_param.transport();
  Hub hub(transport == "ipc" ? ipc_endpoint(dir.path(), "hub") : tcp_endpoint(),
          short_heartbeats());
  testing::Child fluid(concat(
      {testing::peer_program(), "--mode", "echo", "--role", "fluid", "--endpoint", hub.endpoint()},
      heartbeat_args()));
  pb::Envelope e;
  Frame frame = hub.receive(kPatience);
  parse_envelope(frame.bytes, e);
  EXPECT_TRUE(e.has_hello());
  fill_hello(*e.mutable_hello(), pb::ROLE_ORCHESTRATOR, "liveness_test", "test-case");
  hub.send(pb::ROLE_FLUID, e);
  for (std::uint64_t k = 0; k < 11; ++k) {
    echo::make_step(5, k, *e.mutable_particle_to_fluid());
    hub.send(pb::ROLE_FLUID, e);
    if (k < 10) hub.receive(frame, kPatience);
  }
  fluid.signal(sig);
  const Loss loss = receive_until_loss([&] { hub.receive(frame, milliseconds(4 * kTimeout)); });
  EXPECT_FALSE(hub.connected(pb::ROLE_FLUID));
  try {
    hub.send(pb::ROLE_FLUID, e);
    ADD_FAILURE() << "send to the lost fluid peer succeeded";
  } catch (const WireError& error) {
    EXPECT_EQ(error.kind(), ErrorKind::PeerGone) << error.what();
  }
  return loss;
}

// Peer side: a byte-echoing hub process, ten round trips, then `sig` to the hub; the peer
// receives until PeerGone.
Loss peer_survives(const std::string& param, int sig) {
  testing::TempDir dir;
  const testing::TransportParam transport_param(param);
  const std::string& transport = transport_param.transport();
  std::vector<std::string> args = {testing::peer_program(), "--mode", "hub"};
  if (transport == "ipc") args = concat(args, {"--endpoint", ipc_endpoint(dir.path(), "hub")});
  testing::Child hub(concat(args, heartbeat_args()), true);
  const std::string line = hub.read_line(kPatience);
  EXPECT_EQ(line.rfind("ENDPOINT ", 0), 0u) << line;
  Peer dem(line.substr(std::string("ENDPOINT ").size()), pb::ROLE_DEM, short_heartbeats());
  pb::Envelope out, in;
  for (std::uint64_t k = 0; k < 10; ++k) {
    echo::make_step(6, k, *out.mutable_particle_to_fluid());
    dem.send(out, pb::ROLE_ORCHESTRATOR);
    dem.receive(in, kPatience);
    EXPECT_EQ(in.particle_to_fluid().step(), k);
  }
  dem.send(out, pb::ROLE_ORCHESTRATOR);
  hub.signal(sig);
  const Loss loss = receive_until_loss([&] { dem.receive(in, milliseconds(4 * kTimeout)); });
  try {
    dem.send(out, pb::ROLE_ORCHESTRATOR);
    ADD_FAILURE() << "send after losing the hub succeeded";
  } catch (const WireError& error) {
    EXPECT_EQ(error.kind(), ErrorKind::PeerGone) << error.what();
  }
  return loss;
}

class Liveness : public ::testing::TestWithParam<std::string> {};

// Scenario: the fluid process is killed (SIGKILL) right after the hub sent it step 11.
TEST_P(Liveness, KilledPeerReportedToHub) {
  const Loss loss = hub_survives(GetParam(), SIGKILL);
  ASSERT_TRUE(loss.gone) << loss.message;
  EXPECT_NE(loss.message.find("fluid peer disconnected"), std::string::npos) << loss.message;
  EXPECT_LE(loss.messages_before, 1);
  EXPECT_LT(loss.after_ms, 2 * kTimeout);
  std::printf("killed peer reported after %ld ms\n", loss.after_ms);
}

// Scenario: the fluid process is stopped (SIGSTOP) right after the hub sent it step 11; its
// socket stays open, so only the missing heartbeat answers can tell.
TEST_P(Liveness, StoppedPeerReportedToHubByHeartbeat) {
  const Loss loss = hub_survives(GetParam(), SIGSTOP);
  ASSERT_TRUE(loss.gone) << loss.message;
  EXPECT_LE(loss.messages_before, 1);
  EXPECT_GE(loss.after_ms, kTimeout - kInterval - 50);
  EXPECT_LT(loss.after_ms, 2 * kTimeout);
  std::printf("stopped peer reported after %ld ms\n", loss.after_ms);
}

// Scenario: the hub process is killed (SIGKILL) right after the DEM sent it a step.
TEST_P(Liveness, KilledHubReportedToPeer) {
  const Loss loss = peer_survives(GetParam(), SIGKILL);
  ASSERT_TRUE(loss.gone) << loss.message;
  EXPECT_NE(loss.message.find("lost its connection to the hub"), std::string::npos) << loss.message;
  EXPECT_LE(loss.messages_before, 1);
  EXPECT_LT(loss.after_ms, 2 * kTimeout);
  std::printf("killed hub reported after %ld ms\n", loss.after_ms);
}

// Scenario: the hub process is stopped (SIGSTOP) right after the DEM sent it a step.
TEST_P(Liveness, StoppedHubReportedToPeerByHeartbeat) {
  const Loss loss = peer_survives(GetParam(), SIGSTOP);
  ASSERT_TRUE(loss.gone) << loss.message;
  EXPECT_LE(loss.messages_before, 1);
  EXPECT_GE(loss.after_ms, kTimeout - kInterval - 50);
  EXPECT_LT(loss.after_ms, 2 * kTimeout);
  std::printf("stopped hub reported after %ld ms\n", loss.after_ms);
}

// With "_shm" the peers send through shared memory: a process that dies holding (or mapping)
// a region is reported the same way.
INSTANTIATE_TEST_SUITE_P(Transports, Liveness,
                         ::testing::Values("ipc", "tcp", "ipc_shm", "tcp_shm"),
                         [](const auto& param_info) { return param_info.param; });

}  // namespace
}  // namespace bedsim::wire
