// CURVE keys and key files, the loopback test of an endpoint, and the hub's ZAP handler
// (channel.hpp; ZeroMQ RFC 27, ZAP 1.0; RFC 26, CurveZMQ).
#include "curve.hpp"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/stat.h>

#include <zmq.h>

#include "bedsim/wire/channel.hpp"
#include "zmq_socket.hpp"

namespace bedsim::wire {

namespace {

constexpr std::size_t kZ85KeyLength = 40;

bool valid_z85_key(const std::string& key) {
  if (key.size() != kZ85KeyLength) return false;
  std::uint8_t binary[32];
  return zmq_z85_decode(binary, key.c_str()) != nullptr;
}

[[noreturn]] void key_file_error(const std::string& path, const std::string& what) {
  throw WireError(ErrorKind::Io, "CURVE key file " + path + ": " + what +
                                     " (make a set with `bedsim keys --curve DIR`)");
}

}  // namespace

CurveKeyPair curve_keypair() {
  char public_key[kZ85KeyLength + 1];
  char secret_key[kZ85KeyLength + 1];
  if (zmq_curve_keypair(public_key, secret_key) != 0) {
    detail::throw_zmq(ErrorKind::Io, "cannot make a CURVE key pair (libzmq without CURVE?)");
  }
  return {public_key, secret_key};
}

void write_curve_key_file(const std::string& path, const CurveKeyPair& keys, bool public_only) {
  const mode_t mode = public_only ? 0644 : 0600;
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) key_file_error(path, std::string("cannot create it: ") + std::strerror(errno));
    // Restrict before the secret is written.
    if (::chmod(tmp.c_str(), mode) != 0) key_file_error(path, "cannot set its mode");
    out << "# bedsim CURVE key (bedsim keys --curve)"
        << (public_only ? "" : "; the secret key must stay private") << "\n"
        << "public = " << keys.public_key << "\n";
    if (!public_only) out << "secret = " << keys.secret_key << "\n";
    out.flush();
    if (!out) key_file_error(path, "cannot write it");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    key_file_error(path, "cannot rename it into place");
}

CurveKeyPair read_curve_key_file(const std::string& path, bool need_secret) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    key_file_error(path, std::string("cannot read it: ") + std::strerror(errno));
  std::ifstream in(path);
  if (!in) key_file_error(path, "cannot open it");
  CurveKeyPair keys;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string name, eq, value;
    words >> name >> eq >> value;
    if (eq != "=" || (name != "public" && name != "secret")) {
      key_file_error(path,
                     "expected lines 'public = KEY' and 'secret = KEY', found '" + line + "'");
    }
    if (!valid_z85_key(value)) {
      key_file_error(path, "the " + name + " key is not 40 characters of Z85 text");
    }
    (name == "public" ? keys.public_key : keys.secret_key) = value;
  }
  if (keys.public_key.empty()) key_file_error(path, "no 'public = KEY' line");
  if (need_secret) {
    if (keys.secret_key.empty()) key_file_error(path, "no 'secret = KEY' line (a .pub file?)");
    if ((st.st_mode & 077) != 0) {
      char mode[8];
      std::snprintf(mode, sizeof mode, "%03o", static_cast<unsigned>(st.st_mode & 0777));
      key_file_error(path, std::string("holds a secret key but has mode ") + mode +
                               ": others may read it; run chmod 600 on it");
    }
  }
  return keys;
}

CurveSettings curve_from_environment() {
  const char* key = std::getenv("BEDSIM_CURVE_KEY");
  const char* server = std::getenv("BEDSIM_CURVE_SERVER");
  const bool has_key = key != nullptr && *key != '\0';
  const bool has_server = server != nullptr && *server != '\0';
  if (!has_key && !has_server) return {};
  if (has_key != has_server) {
    throw WireError(ErrorKind::Io,
                    std::string("CURVE needs both BEDSIM_CURVE_KEY (this peer's key file) and "
                                "BEDSIM_CURVE_SERVER (the hub's public key file); only ") +
                        (has_key ? "BEDSIM_CURVE_KEY" : "BEDSIM_CURVE_SERVER") + " is set");
  }
  const CurveKeyPair own = read_curve_key_file(key, true);
  CurveSettings s;
  s.public_key = own.public_key;
  s.secret_key = own.secret_key;
  s.server_key = read_curve_key_file(server, false).public_key;
  return s;
}

bool reaches_beyond_loopback(const std::string& endpoint) {
  if (endpoint.rfind("tcp://", 0) != 0) return false;
  std::string host = endpoint.substr(6);
  // tcp://HOST:PORT, tcp://[V6]:PORT, or an interface name; a source address before ';'.
  if (const std::size_t semi = host.find(';'); semi != std::string::npos)
    host = host.substr(semi + 1);
  if (!host.empty() && host[0] == '[') {
    host = host.substr(
        1, host.find(']') == std::string::npos ? std::string::npos : host.find(']') - 1);
  } else if (const std::size_t colon = host.rfind(':'); colon != std::string::npos) {
    host = host.substr(0, colon);
  }
  if (host == "localhost" || host == "::1" || host == "lo") return false;
  return host.rfind("127.", 0) != 0;
}

