// Transport security (issue 12, docs/transport.md "Security"): a hub that would listen beyond
// loopback needs CURVE keys; a CURVE hub lets in the peers whose public keys it authorized and
// refuses any other key, and a peer without CURVE; key files keep secrets private; peers take
// their keys from the environment bedsim gives them.
#include <chrono>
#include <fstream>
#include <stdlib.h>
#include <string>
#include <sys/stat.h>

#include <gtest/gtest.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "wire_test_support.hpp"

namespace bedsim::wire {
namespace {

using std::chrono::milliseconds;

template <typename F>
std::string wire_error(F&& f, ErrorKind kind) {
  try {
    f();
  } catch (const WireError& e) {
    EXPECT_EQ(e.kind(), kind) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "no WireError, expected " << to_string(kind);
  return {};
}

void send_hello(Peer& peer) {
  pb::Envelope e;
  fill_hello(*e.mutable_hello(), peer.role(), "curve_test", "case");
  peer.send(e, pb::ROLE_ORCHESTRATOR);
}

// "tcp://0.0.0.0:PORT" as bound, to connect to through loopback.
std::string via_loopback(const std::string& bound) {
  return "tcp://127.0.0.1" + bound.substr(bound.rfind(':'));
}

// Scenario: which endpoints reach beyond this machine: every tcp address that is not loopback
// (the wildcard and 0.0.0.0 included), never ipc or inproc.
TEST(Curve, LoopbackEndpointsAreTold) {
  for (const char* local :
       {"tcp://127.0.0.1:5555", "tcp://127.0.0.1:*", "tcp://127.1.2.3:1", "tcp://localhost:5555",
        "tcp://[::1]:5555", "ipc:///tmp/x/hub.sock", "inproc://x"}) {
    EXPECT_FALSE(reaches_beyond_loopback(local)) << local;
  }
  for (const char* wide : {"tcp://*:5555", "tcp://0.0.0.0:5555", "tcp://10.1.2.3:5555",
                           "tcp://eth0:5555", "tcp://[::]:5555", "tcp://node7.cluster:5555"}) {
    EXPECT_TRUE(reaches_beyond_loopback(wide)) << wide;
  }
}

// Scenario: a hub asked to listen on every interface without keys refuses with a message that
// says why and what to do; on loopback it needs none.
TEST(Curve, ListeningBeyondLoopbackNeedsKeys) {
  const std::string m = wire_error([] { Hub hub("tcp://0.0.0.0:0"); }, ErrorKind::Io);
  EXPECT_NE(m.find("without authentication"), std::string::npos) << m;
  EXPECT_NE(m.find("bedsim keys --curve"), std::string::npos) << m;
  EXPECT_NO_THROW(Hub hub("tcp://127.0.0.1:0"));
}

// Scenario: a CURVE hub on 0.0.0.0 authorizes the DEM's key only. The DEM's Hello arrives
// (encrypted, authenticated); a fluid peer with another key pair is refused: the hub never
// receives from it and lists the refused key, and the peer's receive fails with Refused naming
// the CURVE key; a fluid peer without CURVE is refused too (the handshake's mechanism).
TEST(Curve, AuthorizedPeerIsLetInAndOthersAreRefused) {
  const CurveKeyPair hub_keys = curve_keypair(), dem_keys = curve_keypair(),
                     stranger = curve_keypair();
  ChannelOptions hub_options;
  hub_options.curve.public_key = hub_keys.public_key;
  hub_options.curve.secret_key = hub_keys.secret_key;
  hub_options.curve.authorized = {dem_keys.public_key};
  Hub hub("tcp://0.0.0.0:0", hub_options);
  const std::string endpoint = via_loopback(hub.endpoint());

  const auto client = [&hub_keys](const CurveKeyPair& own) {
    ChannelOptions o;
    o.curve.public_key = own.public_key;
    o.curve.secret_key = own.secret_key;
    o.curve.server_key = hub_keys.public_key;
    return o;
  };
  Peer dem(endpoint, pb::ROLE_DEM, client(dem_keys));
  send_hello(dem);
  const Frame frame = hub.receive(milliseconds(5000));
  EXPECT_EQ(frame.from, pb::ROLE_DEM);
  pb::Envelope e;
  parse_envelope(frame.bytes, e);
  EXPECT_TRUE(e.has_hello());

  Peer intruder(endpoint, pb::ROLE_FLUID, client(stranger));
  send_hello(intruder);
  pb::Envelope answer;
  const std::string m =
      wire_error([&] { intruder.receive(answer, milliseconds(5000)); }, ErrorKind::Refused);
  EXPECT_NE(m.find("refused the fluid peer's CURVE key"), std::string::npos) << m;
  wire_error([&] { hub.receive(milliseconds(500)); }, ErrorKind::Timeout);
  EXPECT_FALSE(hub.connected(pb::ROLE_FLUID));
  ASSERT_FALSE(hub.refused().empty());
  EXPECT_NE(hub.refused().front().find(stranger.public_key), std::string::npos)
      << hub.refused().front();

  ASSERT_EQ(::unsetenv("BEDSIM_CURVE_KEY"), 0);
  ASSERT_EQ(::unsetenv("BEDSIM_CURVE_SERVER"), 0);
  Peer plain(endpoint, pb::ROLE_FLUID);
  send_hello(plain);
  const std::string p =
      wire_error([&] { plain.receive(answer, milliseconds(5000)); }, ErrorKind::Refused);
  EXPECT_NE(p.find("disagree on security"), std::string::npos) << p;
  wire_error([&] { hub.receive(milliseconds(300)); }, ErrorKind::Timeout);
}

// Scenario: key files round-trip; a file with a secret must be private (0600, as written), a
// public file carries no secret, and a damaged line is named with the file.
TEST(Curve, KeyFilesKeepSecretsPrivate) {
  testing::TempDir dir;
  const CurveKeyPair keys = curve_keypair();
  const std::string secret = dir.path() + "/dem.key", pub = dir.path() + "/dem.pub";
  write_curve_key_file(secret, keys, false);
  write_curve_key_file(pub, keys, true);
  struct stat st {};
  ASSERT_EQ(::stat(secret.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  const CurveKeyPair back = read_curve_key_file(secret, true);
  EXPECT_EQ(back.public_key, keys.public_key);
  EXPECT_EQ(back.secret_key, keys.secret_key);
  const CurveKeyPair pub_back = read_curve_key_file(pub, false);
  EXPECT_EQ(pub_back.public_key, keys.public_key);
  EXPECT_TRUE(pub_back.secret_key.empty());
  EXPECT_NE(wire_error([&] { read_curve_key_file(pub, true); }, ErrorKind::Io).find("no 'secret"),
            std::string::npos);
  ASSERT_EQ(::chmod(secret.c_str(), 0644), 0);
  const std::string open = wire_error([&] { read_curve_key_file(secret, true); }, ErrorKind::Io);
  EXPECT_NE(open.find("mode 644"), std::string::npos) << open;
  EXPECT_NE(open.find(secret), std::string::npos) << open;
  std::ofstream(dir.path() + "/bad.key") << "public = tooshort\n";
  EXPECT_NE(wire_error([&] { read_curve_key_file(dir.path() + "/bad.key", false); }, ErrorKind::Io)
                .find("not 40 characters"),
            std::string::npos);
}

// Scenario: a peer's keys come from BEDSIM_CURVE_KEY and BEDSIM_CURVE_SERVER, both or neither.
TEST(Curve, PeersTakeTheirKeysFromTheEnvironment) {
  testing::TempDir dir;
  const CurveKeyPair own = curve_keypair(), hub = curve_keypair();
  write_curve_key_file(dir.path() + "/fluid.key", own, false);
  write_curve_key_file(dir.path() + "/hub.pub", hub, true);
  ASSERT_EQ(::setenv("BEDSIM_CURVE_KEY", (dir.path() + "/fluid.key").c_str(), 1), 0);
  ASSERT_EQ(::setenv("BEDSIM_CURVE_SERVER", (dir.path() + "/hub.pub").c_str(), 1), 0);
  const CurveSettings s = curve_from_environment();
  EXPECT_EQ(s.public_key, own.public_key);
  EXPECT_EQ(s.secret_key, own.secret_key);
  EXPECT_EQ(s.server_key, hub.public_key);
  ASSERT_EQ(::unsetenv("BEDSIM_CURVE_SERVER"), 0);
  EXPECT_NE(wire_error([] { curve_from_environment(); }, ErrorKind::Io).find("needs both"),
            std::string::npos);
  ASSERT_EQ(::unsetenv("BEDSIM_CURVE_KEY"), 0);
  EXPECT_FALSE(curve_from_environment().enabled());
}

}  // namespace
}  // namespace bedsim::wire
