// Internal to bedsim_wire: thin RAII over the ZeroMQ C API, the socket options both ends use,
// the socket monitor and the persistent send buffers. Hub (hub.cpp) and Peer (peer.cpp) are
// built from these.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <memory>
#include <string>

#include <zmq.h>

#include "bedsim/wire/channel.hpp"

namespace bedsim::wire::detail {

/// Throws WireError(kind) with `what`, then ZeroMQ's text for the current errno.
[[noreturn]] void throw_zmq(ErrorKind kind, const std::string& what);

class Context {
 public:
  Context();
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  void* get() const { return context_; }

 private:
  void* context_;
};

class Socket {
 public:
  Socket(const Context& context, int type);
  ~Socket();
  Socket(const Socket&) = delete;
  Socket& operator=(const Socket&) = delete;
  void* get() const { return socket_; }
  void set(int option, int value, const char* name);
  void set(int option, const std::string& value, const char* name);
  /// ZMQ_LAST_ENDPOINT: the endpoint actually bound (a tcp port 0 resolved).
  std::string last_endpoint() const;

 private:
  void* socket_;
};

struct Slot;

/// One zmq_msg_t, closed on destruction; receives reuse it.
class Message {
 public:
  Message() { zmq_msg_init(&message_); }
  ~Message() { zmq_msg_close(&message_); }
  Message(const Message&) = delete;
  Message& operator=(const Message&) = delete;
  zmq_msg_t* get() { return &message_; }
  const char* data() { return static_cast<const char*>(zmq_msg_data(&message_)); }
  std::size_t size() { return zmq_msg_size(&message_); }
  bool more() { return zmq_msg_more(&message_) != 0; }
  /// File descriptor of the connection the message came in on (ZMQ_SRCFD), -1 if unknown.
  int source_fd() { return zmq_msg_get(&message_, ZMQ_SRCFD); }

 private:
  zmq_msg_t message_;
};

/// Linger, heartbeats (interval, time-out, and TTL = time-out) on a socket of either end.
void configure(Socket& socket, const ChannelOptions& options);

/// A socket monitor (zmq_socket_monitor) read through an inproc PAIR socket. Each Hub or Peer
/// has its own context, so a fixed inproc name per context is unique.
class Monitor {
 public:
  Monitor(const Context& context, Socket& monitored, int events);
  ~Monitor();
  Monitor(const Monitor&) = delete;
  Monitor& operator=(const Monitor&) = delete;

  struct Event {
    int event = 0;  ///< ZMQ_EVENT_*
    int value = 0;  ///< the file descriptor for ACCEPTED / CONNECTED / DISCONNECTED
  };
  /// Reads the next pending event without waiting; false if none is pending.
  bool next(Event& event);
  void* socket() const { return reader_.get(); }

 private:
  void* monitored_;
  Socket reader_;
  Message frame_;
};

/// Waits until `socket` has a message or `monitor` an event, for at most `wait`.
void wait_readable(void* socket, void* monitor, std::chrono::milliseconds wait);
/// Waits until `socket` can take a message, for at most `wait`.
void wait_writable(void* socket, std::chrono::milliseconds wait);

/// A message travels as one or more frames of at most kFrameBytes: ZeroMQ allocates every
/// incoming frame with malloc, and a frame above glibc's largest mmap threshold (32 MiB) would
/// be a fresh mmap() whose pages are faulted in again on every step (DESIGN.md; measured in
/// docs/performance.md). The frames' concatenation is the serialized envelope.
inline constexpr std::size_t kFrameBytes = std::size_t{8} << 20;

/// One outgoing message: a persistent buffer (or, when every buffer is in flight, one
/// ZeroMQ-owned frame) handed to ZeroMQ frame by frame without a copy. Frames never handed
/// out are released on destruction, so a failed send frees its buffer.
class Outgoing {
 public:
  Outgoing() = default;
  ~Outgoing();
  Outgoing(const Outgoing&) = delete;
  Outgoing& operator=(const Outgoing&) = delete;

  std::size_t frames() const { return frames_; }
  /// Initialises `frame` with frame `index` (0, 1, ... in order, each once); ZMQ_SNDMORE
  /// is needed while index + 1 < frames().
  void frame(std::size_t index, Message& frame);

 private:
  friend class SendBuffers;
  Slot* slot_ = nullptr;
  const char* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t frames_ = 0;
  std::size_t handed_out_ = 0;
  Message owned_;  // the single frame when no persistent buffer was free
};

/// Persistent send buffers: a message is serialized into one and handed to ZeroMQ without a
/// copy (zmq_msg_init_data); ZeroMQ's I/O thread hands each frame back when its bytes are on
/// the socket. In a lockstep exchange one or two are in use, so a step allocates nothing.
/// Must outlive the context whose sockets send them (declare it first).
class SendBuffers {
 public:
  SendBuffers();
  ~SendBuffers();
  SendBuffers(const SendBuffers&) = delete;
  SendBuffers& operator=(const SendBuffers&) = delete;

  /// Prepares `out` with `size` bytes written by `fill(char*)`.
  template <typename Fill>
  void build(Outgoing& out, std::size_t size, Fill&& fill) {
    out.size_ = size;
    Slot* slot = size > 0 ? acquire(size) : nullptr;
    if (slot == nullptr) {
      zmq_msg_close(out.owned_.get());
      if (zmq_msg_init_size(out.owned_.get(), size) != 0) {
        throw_zmq(ErrorKind::Io, "cannot allocate a message of " + std::to_string(size) + " bytes");
      }
      if (size > 0) fill(static_cast<char*>(zmq_msg_data(out.owned_.get())));
      out.frames_ = 1;
      return;
    }
    fill(slot_data(*slot));
    out.frames_ = (size + kFrameBytes - 1) / kFrameBytes;
    out.data_ = slot_data(*slot);
    out.slot_ = slot;
    mark_in_flight(*slot, out.frames_);
  }

 private:
  static constexpr std::size_t kSlots = 4;
  Slot* acquire(std::size_t size);  // a buffer with no frame in flight, grown to `size`
  static char* slot_data(Slot& slot);
  static void mark_in_flight(Slot& slot, std::size_t frames);

  std::unique_ptr<Slot[]> slots_;
};

/// Sends frames `first`, `first` + 1, ... of `body` through `frame`. Called once the message's
/// first frame was accepted: ZeroMQ then always takes the rest (a multipart message is
/// atomic), so a failure here is an I/O error, described by `what()` (built only then).
template <typename What>
void send_frames(void* socket, Outgoing& body, std::size_t first, Message& frame, What&& what) {
  for (std::size_t i = first; i < body.frames(); ++i) {
    body.frame(i, frame);
    const int more = i + 1 < body.frames() ? ZMQ_SNDMORE : 0;
    if (zmq_msg_send(frame.get(), socket, more | ZMQ_DONTWAIT) < 0)
      throw_zmq(ErrorKind::Io, what());
  }
}

/// Receives the frames that follow `first` (already received) of one message. Returns the
/// message's bytes: `first`'s own when it is the only frame (no copy), else all frames joined
/// into `joined`, whose capacity is reused. A multipart message arrives whole, so this never
/// waits.
struct Bytes {
  const char* data;
  std::size_t size;
};
Bytes receive_rest(void* socket, Message& first, Message& scratch, std::string& joined);

/// Milliseconds left until `deadline`, at least 0.
std::chrono::milliseconds remaining(std::chrono::steady_clock::time_point deadline);

}  // namespace bedsim::wire::detail
