// A DEM server's or fluid backend's end of the wire: one DEALER socket connected to the
// hub's ROUTER, with routing id role_name(role) (channel.hpp, docs/transport.md).
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string>

#include <zmq.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/view.hpp"
#include "codec.hpp"
#include "curve.hpp"
#include "shared_memory.hpp"
#include "zmq_socket.hpp"

namespace bedsim::wire {

struct Peer::Impl {
  Impl(const std::string& hub_endpoint, pb::Role peer_role, const ChannelOptions& opts)
      : options(opts),
        role(peer_role),
        endpoint(hub_endpoint),
        dealer(context, ZMQ_DEALER),
        monitor(context, dealer,
                ZMQ_EVENT_HANDSHAKE_SUCCEEDED | ZMQ_EVENT_DISCONNECTED |
                    ZMQ_EVENT_HANDSHAKE_FAILED_AUTH | ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL) {
    if (role != pb::ROLE_DEM && role != pb::ROLE_FLUID) {
      throw WireError(ErrorKind::Protocol, std::string("a peer is 'dem' or 'fluid', not '") +
                                               role_name(role) +
                                               "': only those two connect to the hub");
    }
    shared = options.shared_memory || shared_memory_from_environment();
    detail::configure(dealer, options);
    dealer.set(ZMQ_ROUTING_ID, std::string(role_name(role)), "ZMQ_ROUTING_ID");
    if (!options.curve.enabled()) options.curve = curve_from_environment();
    if (options.curve.enabled()) detail::make_curve_client(dealer, options.curve);
    if (zmq_connect(dealer.get(), endpoint.c_str()) != 0) {
      detail::throw_zmq(ErrorKind::Io, std::string("the ") + role_name(role) +
                                           " peer cannot connect to " + endpoint);
    }
  }

  // Members in destruction order reversed, as in Hub::Impl.
  ChannelOptions options;
  pb::Role role;
  std::string endpoint;
  detail::SendBuffers buffers;
  detail::ShmSender shm_out;
  detail::ShmReader shm_in;
  bool shared = false;
  bool held = false;  // a view's message in shared memory, released at the next receive
  TransferCounts counts;
  detail::Context context;
  detail::Socket dealer;
  detail::Monitor monitor;
  detail::Message in;
  detail::Message extra;
  detail::Message frame_out;
  std::string joined;  // a multi-frame message, joined; its capacity is reused
  std::uint64_t sequence = 0;
  bool ever_connected = false;
  int refused = 0;              // the handshake-failure event, once the hub refused this peer
  int closed_in_handshake = 0;  // connections the hub closed before the handshake completed
  // Sticky: messages in flight when the connection dropped are lost, so the exchange cannot
  // go on even if ZeroMQ reconnects to a hub at the same endpoint.
  bool gone = false;

  void drain_events() {
    detail::Monitor::Event event;
    while (monitor.next(event)) {
      // Connected once the ZMTP handshake (security included) completed, not at the TCP
      // connect: a hub that closes connections during the handshake refuses this peer (a
      // mechanism mismatch does not always reach the client as HANDSHAKE_FAILED_PROTOCOL).
      if (event.event == ZMQ_EVENT_HANDSHAKE_SUCCEEDED) ever_connected = true;
      if (event.event == ZMQ_EVENT_DISCONNECTED) {
        if (ever_connected) {
          gone = true;
        } else if (++closed_in_handshake >= 2) {
          refused = ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL;
        }
      }
      if (event.event == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH ||
          event.event == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL) {
        refused = event.event;
      }
    }
    if (refused != 0) throw_refused();
  }

  [[noreturn]] void throw_refused() const {
    const bool auth = refused == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH;
    throw WireError(ErrorKind::Refused,
                    std::string("the hub at ") + endpoint + " refused the " + role_name(role) +
                        " peer's " +
                        (auth ? "CURVE key: it is not among the hub's authorized keys (or "
                                "BEDSIM_CURVE_SERVER names another hub's public key)"
                              : "handshake: the hub and this peer disagree on security (one "
                                "uses CURVE, the other not; set BEDSIM_CURVE_KEY and "
                                "BEDSIM_CURVE_SERVER)") +
                        "; this process should exit");
  }

  [[noreturn]] void throw_gone() const {
    throw WireError(ErrorKind::PeerGone,
                    std::string("the ") + role_name(role) +
                        " peer lost its connection to the hub at " + endpoint +
                        ": the orchestrator's process ended, or it stopped answering "
                        "heartbeats for " +
                        std::to_string(options.heartbeat_timeout_ms) +
                        " ms; this process should exit");
  }

