// Endpoints: ipc sockets only in private directories and within the sun_path limit; tcp on
// loopback with port 0 resolved to a real port by the hub.
#include <string>
#include <sys/stat.h>

#include <gtest/gtest.h>

#include "bedsim/wire/channel.hpp"
#include "wire_test_support.hpp"

namespace bedsim::wire {
namespace {

ErrorKind endpoint_error(const std::string& dir, const std::string& name) {
  try {
    ipc_endpoint(dir, name);
  } catch (const WireError& e) {
    return e.kind();
  }
  ADD_FAILURE() << "ipc_endpoint accepted '" << dir << "', '" << name << "'";
  return ErrorKind::Timeout;
}

// Scenario: a missing run directory is created with mode 0700 and the endpoint names a socket
// file in it.
TEST(Endpoint, CreatesPrivateDirectory) {
  testing::TempDir tmp;
  const std::string dir = tmp.path() + "/run";
  EXPECT_EQ(ipc_endpoint(dir, "hub"), "ipc://" + dir + "/hub.sock");
  struct stat info {};
  ASSERT_EQ(::stat(dir.c_str(), &info), 0);
  EXPECT_TRUE(S_ISDIR(info.st_mode));
  EXPECT_EQ(info.st_mode & 0777, 0700u);
}

// Scenario: a directory that group or others may enter (0755, 0750, 0701) is refused as Io
// with a message naming its mode, and so is a symbolic link to a private directory.
TEST(Endpoint, NonPrivateDirectoryRefused) {
  testing::TempDir tmp;
  for (const mode_t mode : {0755, 0750, 0701}) {
    ASSERT_EQ(::chmod(tmp.path().c_str(), mode), 0);
    try {
      ipc_endpoint(tmp.path(), "hub");
      ADD_FAILURE() << "mode " << std::oct << mode << " accepted";
    } catch (const WireError& e) {
      EXPECT_EQ(e.kind(), ErrorKind::Io);
      EXPECT_NE(std::string(e.what()).find("has mode 0"), std::string::npos) << e.what();
    }
  }
  ASSERT_EQ(::chmod(tmp.path().c_str(), 0700), 0);
  EXPECT_NO_THROW(ipc_endpoint(tmp.path(), "hub"));
  const std::string link = tmp.path() + "/link";
  ASSERT_EQ(::mkdir((tmp.path() + "/private").c_str(), 0700), 0);
  ASSERT_EQ(::symlink((tmp.path() + "/private").c_str(), link.c_str()), 0);
  EXPECT_EQ(endpoint_error(link, "hub"), ErrorKind::Io);
}

// Scenario: socket paths of exactly 107 bytes are accepted, 108 refused (sun_path holds 108
// bytes with the NUL).
TEST(Endpoint, PathLimitIs107Bytes) {
  testing::TempDir tmp;
  const std::string prefix = tmp.path() + "/";
  const std::string suffix = ".sock";
  const std::size_t fits = 107 - prefix.size() - suffix.size();
  const std::string ok = ipc_endpoint(tmp.path(), std::string(fits, 'n'));
  EXPECT_EQ(ok.size(), std::string("ipc://").size() + 107);
  EXPECT_EQ(endpoint_error(tmp.path(), std::string(fits + 1, 'n')), ErrorKind::Io);
}

// Scenario: no name, a name with a slash, or a parent that does not exist.
TEST(Endpoint, BadNamesAndMissingParentRefused) {
  testing::TempDir tmp;
  EXPECT_EQ(endpoint_error(tmp.path(), ""), ErrorKind::Io);
  EXPECT_EQ(endpoint_error(tmp.path(), "a/b"), ErrorKind::Io);
  EXPECT_EQ(endpoint_error(tmp.path() + "/missing/run", "hub"), ErrorKind::Io);
}

// Scenario: tcp defaults to loopback; port 0 asks for any free port, which the hub reports
// after binding, and a peer reaches the hub there.
TEST(Endpoint, TcpPortZeroResolved) {
  EXPECT_EQ(tcp_endpoint(), "tcp://127.0.0.1:*");
  EXPECT_EQ(tcp_endpoint("127.0.0.1", 5555), "tcp://127.0.0.1:5555");
  EXPECT_THROW(tcp_endpoint("127.0.0.1", 70000), WireError);
  EXPECT_THROW(tcp_endpoint("", 1), WireError);

  Hub hub(tcp_endpoint());
  const std::string bound = hub.endpoint();
  const std::string prefix = "tcp://127.0.0.1:";
  ASSERT_EQ(bound.compare(0, prefix.size(), prefix), 0) << bound;
  const std::string digits = bound.substr(prefix.size());
  ASSERT_FALSE(digits.empty()) << bound;
  ASSERT_EQ(digits.find_first_not_of("0123456789"), std::string::npos) << bound;
  const int port = std::stoi(digits);
  EXPECT_GT(port, 0);
  EXPECT_LE(port, 65535);

  Peer peer(bound, pb::ROLE_DEM);
  pb::Envelope hello;
  fill_hello(*hello.mutable_hello(), pb::ROLE_DEM, "endpoint_test", "");
  peer.send(hello, pb::ROLE_ORCHESTRATOR);
  const Frame frame = hub.receive(std::chrono::seconds(5));
  EXPECT_EQ(frame.from, pb::ROLE_DEM);
}

// Scenario: a second hub on the same ipc path would silently take the socket over; it is
// refused while the first one is bound.
TEST(Endpoint, SecondBindToIpcPathRefused) {
  testing::TempDir tmp;
  const std::string endpoint = ipc_endpoint(tmp.path(), "hub");
  Hub first(endpoint);
  try {
    Hub second(endpoint);
    ADD_FAILURE() << "second hub bound " << endpoint;
  } catch (const WireError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Io);
    EXPECT_NE(std::string(e.what()).find("exists"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bedsim::wire
