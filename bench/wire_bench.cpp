// Transport benchmark of the wire (docs/performance.md, "Transport"). One coupling-step
// message, a ParticleToFluid with every array filled (10 doubles per cell, about 80 bytes
// per cell), for 1e3 to 1e6 cells, over ipc and tcp loopback, beside the floors it is judged
// against, all in one run:
//   Memcpy            a plain memcpy of the serialized bytes
//   Encode / Decode   Protobuf serialization into a reused buffer / parse into a reused envelope
//   RawZmq            the same number of bytes bounced over a bare DEALER/ROUTER pair
//   Floor8            an 8-byte bare DEALER/ROUTER round trip
//   Step              the wire's round trip: the Peer (this thread) encodes and sends, the Hub
//                     (a thread) receives and decodes (Hub::receive into an envelope:
//                     from shared memory in place), re-encodes and sends back, the Peer
//                     receives and decodes: twice encode + send + receive + decode
//   StepView          Step with the peer reading the answer's arrays where they lie
//                     (EnvelopeView), optionally with check_arrays (a read of every value)
//   Forward           the real topology: DEM Peer -> Hub (forwards bytes) -> fluid Peer
//                     (decodes, re-encodes) -> Hub -> DEM Peer: the hub's extra hop
// Step, StepSmall and Forward run with the messages through the socket (shared:0) and
// through shared memory (shared:1, ChannelOptions::shared_memory: the socket carries 64-byte
// descriptors; the hub copies a message out of the sender's memory, and for Forward into its
// own for the receiver).
// bytes_per_second counts the payload bytes moved (both directions for the round trips).
// Run: build/bin/wire_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <random>
#include <stdlib.h>
#include <string>
#include <sys/resource.h>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>
#include <zmq.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "bedsim/wire/view.hpp"
#include "wire_topology.hpp"

namespace {

using namespace bedsim::wire;
using std::chrono::milliseconds;

constexpr milliseconds kDeadline(30000);

// A private run directory for the ipc sockets, removed at exit.
const std::string& run_dir() {
  static const std::string dir = [] {
    char pattern[] = "/tmp/bedsim-bench-XXXXXX";
    const char* made = ::mkdtemp(pattern);
    if (made == nullptr) std::abort();
    return std::string(made);
  }();
  return dir;
}
// Keeps its own copy of the path, taken at start-up: with run_dir()'s static made later (at
// the first benchmark), that static would be destroyed first and the directory left behind.
struct RunDirCleanup {
  std::string path = run_dir();
  ~RunDirCleanup() {
    std::error_code ignored;
    std::filesystem::remove_all(path, ignored);
  }
} cleanup;

// A fresh endpoint per benchmark run: transport 0 = ipc, 1 = tcp (port 0).
std::string endpoint(int transport) {
  static int counter = 0;
  return transport == 0 ? ipc_endpoint(run_dir(), "b" + std::to_string(counter++)) : tcp_endpoint();
}

const char* transport_name(int transport) {
  return transport == 0 ? "ipc" : "tcp";
}

// Minor page faults of the whole process so far: a step that allocates fresh memory faults
// its pages in (about 28 us each on the project's virtual machines).
long page_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

void report_faults(benchmark::State& state, long before) {
  state.counters["faults_per_iter"] =
      static_cast<double>(page_faults() - before) / static_cast<double>(state.iterations());
}

// A step message for n cells with every array filled with values in [0, 1).
void fill_step(pb::Envelope& e, std::size_t n) {
  std::mt19937_64 engine(n);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  pb::ParticleToFluid& m = *e.mutable_particle_to_fluid();
  const auto fill = [&](google::protobuf::RepeatedField<double>* f, std::size_t count) {
    f->Resize(static_cast<int>(count), 0.0);
    for (double& v : *f) v = u(engine);
  };
  m.set_step(1);
  m.set_time(1e-4);
  fill(m.mutable_voidage(), n);
  fill(m.mutable_drag_coefficient(), n);
  fill(m.mutable_drag_coefficient_velocity(), 3 * n);
  fill(m.mutable_explicit_force(), 3 * n);
  fill(m.mutable_heat_coefficient(), n);
  fill(m.mutable_heat_coefficient_temperature(), n);
  (*m.mutable_diagnostics())["particles"] = 3000;
}

std::size_t step_bytes(std::size_t n) {
  pb::Envelope e;
  fill_step(e, n);
  e.set_protocol_version(kProtocolVersion);
  e.set_sequence(1);
  e.set_sender(pb::ROLE_DEM);
  e.set_receiver(pb::ROLE_FLUID);
  return e.ByteSizeLong();
}

void say_hello(Peer& peer) {
  pb::Envelope hello;
  fill_hello(*hello.mutable_hello(), peer.role(), "wire_bench", "");
  peer.send(hello, pb::ROLE_ORCHESTRATOR);
}

// ---------------------------------------------------------------------------------------------

void BM_Memcpy(benchmark::State& state) {
  const std::size_t size = step_bytes(static_cast<std::size_t>(state.range(0)));
  std::vector<char> from(size, 1), to(size, 0);
  std::memcpy(to.data(), from.data(), size);  // warm-up: pages faulted in
  for (auto _ : state) {
    std::memcpy(to.data(), from.data(), size);
    benchmark::DoNotOptimize(to.data());
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * size));
  state.counters["msg_bytes"] = static_cast<double>(size);
}