  // Receives the next message, if one is there, and hands its bytes to `decode(Bytes)`,
  // which returns the envelope it filled. With `hold`, a message in shared memory stays held
  // until the next receive (a view reads its arrays there).
  template <typename Decode>
  bool try_receive(Decode&& decode, bool hold) {
    if (zmq_msg_recv(in.get(), dealer.get(), ZMQ_DONTWAIT) < 0) {
      if (zmq_errno() == EAGAIN) return false;
      detail::throw_zmq(ErrorKind::Io, std::string("the ") + role_name(role) +
                                           " peer cannot receive from " + endpoint);
    }
    const detail::Bytes frame = detail::receive_rest(dealer.get(), in, extra, joined);
    const pb::Envelope* envelope = nullptr;
    const bool via_shared = detail::read_message(
        shm_in, frame, true, "hub", [&](detail::Bytes bytes) { envelope = &decode(bytes); }, !hold);
    held = via_shared && hold;
    ++(via_shared ? counts.received_shared : counts.received_inline);
    if (envelope->has_error()) {
      const pb::Error& error = envelope->error();
      throw WireError(ErrorKind::Remote, std::string("the ") + role_name(envelope->sender()) +
                                             " side reports " + pb::Error_Code_Name(error.code()) +
                                             ": " + error.message());
    }
    return true;
  }

  template <typename Decode>
  void receive(std::chrono::milliseconds timeout, bool hold, Decode&& decode) {
    if (held) {  // the last view's message: its arrays are no longer read
      held = false;
      shm_in.release("hub");
    }
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      drain_events();
      if (try_receive(decode, hold)) return;
      if (gone) throw_gone();
      const auto left = detail::remaining(deadline);
      if (left.count() == 0) {
        throw WireError(ErrorKind::Timeout,
                        std::string("no message reached the ") + role_name(role) +
                            " peer from the hub at " + endpoint + " within " +
                            std::to_string(timeout.count()) + " ms (" +
                            (ever_connected ? "connected" : "never connected") +
                            "): the other side is stuck or slow; raise the step deadline if "
                            "its steps are legitimately this long");
      }
      detail::wait_readable(dealer.get(), monitor.socket(),
                            std::min(left, std::chrono::milliseconds(options.poll_slice_ms)));
    }
  }

  void send(pb::Envelope& envelope, pb::Role to) {
    drain_events();
    if (gone) throw_gone();
    const std::uint64_t next = sequence + 1;
    detail::stamp(envelope, role, to, next);
    const std::size_t size = detail::encoded_size(envelope);
    const auto encode = [&envelope, size](char* out) { detail::encode(envelope, out, size); };
    detail::Outgoing body;
    const bool via_shared = detail::build_outgoing(
        buffers, shared && detail::may_share(envelope) ? &shm_out : nullptr, size, encode, body);
    body.frame(0, frame_out);
    const int more = body.frames() > 1 ? ZMQ_SNDMORE : 0;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::milliseconds(options.heartbeat_timeout_ms);
    while (zmq_msg_send(frame_out.get(), dealer.get(), more | ZMQ_DONTWAIT) < 0) {
      if (zmq_errno() != EAGAIN) {
        detail::throw_zmq(ErrorKind::Io, std::string("the ") + role_name(role) +
                                             " peer cannot send to " + endpoint);
      }
      drain_events();
      if (gone) throw_gone();
      const auto left = detail::remaining(deadline);
      if (left.count() == 0) {
        throw WireError(ErrorKind::Timeout, std::string("the hub at ") + endpoint +
                                                " has not taken the " + role_name(role) +
                                                " peer's messages for " +
                                                std::to_string(options.heartbeat_timeout_ms) +
                                                " ms (high-water mark reached): it is stuck; exit");
      }
      detail::wait_writable(dealer.get(),
                            std::min(left, std::chrono::milliseconds(options.poll_slice_ms)));
    }
    detail::send_frames(dealer.get(), body, 1, frame_out, [this] {
      return std::string("the ") + role_name(role) + " peer cannot send to " + endpoint;
    });
    sequence = next;
    ++(via_shared ? counts.sent_shared : counts.sent_inline);
  }
};

// The allocator settings come before the context, as in Hub::Hub.
Peer::Peer(const std::string& endpoint, pb::Role role, ChannelOptions options)
    : impl_((keep_large_message_memory(), std::make_unique<Impl>(endpoint, role, options))) {}

Peer::~Peer() = default;

pb::Role Peer::role() const {
  return impl_->role;
}

void Peer::send(pb::Envelope& envelope, pb::Role to) {
  impl_->send(envelope, to);
}

void Peer::receive(pb::Envelope& envelope, std::chrono::milliseconds timeout) {
  impl_->receive(timeout, false, [&envelope](detail::Bytes bytes) -> const pb::Envelope& {
    detail::parse_envelope(bytes.data, bytes.size, envelope);
    return envelope;
  });
}

void Peer::receive(EnvelopeView& view, std::chrono::milliseconds timeout) {
  impl_->receive(timeout, true, [&view](detail::Bytes bytes) -> const pb::Envelope& {
    view.parse(bytes.data, bytes.size);
    return view.envelope();
  });
}

bool Peer::shared_memory() const {
  return impl_->shared;
}

TransferCounts Peer::counts() const {
  return impl_->counts;
}

}  // namespace bedsim::wire
