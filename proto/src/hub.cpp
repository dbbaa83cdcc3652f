// The orchestrator's end of the wire: one ROUTER socket that every peer's DEALER connects to
// (channel.hpp, docs/transport.md).
#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <deque>
#include <string>
#include <sys/stat.h>

#include <zmq.h>

#include "bedsim/wire/channel.hpp"
#include "codec.hpp"
#include "curve.hpp"
#include "shared_memory.hpp"
#include "zmq_socket.hpp"

namespace bedsim::wire {
namespace {

bool is_peer_role(pb::Role role) {
  return role == pb::ROLE_DEM || role == pb::ROLE_FLUID;
}

// A routing id as text, or in hex when it is not printable (ZeroMQ's generated ids).
std::string printable(const char* data, std::size_t size) {
  const bool text = std::all_of(data, data + size, [](char c) { return c >= 0x20 && c < 0x7f; });
  if (text) return "'" + std::string(data, size) + "'";
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex = "0x";
  for (std::size_t i = 0; i < size; ++i) {
    const auto byte = static_cast<unsigned char>(data[i]);
    hex += kHex[byte >> 4];
    hex += kHex[byte & 0xf];
  }
  return hex;
}

// A second bind to an ipc path takes it over from a hub that is still running there.
void refuse_taken_ipc_path(const std::string& endpoint) {
  static const std::string kScheme = "ipc://";
  if (endpoint.compare(0, kScheme.size(), kScheme) != 0) return;
  const std::string path = endpoint.substr(kScheme.size());
  struct stat info {};
  if (path != "*" && ::lstat(path.c_str(), &info) == 0) {
    throw WireError(ErrorKind::Io, "the ipc path " + path +
                                       " exists: another hub may be bound there, and a "
                                       "second bind would silently take it over; use a fresh "
                                       "private directory per run (ipc_endpoint), or remove "
                                       "the file if no bedsim process uses it");
  }
}

}  // namespace

struct Hub::Impl {
  Impl(const std::string& requested, const ChannelOptions& channel_options)
      : options(channel_options),
        router(context, ZMQ_ROUTER),
        monitor(context, router, ZMQ_EVENT_ACCEPTED | ZMQ_EVENT_DISCONNECTED) {
    detail::configure(router, options);
    if (reaches_beyond_loopback(requested) && !options.curve.enabled()) {
      throw WireError(
          ErrorKind::Io,
          "the hub would listen on " + requested +
              ", beyond this machine, without authentication: anyone who reaches "
              "the port could join the run; give CURVE keys (bedsim keys --curve "
              "DIR, then --keys DIR) or bind a loopback address (tcp://127.0.0.1:PORT)");
    }
    if (options.curve.enabled()) {
      zap = std::make_unique<detail::ZapHandler>(context, options.curve.authorized);
      detail::make_curve_server(router, options.curve);
    }
    // A send to a peer that is not (or no longer) connected fails with EHOSTUNREACH instead
    // of being dropped silently.
    router.set(ZMQ_ROUTER_MANDATORY, 1, "ZMQ_ROUTER_MANDATORY");
    refuse_taken_ipc_path(requested);
    if (zmq_bind(router.get(), requested.c_str()) != 0) {
      detail::throw_zmq(ErrorKind::Io, "the hub cannot bind " + requested +
                                           " (for tcp use a free port, or 0 for any)");
    }
    endpoint = router.last_endpoint();
  }

  // Members in destruction order reversed: the send buffers outlive the context, whose
  // termination returns every buffer still in flight; the monitor stops before its socket.
  ChannelOptions options;
  detail::SendBuffers buffers;
  detail::ShmSender shm_out;
  detail::ShmReader shm_in;
  TransferCounts counts;
  // Joined after the context's termination has ended its thread (curve.hpp).
  std::unique_ptr<detail::ZapHandler> zap;
  detail::Context context;
  detail::Socket router;
  detail::Monitor monitor;
  detail::Message routing_id;
  detail::Message payload;
  detail::Message extra;
  detail::Message frame_out;
  std::string joined;  // a multi-frame message, joined; its capacity is reused
  std::string endpoint;
  std::uint64_t sequence = 0;

  // Liveness by connection: a peer's messages carry the file descriptor of its connection
  // (ZMQ_SRCFD) and the monitor's DISCONNECTED event carries the same descriptor.
  struct PeerState {
    bool connected = false;
    int fd = -1;
    bool shared = false;  // it sent through shared memory on this connection: answer so
  };
  std::array<PeerState, 4> peers{};  // indexed by pb::Role
  // Connections that closed, by descriptor, until a new connection reuses it: messages read
  // after the close (queued before it) must not make their peer look connected again.
  struct Closed {
    int fd;
    bool reported;  // its peer's loss is queued in `gone` or was reported
  };
  std::deque<Closed> closed;
  std::deque<pb::Role> gone;  // losses that receive() has not reported yet
  static constexpr std::size_t kClosedKept = 64;

  PeerState& state(pb::Role role) { return peers[static_cast<std::size_t>(role)]; }