void BM_Encode(benchmark::State& state) {
  pb::Envelope e;
  fill_step(e, static_cast<std::size_t>(state.range(0)));
  e.set_protocol_version(kProtocolVersion);
  std::vector<char> buffer(e.ByteSizeLong());
  e.SerializeWithCachedSizesToArray(reinterpret_cast<std::uint8_t*>(buffer.data()));  // warm-up
  for (auto _ : state) {
    const std::size_t size = e.ByteSizeLong();
    e.SerializeWithCachedSizesToArray(reinterpret_cast<std::uint8_t*>(buffer.data()));
    benchmark::DoNotOptimize(size);
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * buffer.size()));
}

void BM_Decode(benchmark::State& state) {
  pb::Envelope e;
  fill_step(e, static_cast<std::size_t>(state.range(0)));
  e.set_protocol_version(kProtocolVersion);
  const std::string bytes = e.SerializeAsString();
  pb::Envelope reused;
  parse_envelope(bytes, reused);  // warm-up: the arrays reach their capacity
  for (auto _ : state) {
    parse_envelope(bytes, reused);
    benchmark::DoNotOptimize(reused.particle_to_fluid().voidage().data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes.size()));
}

// Decoding into a new envelope every step: what reuse saves (each step allocates its arrays
// afresh, so this one has no warm-up to hide that).
void BM_DecodeFresh(benchmark::State& state) {
  pb::Envelope e;
  fill_step(e, static_cast<std::size_t>(state.range(0)));
  e.set_protocol_version(kProtocolVersion);
  const std::string bytes = e.SerializeAsString();
  for (auto _ : state) {
    pb::Envelope fresh;
    parse_envelope(bytes, fresh);
    benchmark::DoNotOptimize(fresh.particle_to_fluid().voidage().data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes.size()));
}

// ---------------------------------------------------------------------------------------------
// Bare ZeroMQ: a DEALER bouncing `size` bytes off a ROUTER that echoes them in a thread.

void BM_RawZmq(benchmark::State& state, bool floor8) {
  const int transport = static_cast<int>(state.range(0));
  const std::size_t size = floor8 ? 8 : step_bytes(static_cast<std::size_t>(state.range(1)));
  void* context = zmq_ctx_new();
  void* router = zmq_socket(context, ZMQ_ROUTER);
  void* dealer = zmq_socket(context, ZMQ_DEALER);
  int linger = 0;
  zmq_setsockopt(router, ZMQ_LINGER, &linger, sizeof linger);
  zmq_setsockopt(dealer, ZMQ_LINGER, &linger, sizeof linger);
  std::string bind = endpoint(transport);
  zmq_bind(router, bind.c_str());
  char bound[256];
  std::size_t bound_size = sizeof bound;
  zmq_getsockopt(router, ZMQ_LAST_ENDPOINT, bound, &bound_size);
  zmq_connect(dealer, bound);
  std::atomic<bool> stop{false};
  std::thread echo([&] {
    zmq_msg_t id, body;
    zmq_msg_init(&id);
    zmq_msg_init(&body);
    int timeout = 100;
    zmq_setsockopt(router, ZMQ_RCVTIMEO, &timeout, sizeof timeout);
    while (!stop.load()) {
      if (zmq_msg_recv(&id, router, 0) < 0) continue;
      zmq_msg_recv(&body, router, 0);
      zmq_msg_send(&id, router, ZMQ_SNDMORE);
      zmq_msg_send(&body, router, 0);
    }
    zmq_msg_close(&id);
    zmq_msg_close(&body);
  });
  std::vector<char> payload(size, 7);
  zmq_msg_t reply;
  zmq_msg_init(&reply);
  for (int warm_up = 0; warm_up < 3; ++warm_up) {
    zmq_send(dealer, payload.data(), size, 0);
    zmq_msg_recv(&reply, dealer, 0);
  }
  const long faults = page_faults();
  for (auto _ : state) {
    zmq_send(dealer, payload.data(), size, 0);
    zmq_msg_recv(&reply, dealer, 0);
  }
  report_faults(state, faults);
  stop = true;
  echo.join();
  zmq_msg_close(&reply);
  zmq_close(dealer);
  zmq_close(router);
  zmq_ctx_term(context);
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * 2 * size));
  state.SetLabel(transport_name(transport));
}

