// Endpoint helpers (channel.hpp). An ipc socket is a file: anyone who can enter its directory
// can connect to it, and a second bind to the same path silently takes it over (DESIGN.md),
// so the socket lives in a directory private to the user, one per run.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <sys/stat.h>
#include <unistd.h>

#include "bedsim/wire/channel.hpp"

namespace bedsim::wire {
namespace {

// sizeof(sockaddr_un::sun_path) on Linux is 108 bytes, one of them the terminating NUL.
constexpr std::size_t kIpcPathLimit = 107;

std::string octal_mode(mode_t mode) {
  char text[8];
  std::snprintf(text, sizeof text, "%04o", static_cast<unsigned>(mode & 07777));
  return text;
}

}  // namespace

std::string ipc_endpoint(const std::string& private_dir, const std::string& name) {
  if (private_dir.empty() || name.empty() || name.find('/') != std::string::npos) {
    throw WireError(ErrorKind::Io,
                    "ipc endpoint needs a directory and a plain file name, got "
                    "directory '" +
                        private_dir + "' and name '" + name +
                        "': pass e.g. (\"/tmp/bedsim-run-1\", \"hub\")");
  }
  if (::mkdir(private_dir.c_str(), 0700) != 0 && errno != EEXIST) {
    throw WireError(ErrorKind::Io, "cannot create the ipc directory " + private_dir + ": " +
                                       std::strerror(errno) +
                                       ": check that its parent exists and is writable");
  }
  struct stat info {};
  // lstat: a symbolic link would hand the socket to whoever controls the link's target.
  if (::lstat(private_dir.c_str(), &info) != 0) {
    throw WireError(ErrorKind::Io, "cannot inspect the ipc directory " + private_dir + ": " +
                                       std::strerror(errno));
  }
  if (!S_ISDIR(info.st_mode)) {
    throw WireError(ErrorKind::Io, "the ipc directory " + private_dir +
                                       " is not a directory (a file or a symbolic link): "
                                       "give a private directory of your own");
  }
  if (info.st_uid != ::geteuid()) {
    throw WireError(ErrorKind::Io, "the ipc directory " + private_dir + " belongs to user " +
                                       std::to_string(info.st_uid) + ", not to this user (" +
                                       std::to_string(::geteuid()) +
                                       "): give a private directory of your own");
  }
  if ((info.st_mode & 077) != 0) {
    throw WireError(ErrorKind::Io,
                    "the ipc directory " + private_dir + " has mode " + octal_mode(info.st_mode) +
                        ", so other users may reach the socket in it; expected mode 0700: "
                        "run chmod 700 on it or give a new path for bedsim to create");
  }
  const std::string path = private_dir + "/" + name + ".sock";
  if (path.size() > kIpcPathLimit) {
    throw WireError(ErrorKind::Io, "the ipc socket path " + path + " is " +
                                       std::to_string(path.size()) + " bytes, the limit is " +
                                       std::to_string(kIpcPathLimit) +
                                       " (sockaddr_un.sun_path): use a shorter directory, "
                                       "e.g. under /tmp or $XDG_RUNTIME_DIR");
  }
  return "ipc://" + path;
}

std::string tcp_endpoint(const std::string& address, int port) {
  if (address.empty() || port < 0 || port > 65535) {
    throw WireError(ErrorKind::Io, "tcp endpoint needs an address and a port in 0..65535, got '" +
                                       address + "' and " + std::to_string(port) +
                                       ": use 127.0.0.1 and 0 for any free port");
  }
  // ZeroMQ binds "*" to a free port, which the hub reads back through ZMQ_LAST_ENDPOINT.
  return "tcp://" + address + ":" + (port == 0 ? std::string("*") : std::to_string(port));
}

}  // namespace bedsim::wire
