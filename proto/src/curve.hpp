// Internal to bedsim_wire: the CURVE socket options of either end and the hub's ZAP handler,
// which lets in only the authorized public keys (curve.cpp).
#pragma once

#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bedsim/wire/channel.hpp"
#include "zmq_socket.hpp"

namespace bedsim::wire::detail {

/// Answers libzmq's authentication requests (ZAP 1.0 at inproc://zeromq.zap.01 of `context`)
/// on a thread of its own: 200 for a CURVE client whose public key is authorized, 400 for any
/// other key or mechanism, remembering each refusal. Create it before the socket it guards
/// binds; terminate the context before destroying it: the termination ends the thread, which
/// closes its socket (zmq_ctx_term waits for that), and the destructor joins it.
class ZapHandler {
 public:
  ZapHandler(const Context& context, std::vector<std::string> authorized);
  ~ZapHandler();
  ZapHandler(const ZapHandler&) = delete;
  ZapHandler& operator=(const ZapHandler&) = delete;
  std::vector<std::string> refused() const;

 private:
  void serve();
  std::vector<std::string> authorized_;
  void* socket_;  // closed by the thread when it ends
  mutable std::mutex mutex_;
  std::vector<std::string> refused_;
  std::thread thread_;
};

/// A Z85 key option, with the terminating NUL ZeroMQ expects; throws Io for a malformed key.
void set_key(Socket& socket, int option, const std::string& z85, const char* name);
/// The hub's socket as CURVE server (ZAP domain "bedsim").
void make_curve_server(Socket& socket, const CurveSettings& curve);
/// A peer's socket as CURVE client of the server key in `curve`.
void make_curve_client(Socket& socket, const CurveSettings& curve);

}  // namespace bedsim::wire::detail