void BM_Floor8(benchmark::State& state) {
  BM_RawZmq(state, true);
}
void BM_RawZmqStep(benchmark::State& state) {
  BM_RawZmq(state, false);
}

// ---------------------------------------------------------------------------------------------
// The wire: Hub in a thread, Peer in the benchmark's thread.

// The hub's side of Step: receive, decode, re-encode, send back, until told to stop.
void hub_echo(Hub& hub, std::atomic<bool>& stop) {
  pb::Envelope e;
  while (!stop.load()) {
    pb::Role from = pb::ROLE_UNSPECIFIED;
    try {
      from = hub.receive(e, milliseconds(100));
    } catch (const WireError& error) {
      if (error.kind() == ErrorKind::Timeout) continue;
      throw;
    }
    hub.send(from, e);
  }
}

// The timed loop shared by the wire's round trips, `round_trip()` each; three untimed round
// trips first, so that every buffer has its size.
template <typename RoundTrip>
void time_round_trips(benchmark::State& state, RoundTrip&& round_trip) {
  for (int warm_up = 0; warm_up < 3; ++warm_up) round_trip();
  const long faults = page_faults();
  for (auto _ : state) round_trip();
  report_faults(state, faults);
}

// `dem` sends `out` to `to` and receives the answer into `in` (an envelope or a view).
template <typename In>
void time_round_trips(benchmark::State& state, Peer& dem, pb::Envelope& out, In& in, pb::Role to) {
  time_round_trips(state, [&] {
    dem.send(out, to);
    dem.receive(in, kDeadline);
  });
}

void report_payload(benchmark::State& state, const pb::Envelope& out, int transport) {
  const std::size_t size = out.ByteSizeLong();
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * 2 * size));
  state.counters["msg_bytes"] = static_cast<double>(size);
  state.SetLabel(transport_name(transport));
}

// Third argument 1: the peer sends through shared memory (ChannelOptions::shared_memory) and
// the hub answers the same way; only 64-byte descriptors cross the socket.
ChannelOptions peer_options(const benchmark::State& state, int index) {
  ChannelOptions options;
  options.shared_memory = state.range(index) != 0;
  return options;
}

void report_shared(benchmark::State& state, int index, const Peer& peer) {
  state.counters["shared"] = static_cast<double>(state.range(index));
  // Every timed message went the way its row says (none fell back inline).
  const TransferCounts c = peer.counts();
  state.counters["inline_share"] =
      static_cast<double>(c.sent_inline + c.received_inline) /
      static_cast<double>(c.sent_inline + c.received_inline + c.sent_shared + c.received_shared);
}

// A Hub answering in a thread (hub_echo) and a DEM Peer that has said Hello to it.
struct EchoWire {
  Hub hub;
  Peer dem;
  std::atomic<bool> stop{false};
  std::thread thread;
  EchoWire(int transport, const ChannelOptions& options)
      : hub(endpoint(transport)), dem(hub.endpoint(), pb::ROLE_DEM, options) {
    say_hello(dem);
    hub.receive(kDeadline);
    thread = std::thread([this] { hub_echo(hub, stop); });
  }
  ~EchoWire() {
    stop = true;
    thread.join();
  }
};