  Closed* find_closed(int fd) {
    const auto it =
        std::find_if(closed.begin(), closed.end(), [fd](const Closed& c) { return c.fd == fd; });
    return it == closed.end() ? nullptr : &*it;
  }

  void drain_events() {
    detail::Monitor::Event event;
    while (monitor.next(event)) {
      if (event.event == ZMQ_EVENT_ACCEPTED) {
        // The descriptor now belongs to a new connection.
        closed.erase(std::remove_if(closed.begin(), closed.end(),
                                    [&event](const Closed& c) { return c.fd == event.value; }),
                     closed.end());
      } else if (event.event == ZMQ_EVENT_DISCONNECTED) {
        on_disconnect(event.value);
      }
    }
  }

  void on_disconnect(int fd) {
    bool reported = false;
    for (pb::Role role : {pb::ROLE_DEM, pb::ROLE_FLUID}) {
      PeerState& peer = state(role);
      if (peer.connected && peer.fd == fd) {
        peer = PeerState{};
        gone.push_back(role);
        reported = true;
      }
    }
    closed.push_back({fd, reported});
    if (closed.size() > kClosedKept) closed.pop_front();
  }

  void on_message(pb::Role role, int fd) {
    Closed* dead = fd >= 0 ? find_closed(fd) : nullptr;
    if (dead == nullptr) {
      const PeerState& was = state(role);
      state(role) = PeerState{true, fd, was.connected && was.fd == fd && was.shared};
      return;
    }
    // The connection closed before this message was read: deliver the message, and report
    // the loss once (a peer that spoke and died before the hub knew its connection).
    state(role) = PeerState{};
    if (!dead->reported) {
      dead->reported = true;
      gone.push_back(role);
    }
  }

  // Receives the next message, if one is there, and hands its bytes to `consume(Bytes)`:
  // those in the sender's shared memory where they lie, else the frame's (a multi-frame
  // message joined into `joined`). The bookkeeping is done before `consume` runs, so a
  // message that does not parse still counts as its sender's word.
  template <typename Consume>
  bool try_receive(pb::Role& from, Consume&& consume) {
    if (zmq_msg_recv(routing_id.get(), router.get(), ZMQ_DONTWAIT) < 0) {
      if (zmq_errno() == EAGAIN) return false;
      detail::throw_zmq(ErrorKind::Io, "the hub cannot receive on " + endpoint);
    }
    // A multipart message arrives whole, so the payload frame is there.
    if (!routing_id.more() || zmq_msg_recv(payload.get(), router.get(), ZMQ_DONTWAIT) < 0) {
      detail::throw_zmq(ErrorKind::Io, "the hub received a routing id without a payload");
    }
    const int fd = payload.source_fd();
    const std::string id(routing_id.data(), routing_id.size());
    const pb::Role role = role_from_name(id);
    const bool single = !payload.more();
    const detail::Bytes frame = detail::receive_rest(router.get(), payload, extra, joined);
    drain_events();  // so the bookkeeping is as recent as the message
    if (!is_peer_role(role)) {
      throw WireError(ErrorKind::Protocol,
                      "a peer with routing id " + printable(id.data(), id.size()) + " sent " +
                          std::to_string(frame.size) + " bytes to the hub at " + endpoint +
                          ": only 'dem' and 'fluid' connect here; check the peer's "
                          "ZMQ_ROUTING_ID and that nothing else uses this endpoint");
    }
    on_message(role, fd);
    from = role;
    const bool via_shared = detail::read_message(shm_in, frame, single, role_name(role), consume);
    if (via_shared) state(role).shared = true;
    ++(via_shared ? counts.received_shared : counts.received_inline);
    return true;
  }

  template <typename Consume>
  pb::Role receive(std::chrono::milliseconds timeout, Consume&& consume) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    pb::Role from = pb::ROLE_UNSPECIFIED;
    for (;;) {
      drain_events();
      // Messages first: those queued before a disconnect were sent before it (often the
      // dying peer's last word, an Error).
      if (try_receive(from, consume)) return from;
      if (!gone.empty()) {
        const pb::Role role = gone.front();
        gone.pop_front();
        throw WireError(ErrorKind::PeerGone,
                        std::string("the ") + role_name(role) +
                            " peer disconnected from the hub at " + endpoint +
                            ": its process ended, or it stopped answering heartbeats for " +
                            std::to_string(options.heartbeat_timeout_ms) +
                            " ms; check its log and exit status");
      }
      const auto left = detail::remaining(deadline);
      if (left.count() == 0) {
        throw WireError(ErrorKind::Timeout,
                        "no message reached the hub at " + endpoint + " within " +
                            std::to_string(timeout.count()) + " ms (dem " +
                            (state(pb::ROLE_DEM).connected ? "connected" : "not connected") +
                            ", fluid " +
                            (state(pb::ROLE_FLUID).connected ? "connected" : "not connected") +
                            "): a peer is stuck or slow; raise the step deadline if its "
                            "steps are legitimately this long");
      }
      detail::wait_readable(router.get(), monitor.socket(),
                            std::min(left, std::chrono::milliseconds(options.poll_slice_ms)));
    }
  }