namespace detail {

ZapHandler::ZapHandler(const Context& context, std::vector<std::string> authorized)
    : authorized_(std::move(authorized)), socket_(zmq_socket(context.get(), ZMQ_REP)) {
  if (socket_ == nullptr) throw_zmq(ErrorKind::Io, "cannot create the CURVE authentication socket");
  const int linger = 0;
  // The one address libzmq asks (ZAP 1.0), in this hub's own context.
  if (zmq_setsockopt(socket_, ZMQ_LINGER, &linger, sizeof linger) != 0 ||
      zmq_bind(socket_, "inproc://zeromq.zap.01") != 0) {
    const std::string why = zmq_strerror(zmq_errno());
    zmq_close(socket_);
    throw WireError(ErrorKind::Io, "cannot start the CURVE authentication handler: " + why);
  }
  thread_ = std::thread([this] {
    serve();
    zmq_close(socket_);
  });
}

ZapHandler::~ZapHandler() {
  if (thread_.joinable()) thread_.join();
}

std::vector<std::string> ZapHandler::refused() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return refused_;
}

void ZapHandler::serve() {
  std::vector<std::string> frames;
  Message part;
  while (true) {
    frames.clear();
    for (bool more = true; more;) {
      if (zmq_msg_recv(part.get(), socket_, 0) < 0) {
        if (zmq_errno() == EINTR) continue;
        return;  // ETERM: the hub is closing
      }
      frames.emplace_back(part.data(), part.size());
      more = part.more();
    }
    // version, request id, domain, address, routing id, mechanism, credentials...
    const bool well_formed = frames.size() >= 6 && frames[0] == "1.0";
    std::string key;
    if (well_formed && frames[5] == "CURVE" && frames.size() >= 7 && frames[6].size() == 32) {
      char text[kZ85KeyLength + 1];
      if (zmq_z85_encode(text, reinterpret_cast<const std::uint8_t*>(frames[6].data()), 32) !=
          nullptr) {
        key = text;
      }
    }
    bool allowed = false;
    for (const std::string& a : authorized_) allowed = allowed || (!key.empty() && a == key);
    if (!allowed) {
      std::lock_guard<std::mutex> lock(mutex_);
      refused_.push_back("from " + (frames.size() > 3 ? frames[3] : std::string("?")) +
                         (key.empty() ? " without a CURVE key (mechanism " +
                                            (frames.size() > 5 ? frames[5] : std::string("?")) + ")"
                                      : " with the unknown public key " + key));
    }
    const std::string reply[] = {"1.0",
                                 frames.size() > 1 ? frames[1] : std::string(),
                                 allowed ? "200" : "400",
                                 allowed ? "OK" : "key not authorized",
                                 allowed ? key : std::string(),
                                 std::string()};
    for (std::size_t i = 0; i < 6; ++i) {
      if (zmq_send(socket_, reply[i].data(), reply[i].size(), i + 1 < 6 ? ZMQ_SNDMORE : 0) < 0) {
        return;
      }
    }
  }
}

void make_curve_server(Socket& socket, const CurveSettings& curve) {
  socket.set(ZMQ_CURVE_SERVER, 1, "ZMQ_CURVE_SERVER");
  set_key(socket, ZMQ_CURVE_SECRETKEY, curve.secret_key, "ZMQ_CURVE_SECRETKEY");
  socket.set(ZMQ_ZAP_DOMAIN, std::string("bedsim"), "ZMQ_ZAP_DOMAIN");
}

void make_curve_client(Socket& socket, const CurveSettings& curve) {
  set_key(socket, ZMQ_CURVE_SERVERKEY, curve.server_key, "ZMQ_CURVE_SERVERKEY");
  set_key(socket, ZMQ_CURVE_PUBLICKEY, curve.public_key, "ZMQ_CURVE_PUBLICKEY");
  set_key(socket, ZMQ_CURVE_SECRETKEY, curve.secret_key, "ZMQ_CURVE_SECRETKEY");
}

void set_key(Socket& socket, int option, const std::string& z85, const char* name) {
  if (!valid_z85_key(z85)) {
    throw WireError(ErrorKind::Io, std::string(name) + ": not a 40-character Z85 CURVE key");
  }
  // Z85 text is passed with its terminating NUL (41 bytes; zmq_setsockopt(3)).
  if (zmq_setsockopt(socket.get(), option, z85.c_str(), z85.size() + 1) != 0) {
    throw_zmq(ErrorKind::Io, std::string("cannot set ") + name);
  }
}

}  // namespace detail
}  // namespace bedsim::wire