void BM_Step(benchmark::State& state) {
  const int transport = static_cast<int>(state.range(0));
  const auto cells = static_cast<std::size_t>(state.range(1));
  EchoWire wire(transport, peer_options(state, 2));
  pb::Envelope out, in;
  fill_step(out, cells);
  time_round_trips(state, wire.dem, out, in, pb::ROLE_ORCHESTRATOR);
  report_payload(state, out, transport);
  report_shared(state, 2, wire.dem);
}

// Step with the peer receiving into an EnvelopeView (view.hpp): the answer's arrays are read
// where they lie instead of being copied into an envelope. Fourth argument 1: the peer also
// runs check_arrays on each answer (every length, every value finite: a read of every value,
// what a receiver does first).
void BM_StepView(benchmark::State& state) {
  const int transport = static_cast<int>(state.range(0));
  const auto cells = static_cast<std::size_t>(state.range(1));
  const bool check = state.range(3) != 0;
  EchoWire wire(transport, peer_options(state, 2));
  pb::Envelope out;
  EnvelopeView in;
  fill_step(out, cells);
  time_round_trips(state, [&] {
    wire.dem.send(out, pb::ROLE_ORCHESTRATOR);
    wire.dem.receive(in, kDeadline);
    if (check) check_arrays(in, cells);
  });
  report_payload(state, out, transport);
  report_shared(state, 2, wire.dem);
  state.counters["check"] = static_cast<double>(check);
}

// Small-message round trip through the wire (an Ack each way): its overhead over Floor8.
void BM_StepSmall(benchmark::State& state) {
  const int transport = static_cast<int>(state.range(0));
  EchoWire wire(transport, peer_options(state, 1));
  pb::Envelope out, in;
  out.mutable_ack()->set_of_sequence(1);
  time_round_trips(state, wire.dem, out, in, pb::ROLE_ORCHESTRATOR);
  state.SetLabel(transport_name(transport));
  report_shared(state, 1, wire.dem);
}

// DEM -> hub -> fluid -> hub -> DEM, with the hub forwarding bytes (its real job).
void BM_Forward(benchmark::State& state) {
  const int transport = static_cast<int>(state.range(0));
  const auto cells = static_cast<std::size_t>(state.range(1));
  bedsim::bench::ForwardingTopology wire(
      endpoint(transport), "wire_bench", [](pb::Envelope& in) -> pb::Envelope& { return in; },
      peer_options(state, 2));
  pb::Envelope out, in;
  fill_step(out, cells);
  time_round_trips(state, wire.dem(), out, in, pb::ROLE_FLUID);
  report_payload(state, out, transport);
  report_shared(state, 2, wire.dem());
}

void cells_args(benchmark::internal::Benchmark* b) {
  for (std::int64_t cells : {1000, 10000, 100000, 1000000}) b->Arg(cells);
}
void transport_cells_args(benchmark::internal::Benchmark* b) {
  for (std::int64_t transport : {0, 1}) {
    for (std::int64_t cells : {1000, 10000, 100000, 1000000}) b->Args({transport, cells});
  }
}
void transport_cells_shared_args(benchmark::internal::Benchmark* b) {
  for (std::int64_t shared : {0, 1}) {
    for (std::int64_t transport : {0, 1}) {
      for (std::int64_t cells : {1000, 10000, 100000, 1000000}) b->Args({transport, cells, shared});
    }
  }
}
// StepView: transport, cells, shared memory, check_arrays.
void view_args(benchmark::internal::Benchmark* b) {
  for (std::int64_t check : {0, 1}) {
    for (std::int64_t transport : {0, 1}) {
      for (std::int64_t cells : {1000, 100000, 1000000}) b->Args({transport, cells, 1, check});
    }
    b->Args({0, 100000, 0, check});
  }
}

BENCHMARK(BM_Memcpy)->Apply(cells_args)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Encode)->Apply(cells_args)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Decode)->Apply(cells_args)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DecodeFresh)->Apply(cells_args)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Floor8)->Arg(0)->Arg(1)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_StepSmall)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Args({1, 1})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RawZmqStep)->Apply(transport_cells_args)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Step)
    ->Apply(transport_cells_shared_args)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_StepView)->Apply(view_args)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Forward)
    ->Apply(transport_cells_shared_args)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

}  // namespace

// The allocator settings that Hub and Peer apply, applied first so that the bare-ZeroMQ floors
// run under the same ones.
int main(int argc, char** argv) {
  keep_large_message_memory();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
