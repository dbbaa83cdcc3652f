// wire_test_peer: a stand-in process for the wire's integration tests (a "solver dummy" in
// preCICE's sense), speaking the protocol through bedsim_wire and nothing else.
//   --mode echo   a fluid peer: answers every ParticleToFluid with echo::answer()
//   --mode drive  a DEM peer: sends --steps steps to the fluid, checks each answer bit for bit
//   --mode hub    a hub that returns every message to its sender; prints "ENDPOINT <e>"
// Exit status: 0 done, 2 usage, 3 unexpected message or other error, 4 an answer differed,
// 10 + ErrorKind for a WireError.
#include <chrono>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "echo.hpp"

namespace {

using namespace bedsim::wire;

struct Settings {
  std::string mode;
  std::string endpoint;
  std::string role = "fluid";
  std::string case_hash = "test-case";
  std::uint64_t steps = 0;
  std::uint64_t seed = 1;
  int deadline_ms = 30000;
  ChannelOptions channel;
};

void handshake(Peer& peer, const Settings& s) {
  pb::Envelope e;
  fill_hello(*e.mutable_hello(), peer.role(), "wire_test_peer", s.case_hash);
  peer.send(e, pb::ROLE_ORCHESTRATOR);
  peer.receive(e, std::chrono::milliseconds(s.deadline_ms));
  if (!e.has_hello()) throw WireError(ErrorKind::Protocol, "expected the hub's Hello");
  check_hello(e.hello(), s.case_hash);
}

// Answers a Control with an Ack; true if it was STOP.
bool acknowledge(Peer& peer, const pb::Envelope& control, pb::Envelope& reply) {
  reply.Clear();
  reply.mutable_ack()->set_of_sequence(control.sequence());
  reply.mutable_ack()->set_what(pb::Control::Kind_Name(control.control().kind()));
  peer.send(reply, control.sender());
  return control.control().kind() == pb::Control::KIND_STOP;
}

int run_echo(Peer& peer, const Settings& s) {
  handshake(peer, s);
  pb::Envelope in, out;
  for (;;) {
    peer.receive(in, std::chrono::milliseconds(s.deadline_ms));
    if (in.has_particle_to_fluid()) {
      check_array_lengths(in, static_cast<std::uint64_t>(in.particle_to_fluid().voidage_size()));
      echo::answer(in.particle_to_fluid(), *out.mutable_fluid_to_particle());
      peer.send(out, in.sender());
    } else if (in.has_control()) {
      if (acknowledge(peer, in, out)) return 0;
    } else {
      std::fprintf(stderr, "wire_test_peer: unexpected %s\n", payload_name(in));
      return 3;
    }
  }
}

int run_drive(Peer& peer, const Settings& s) {
  handshake(peer, s);
  pb::Envelope out, in;
  pb::FluidToParticle expected;
  std::string why;
  for (std::uint64_t k = 0; k < s.steps; ++k) {
    echo::make_step(s.seed, k, *out.mutable_particle_to_fluid());
    peer.send(out, pb::ROLE_FLUID);
    peer.receive(in, std::chrono::milliseconds(s.deadline_ms));
    if (!in.has_fluid_to_particle()) {
      std::fprintf(stderr, "wire_test_peer: step %llu: unexpected %s\n",
                   static_cast<unsigned long long>(k), payload_name(in));
      return 3;
    }
    echo::answer(out.particle_to_fluid(), expected);
    if (!echo::same(in.fluid_to_particle(), expected, why)) {
      std::fprintf(stderr, "wire_test_peer: step %llu: %s\n", static_cast<unsigned long long>(k),
                   why.c_str());
      return 4;
    }
  }
  out.Clear();
  out.mutable_ack()->set_what("done");
  peer.send(out, pb::ROLE_ORCHESTRATOR);
  for (;;) {
    peer.receive(in, std::chrono::milliseconds(s.deadline_ms));
    if (in.has_control() && acknowledge(peer, in, out)) return 0;
  }
}

int run_hub(const Settings& s) {
  Hub hub(s.endpoint.empty() ? tcp_endpoint() : s.endpoint, s.channel);
  std::printf("ENDPOINT %s\n", hub.endpoint().c_str());
  std::fflush(stdout);
  Frame frame;
  for (;;) {
    hub.receive(frame, std::chrono::milliseconds(s.deadline_ms));
    hub.send_bytes(frame.from, frame.bytes);
  }
}

}  // namespace

int main(int argc, char** argv) {
  Settings s;
  CLI::App app{"wire_test_peer: a stand-in process for the wire's integration tests"};
  app.add_option("--mode", s.mode, "echo, drive or hub")
      ->required()
      ->check(CLI::IsMember({"echo", "drive", "hub"}));
  app.add_option("--endpoint", s.endpoint,
                 "the hub's endpoint (hub mode: to bind; default tcp "
                 "on a free port)");
  app.add_option("--role", s.role, "dem or fluid")->check(CLI::IsMember({"dem", "fluid"}));
  app.add_option("--case-hash", s.case_hash, "case hash sent in the Hello");
  app.add_option("--steps", s.steps, "steps to drive");
  app.add_option("--seed", s.seed, "seed of the driven steps");
  app.add_option("--deadline-ms", s.deadline_ms, "deadline of every receive");
  app.add_option("--heartbeat-interval-ms", s.channel.heartbeat_interval_ms);
  app.add_option("--heartbeat-timeout-ms", s.channel.heartbeat_timeout_ms);
  app.add_option("--poll-slice-ms", s.channel.poll_slice_ms);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  try {
    if (s.mode == "hub") return run_hub(s);
    if (s.endpoint.empty()) {
      std::fprintf(stderr, "wire_test_peer: --endpoint is required in %s mode\n", s.mode.c_str());
      return 2;
    }
    Peer peer(s.endpoint, role_from_name(s.role), s.channel);
    return s.mode == "echo" ? run_echo(peer, s) : run_drive(peer, s);
  } catch (const WireError& e) {
    std::fprintf(stderr, "wire_test_peer (%s): %s: %s\n", s.mode.c_str(), to_string(e.kind()),
                 e.what());
    return 10 + static_cast<int>(e.kind());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wire_test_peer (%s): %s\n", s.mode.c_str(), e.what());
    return 3;
  }
}