  template <typename Fill>
  void send_payload(pb::Role to, std::size_t size, Fill&& fill, bool may_share = true) {
    if (!is_peer_role(to)) {
      throw WireError(ErrorKind::Protocol, std::string("the hub sends to 'dem' or 'fluid', not '") +
                                               role_name(to) + "'");
    }
    const char* id = role_name(to);
    // Every peer speaks first (Hello), and a dropped connection loses messages, so a peer that
    // has not spoken since it (re)connected cannot be sent to. ZeroMQ alone would still take
    // a message for a few microseconds after a disconnect, while the pipe is torn down.
    drain_events();
    if (!state(to).connected) {
      throw WireError(ErrorKind::PeerGone,
                      std::string("the ") + id + " peer is not connected to the hub at " +
                          endpoint +
                          " (it has not said Hello, or its connection closed since): check "
                          "that its process runs and connects to this endpoint");
    }
    detail::Outgoing body;
    const bool via_shared =
        detail::build_outgoing(buffers, state(to).shared && may_share ? &shm_out : nullptr, size,
                               std::forward<Fill>(fill), body);
    const std::size_t id_size = std::strlen(id);
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::milliseconds(options.heartbeat_timeout_ms);
    for (;;) {
      detail::Message head;
      zmq_msg_close(head.get());
      if (zmq_msg_init_size(head.get(), id_size) != 0) {
        detail::throw_zmq(ErrorKind::Io, "cannot allocate a routing id frame");
      }
      std::memcpy(zmq_msg_data(head.get()), id, id_size);
      if (zmq_msg_send(head.get(), router.get(), ZMQ_SNDMORE | ZMQ_DONTWAIT) >= 0) break;
      if (zmq_errno() == EHOSTUNREACH) {
        state(to) = PeerState{};
        throw WireError(ErrorKind::PeerGone,
                        std::string("no ") + id + " peer is connected to the hub at " + endpoint +
                            " (it never sent a message, or its connection closed): check that "
                            "its process runs and connects to this endpoint");
      }
      if (zmq_errno() != EAGAIN) {
        detail::throw_zmq(ErrorKind::Io, std::string("the hub cannot send to the ") + id + " peer");
      }
      const auto left = detail::remaining(deadline);
      if (left.count() == 0) {
        throw WireError(ErrorKind::Timeout,
                        std::string("the ") + id + " peer has not read its queued messages for " +
                            std::to_string(options.heartbeat_timeout_ms) +
                            " ms (high-water mark reached): it is stuck; stop the run");
      }
      detail::wait_writable(router.get(),
                            std::min(left, std::chrono::milliseconds(options.poll_slice_ms)));
    }
    detail::send_frames(router.get(), body, 0, frame_out,
                        [id] { return std::string("the hub cannot send to the ") + id + " peer"; });
    ++(via_shared ? counts.sent_shared : counts.sent_inline);
  }
};

// The allocator settings come before the context, whose I/O thread takes an arena at its
// first allocation.
Hub::Hub(const std::string& endpoint, ChannelOptions options)
    : impl_((keep_large_message_memory(), std::make_unique<Impl>(endpoint, options))) {}

Hub::~Hub() = default;

const std::string& Hub::endpoint() const {
  return impl_->endpoint;
}

std::vector<std::string> Hub::refused() const {
  return impl_->zap ? impl_->zap->refused() : std::vector<std::string>{};
}

Frame Hub::receive(std::chrono::milliseconds timeout) {
  Frame frame;
  receive(frame, timeout);
  return frame;
}

void Hub::receive(Frame& frame, std::chrono::milliseconds timeout) {
  std::string& joined = impl_->joined;
  frame.from = impl_->receive(timeout, [&frame, &joined](detail::Bytes bytes) {
    if (bytes.data == joined.data()) {
      frame.bytes.swap(joined);  // a multi-frame message, already joined: no second copy
    } else {
      frame.bytes.assign(bytes.data, bytes.size);
    }
  });
}

pb::Role Hub::receive(pb::Envelope& envelope, std::chrono::milliseconds timeout) {
  return impl_->receive(timeout, [&envelope](detail::Bytes bytes) {
    detail::parse_envelope(bytes.data, bytes.size, envelope);
  });
}

void Hub::send_bytes(pb::Role to, const std::string& bytes) {
  impl_->send_payload(to, bytes.size(), [&bytes](char* out) { bytes.copy(out, bytes.size()); });
}

void Hub::send(pb::Role to, pb::Envelope& envelope) {
  const std::uint64_t sequence = impl_->sequence + 1;
  detail::stamp(envelope, pb::ROLE_ORCHESTRATOR, to, sequence);
  const std::size_t size = detail::encoded_size(envelope);
  impl_->send_payload(
      to, size, [&envelope, size](char* out) { detail::encode(envelope, out, size); },
      detail::may_share(envelope));
  impl_->sequence = sequence;
}

TransferCounts Hub::counts() const {
  return impl_->counts;
}

bool Hub::connected(pb::Role role) const {
  if (!is_peer_role(role)) return false;
  impl_->drain_events();
  return impl_->state(role).connected;
}

}  // namespace bedsim::wire
