// Messages through shared memory (docs/transport.md, "Shared memory"): exact both ways over
// ipc and tcp, a sender that never overwrites an unread message, forged descriptors refused
// with their reason, and the environment switch. Hub and Peers in one process here; the
// cross-process exchange is in integration/exchange_test.cpp.
#include <array>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <fcntl.h>
#include <stdlib.h>
#include <string>
#include <unistd.h>

#include <gtest/gtest.h>
#include <zmq.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "bedsim/wire/view.hpp"
#include "raw_socket.hpp"
#include "wire_test_support.hpp"

namespace bedsim::wire {
namespace {

using std::chrono::milliseconds;
constexpr milliseconds kPatience(5000);

constexpr const char* kProgram = "shared_memory_test";

template <typename F>
ErrorKind error_of(F&& f, std::string& message) {
  try {
    f();
  } catch (const WireError& e) {
    message = e.what();
    return e.kind();
  }
  ADD_FAILURE() << "no WireError";
  return ErrorKind::Io;
}

// The descriptor frame as the 8 words docs/transport.md lists: magic, pid, fd, inode, length,
// generation, size, reserved.
using Words = std::array<std::uint64_t, 8>;
Words words_of(const std::string& frame) {
  Words w{};
  EXPECT_EQ(frame.size(), sizeof w);
  std::memcpy(w.data(), frame.data(), std::min(frame.size(), sizeof w));
  return w;
}
std::string frame_of(const Words& w) {
  return std::string(reinterpret_cast<const char*>(w.data()), sizeof w);
}

class SharedMemory : public ::testing::TestWithParam<std::string> {
 protected:
  testing::TempDir dir;
  std::string endpoint =
      GetParam() == "ipc" ? ipc_endpoint(dir.path(), "hub") : tcp_endpoint("127.0.0.1", 0);
};

// Scenario: a DEM peer with shared memory on sends steps of 0, 1, 1000 and 100,000 cells
// (arbitrary bit patterns, NaNs included) to the hub, which answers each with as many cells;
// every value arrives bit for bit, and every message of the DEM and every answer went through
// shared memory (only 64-byte descriptors crossed the socket). A fluid peer without the
// option gets its answer inline.
TEST_P(SharedMemory, StepsBothWaysExactThroughSharedMemory) {
  Hub hub(endpoint);
  Peer dem(hub.endpoint(), pb::ROLE_DEM, testing::with_shared_memory());
  Peer fluid(hub.endpoint(), pb::ROLE_FLUID);
  EXPECT_TRUE(dem.shared_memory());
  EXPECT_FALSE(fluid.shared_memory());
  testing::send_hello(dem, kProgram);
  testing::send_hello(fluid, kProgram);
  Frame frame;
  hub.receive(frame, kPatience);
  hub.receive(frame, kPatience);

  testing::Random rng(5);
  pb::Envelope out, in, back;
  for (std::size_t cells :
       {std::size_t{0}, std::size_t{1}, std::size_t{1000}, std::size_t{100000}}) {
    const testing::StepToFluid step = testing::StepToFluid::random(rng, cells, true);
    step.fill(*out.mutable_particle_to_fluid());
    dem.send(out, pb::ROLE_FLUID);
    hub.receive(frame, kPatience);
    ASSERT_EQ(frame.from, pb::ROLE_DEM);
    parse_envelope(frame.bytes, in);
    step.expect_in(in.particle_to_fluid());

    const testing::StepToParticles answer = testing::StepToParticles::random(rng, cells, true);
    answer.fill(*back.mutable_fluid_to_particle());
    hub.send(pb::ROLE_DEM, back);
    dem.receive(in, kPatience);
    answer.expect_in(in.fluid_to_particle());
  }
  hub.send(pb::ROLE_FLUID, back);
  fluid.receive(in, kPatience);
  EXPECT_TRUE(in.has_fluid_to_particle());

  const TransferCounts d = dem.counts();
  EXPECT_EQ(d.sent_shared, 5u);  // Hello and 4 steps
  EXPECT_EQ(d.sent_inline, 0u);
  EXPECT_EQ(d.received_shared, 4u);
  EXPECT_EQ(d.received_inline, 0u);
  const TransferCounts h = hub.counts();
  EXPECT_EQ(h.received_shared, 5u);
  EXPECT_EQ(h.received_inline, 1u);  // the fluid's Hello
  EXPECT_EQ(h.sent_shared, 4u);
  EXPECT_EQ(h.sent_inline, 1u);  // to the fluid
  EXPECT_EQ(fluid.counts().received_inline, 1u);
}

INSTANTIATE_TEST_SUITE_P(Transports, SharedMemory, ::testing::Values("ipc", "tcp"),
                         [](const auto& param_info) { return param_info.param; });

// A hub and a shared-memory DEM peer that has said Hello to it (ipc).
struct HubAndSharedDem {
  testing::TempDir dir;
  Hub hub{ipc_endpoint(dir.path(), "hub")};
  Peer dem{hub.endpoint(), pb::ROLE_DEM, testing::with_shared_memory()};
  HubAndSharedDem() {
    testing::send_hello(dem, kProgram);
    hub.receive(kPatience);
  }
};

// Scenario: the hub sends 7 different steps to a shared-memory DEM that reads none of them
// yet. The hub has 4 regions: the first 4 go through them, and since none of them has been
// read, the last 3 go inline instead of overwriting one. The DEM then reads all 7 exact, in
// order; the regions are free again and the next message uses one.
TEST(SharedMemoryRegions, AnUnreadMessageIsNeverOverwritten) {
  HubAndSharedDem wire;
  Hub& hub = wire.hub;
  Peer& dem = wire.dem;

  testing::Random rng(9);
  std::vector<testing::StepToParticles> sent;
  pb::Envelope out, in;
  for (int k = 0; k < 7; ++k) {
    sent.push_back(testing::StepToParticles::random(rng, 500 + 100 * k, true));
    sent.back().fill(*out.mutable_fluid_to_particle());
    hub.send(pb::ROLE_DEM, out);
  }
  EXPECT_EQ(hub.counts().sent_shared, 4u);
  EXPECT_EQ(hub.counts().sent_inline, 3u);
  for (int k = 0; k < 7; ++k) {
    dem.receive(in, kPatience);
    sent[static_cast<std::size_t>(k)].expect_in(in.fluid_to_particle());
  }
  EXPECT_EQ(dem.counts().received_shared, 4u);
  EXPECT_EQ(dem.counts().received_inline, 3u);
  hub.send(pb::ROLE_DEM, out);
  dem.receive(in, kPatience);
  EXPECT_EQ(hub.counts().sent_shared, 5u);
}

// Scenario: with shared memory on both ways, an Error and an Ack go through the socket (often
// a process's last words before it exits, when its region can no longer be opened), from the
// peer and from the hub; a step after them goes through shared memory again.
TEST(SharedMemoryRegions, ErrorsAndAcksGoInline) {
  HubAndSharedDem wire;
  pb::Envelope error, ack, in;
  error.mutable_error()->set_code(pb::Error::CODE_BAD_MESSAGE);
  error.mutable_error()->set_message("a torn checkpoint");
  ack.mutable_ack()->set_of_sequence(1);
  wire.dem.send(error, pb::ROLE_ORCHESTRATOR);
  wire.dem.send(ack, pb::ROLE_ORCHESTRATOR);
  EXPECT_EQ(wire.hub.receive(in, kPatience), pb::ROLE_DEM);
  EXPECT_EQ(in.error().message(), "a torn checkpoint");
  wire.hub.receive(in, kPatience);
  EXPECT_TRUE(in.has_ack());
  const std::uint64_t dem_shared = wire.dem.counts().sent_shared;  // its Hello
  EXPECT_EQ(wire.dem.counts().sent_inline, 2u);
  wire.hub.send(pb::ROLE_DEM, ack);
  wire.dem.receive(in, kPatience);
  EXPECT_TRUE(in.has_ack());
  EXPECT_EQ(wire.hub.counts().sent_inline, 1u);
  EXPECT_EQ(wire.hub.counts().sent_shared, 0u);

  testing::Random rng(12);
  const auto step = testing::StepToParticles::random(rng, 300, true);
  pb::Envelope out;
  step.fill(*out.mutable_fluid_to_particle());
  wire.hub.send(pb::ROLE_DEM, out);
  wire.dem.receive(in, kPatience);
  step.expect_in(in.fluid_to_particle());
  EXPECT_EQ(wire.hub.counts().sent_shared, 1u);
  EXPECT_EQ(wire.dem.counts().sent_shared, dem_shared);
}

// Scenario: the hub sends 6 messages whose bytes do not parse (raw bytes through send_bytes)
// to a shared-memory DEM, which refuses each as Malformed, alternately receiving into an
// envelope and into a view. A refused message frees its region all the same: all 6 and a
// valid step after them go through shared memory (with the hub's 4 regions, refused messages
// left held would send the 5th inline), and the step arrives exact.
TEST(SharedMemoryRegions, AMessageThatDoesNotParseStillFreesItsRegion) {
  HubAndSharedDem wire;
  Hub& hub = wire.hub;
  Peer& dem = wire.dem;

  const std::string garbage(4096, '\xff');  // a tag varint longer than ten bytes
  pb::Envelope in;
  EnvelopeView view;
  for (int k = 0; k < 6; ++k) {
    hub.send_bytes(pb::ROLE_DEM, garbage);
    std::string message;
    const ErrorKind kind = error_of(
        [&] {
          if (k % 2 == 0) {
            dem.receive(in, kPatience);
          } else {
            dem.receive(view, kPatience);
          }
        },
        message);
    EXPECT_EQ(kind, ErrorKind::Malformed) << k << ": " << message;
  }
  EXPECT_EQ(hub.counts().sent_shared, 6u);
  EXPECT_EQ(hub.counts().sent_inline, 0u);

  testing::Random rng(11);
  const auto step = testing::StepToParticles::random(rng, 700, true);
  pb::Envelope out;
  step.fill(*out.mutable_fluid_to_particle());
  hub.send(pb::ROLE_DEM, out);
  dem.receive(in, kPatience);
  step.expect_in(in.fluid_to_particle());
  EXPECT_EQ(hub.counts().sent_shared, 7u);
  EXPECT_EQ(dem.counts().received_shared, 1u);  // the refused ones are not counted
}

// Scenario: a fake hub (a raw ROUTER) catches the descriptor of a real shared-memory Hello;
// replayed to the real hub by a raw "dem" DEALER it delivers the Hello. Altered, it is
// refused with its reason and the hub goes on: another generation (Malformed, "generation"),
// another inode ("does not match"), a size beyond the region ("announces"), the number of an
// ordinary file this process holds open ("not a bedsim region"), a process that does not
// exist (Io, "cannot open").
TEST(SharedMemoryRegions, ForgedDescriptorsAreRefusedWithTheirReason) {
  testing::TempDir dir;
  testing::RawSocket fake_hub(ZMQ_ROUTER);
  const std::string fake = ipc_endpoint(dir.path(), "fake");
  ASSERT_EQ(zmq_bind(fake_hub.get(), fake.c_str()), 0);
  Peer sender(fake, pb::ROLE_DEM, testing::with_shared_memory());
  testing::send_hello(sender, kProgram);
  EXPECT_EQ(fake_hub.receive(), "dem");
  const std::string descriptor = fake_hub.receive();
  ASSERT_EQ(descriptor.size(), 64u);
  EXPECT_EQ(descriptor[0], '\0');

  Hub hub(ipc_endpoint(dir.path(), "hub"));
  testing::RawSocket forger(ZMQ_DEALER);
  ASSERT_EQ(zmq_setsockopt(forger.get(), ZMQ_ROUTING_ID, "dem", 3), 0);
  ASSERT_EQ(zmq_connect(forger.get(), hub.endpoint().c_str()), 0);
  forger.send(descriptor);
  pb::Envelope hello;
  parse_envelope(hub.receive(kPatience).bytes, hello);
  EXPECT_EQ(hello.hello().program(), "shared_memory_test");

  const Words valid = words_of(descriptor);
  const std::string file = dir.path() + "/ordinary";
  const int ordinary = ::open(file.c_str(), O_CREAT | O_RDWR, 0600);
  ASSERT_GE(ordinary, 0);
  ASSERT_EQ(::ftruncate(ordinary, 1 << 20), 0);
  struct Forgery {
    int word;
    std::uint64_t value;
    ErrorKind kind;
    const char* reason;
  };
  const Forgery forgeries[] = {
      {5, valid[5] + 1, ErrorKind::Malformed, "generation"},
      {3, valid[3] + 1, ErrorKind::Malformed, "does not match"},
      {6, valid[4], ErrorKind::Malformed, "announces"},
      {2, static_cast<std::uint64_t>(ordinary), ErrorKind::Malformed, "not a bedsim region"},
      {1, 0x7ffffff0, ErrorKind::Io, "cannot open"},
  };
  for (const Forgery& f : forgeries) {
    Words w = valid;
    w[static_cast<std::size_t>(f.word)] = f.value;
    forger.send(frame_of(w));
    std::string message;
    EXPECT_EQ(error_of([&] { hub.receive(kPatience); }, message), f.kind) << f.reason;
    EXPECT_NE(message.find(f.reason), std::string::npos) << message;
    EXPECT_NE(message.find("dem"), std::string::npos) << message;
  }
  ::close(ordinary);
  forger.send(descriptor);
  parse_envelope(hub.receive(kPatience).bytes, hello);
  EXPECT_EQ(hello.hello().program(), "shared_memory_test");
}

// Scenario: BEDSIM_SHARED_MEMORY=1 turns a Peer's shared memory on, 0 leaves it off, another
// value is an Io error that names the variable and the values it takes.
TEST(SharedMemoryRegions, TheEnvironmentSwitch) {
  testing::TempDir dir;
  const std::string endpoint = ipc_endpoint(dir.path(), "hub");
  ::setenv("BEDSIM_SHARED_MEMORY", "1", 1);
  EXPECT_TRUE(Peer(endpoint, pb::ROLE_DEM).shared_memory());
  ::setenv("BEDSIM_SHARED_MEMORY", "0", 1);
  EXPECT_FALSE(Peer(endpoint, pb::ROLE_DEM).shared_memory());
  ::setenv("BEDSIM_SHARED_MEMORY", "yes", 1);
  std::string message;
  EXPECT_EQ(error_of([&] { Peer peer(endpoint, pb::ROLE_DEM); }, message), ErrorKind::Io);
  EXPECT_NE(message.find("BEDSIM_SHARED_MEMORY is 'yes'"), std::string::npos) << message;
  ::unsetenv("BEDSIM_SHARED_MEMORY");
  EXPECT_FALSE(Peer(endpoint, pb::ROLE_DEM).shared_memory());
}

}  // namespace
}  // namespace bedsim::wire
