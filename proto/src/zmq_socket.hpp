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

/// Persistent send buffers: a message is serialized into one and handed to ZeroMQ without a
/// copy (zmq_msg_init_data); ZeroMQ's I/O thread hands it back when the bytes are on the
/// socket. In a lockstep exchange one or two are in use, so a step allocates nothing and no
/// page of a tens-of-MB message is faulted in again (DESIGN.md: glibc's mmap threshold).
/// When every buffer is still in flight the frame falls back to a ZeroMQ-owned allocation.
/// Must outlive the context whose sockets send them (declare it first).
class SendBuffers {
 public:
  /// Initialises `message` with `size` bytes written by `fill(char*)`.
  template <typename Fill>
  void build(Message& message, std::size_t size, Fill&& fill) {
    Slot* slot = size > 0 ? acquire(size) : nullptr;
    if (slot == nullptr) {
      zmq_msg_close(message.get());
      if (zmq_msg_init_size(message.get(), size) != 0) {
        throw_zmq(ErrorKind::Io, "cannot allocate a message of " + std::to_string(size) + " bytes");
      }
      if (size > 0) fill(static_cast<char*>(zmq_msg_data(message.get())));
      return;
    }
    fill(slot->data.get());
    attach(message, *slot, size);
  }

 private:
  struct Slot {
    std::unique_ptr<char[]> data;
    std::size_t capacity = 0;
    std::atomic<bool> in_flight{false};
  };
  static constexpr std::size_t kSlots = 4;

  Slot* acquire(std::size_t size);
  void attach(Message& message, Slot& slot, std::size_t size);
  static void release(void* data, void* hint);

  std::array<Slot, kSlots> slots_;
};

/// Milliseconds left until `deadline`, at least 0.
std::chrono::milliseconds remaining(std::chrono::steady_clock::time_point deadline);

}  // namespace bedsim::wire::detail
