// Thin RAII over the ZeroMQ C API (see zmq_socket.hpp).
#include "zmq_socket.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string>

namespace bedsim::wire::detail {

void throw_zmq(ErrorKind kind, const std::string& what) {
  throw WireError(kind, what + ": " + zmq_strerror(zmq_errno()));
}

Context::Context() : context_(zmq_ctx_new()) {
  if (context_ == nullptr) throw_zmq(ErrorKind::Io, "cannot create a ZeroMQ context");
}

Context::~Context() {
  // Blocks at most for the sockets' finite linger, then every pending message is freed.
  while (zmq_ctx_term(context_) != 0 && zmq_errno() == EINTR) {
  }
}

Socket::Socket(const Context& context, int type) : socket_(zmq_socket(context.get(), type)) {
  if (socket_ == nullptr) throw_zmq(ErrorKind::Io, "cannot create a ZeroMQ socket");
}

Socket::~Socket() {
  zmq_close(socket_);
}

void Socket::set(int option, int value, const char* name) {
  if (zmq_setsockopt(socket_, option, &value, sizeof value) != 0) {
    throw_zmq(ErrorKind::Io, std::string("cannot set ") + name + " to " + std::to_string(value));
  }
}

void Socket::set(int option, const std::string& value, const char* name) {
  if (zmq_setsockopt(socket_, option, value.data(), value.size()) != 0) {
    throw_zmq(ErrorKind::Io, std::string("cannot set ") + name + " to '" + value + "'");
  }
}

std::string Socket::last_endpoint() const {
  char text[512];
  std::size_t size = sizeof text;
  if (zmq_getsockopt(socket_, ZMQ_LAST_ENDPOINT, text, &size) != 0) {
    throw_zmq(ErrorKind::Io, "cannot read ZMQ_LAST_ENDPOINT");
  }
  return std::string(text, size > 0 ? size - 1 : 0);  // size counts the terminating NUL
}

void configure(Socket& socket, const ChannelOptions& options) {
  if (options.heartbeat_interval_ms <= 0 || options.heartbeat_timeout_ms <= 0 ||
      options.linger_ms < 0 || options.poll_slice_ms <= 0) {
    throw WireError(ErrorKind::Io,
                    "channel options need positive heartbeat interval (" +
                        std::to_string(options.heartbeat_interval_ms) + " ms), time-out (" +
                        std::to_string(options.heartbeat_timeout_ms) + " ms) and poll slice (" +
                        std::to_string(options.poll_slice_ms) + " ms) and a finite linger (" +
                        std::to_string(options.linger_ms) +
                        " ms): keep the defaults of ChannelOptions unless a test needs short "
                        "heartbeats");
  }
  socket.set(ZMQ_LINGER, options.linger_ms, "ZMQ_LINGER");
  socket.set(ZMQ_HEARTBEAT_IVL, options.heartbeat_interval_ms, "ZMQ_HEARTBEAT_IVL");
  socket.set(ZMQ_HEARTBEAT_TIMEOUT, options.heartbeat_timeout_ms, "ZMQ_HEARTBEAT_TIMEOUT");
  // TTL asks the other end to drop the connection after this long without traffic from us,
  // so a stopped process is noticed by both ends, each by its own clock.
  socket.set(ZMQ_HEARTBEAT_TTL, options.heartbeat_timeout_ms, "ZMQ_HEARTBEAT_TTL");
}

Monitor::Monitor(const Context& context, Socket& monitored, int events)
    : monitored_(monitored.get()), reader_(context, ZMQ_PAIR) {
  static constexpr const char* kAddress = "inproc://bedsim-wire-monitor";
  if (zmq_socket_monitor(monitored_, kAddress, events) != 0) {
    throw_zmq(ErrorKind::Io, "cannot start the socket monitor");
  }
  // Connect before the monitored socket binds or connects: events sent while no reader is
  // attached are dropped.
  reader_.set(ZMQ_LINGER, 0, "ZMQ_LINGER");
  if (zmq_connect(reader_.get(), kAddress) != 0) {
    throw_zmq(ErrorKind::Io, "cannot connect to the socket monitor");
  }
}

Monitor::~Monitor() {
  zmq_socket_monitor(monitored_, nullptr, 0);
}

bool Monitor::next(Event& event) {
  // An event is two frames: 6 bytes (uint16 event, uint32 value, native byte order), then
  // the endpoint (zmq_socket_monitor(3), libzmq 4.3).
  if (zmq_msg_recv(frame_.get(), reader_.get(), ZMQ_DONTWAIT) < 0) return false;
  bool valid = frame_.size() == 6 && frame_.more();
  if (valid) {
    std::uint16_t kind = 0;
    std::uint32_t value = 0;
    std::memcpy(&kind, frame_.data(), sizeof kind);
    std::memcpy(&value, frame_.data() + sizeof kind, sizeof value);
    event.event = kind;
    event.value = static_cast<int>(value);
  }
  while (frame_.more()) {
    if (zmq_msg_recv(frame_.get(), reader_.get(), ZMQ_DONTWAIT) < 0) break;
  }
  return valid;
}

namespace {
void poll(zmq_pollitem_t* items, int count, std::chrono::milliseconds wait) {
  if (zmq_poll(items, count, static_cast<long>(wait.count())) < 0 && zmq_errno() != EINTR) {
    throw_zmq(ErrorKind::Io, "zmq_poll failed");
  }
}
}  // namespace

void wait_readable(void* socket, void* monitor, std::chrono::milliseconds wait) {
  zmq_pollitem_t items[2] = {{socket, 0, ZMQ_POLLIN, 0}, {monitor, 0, ZMQ_POLLIN, 0}};
  poll(items, 2, wait);
}

void wait_writable(void* socket, std::chrono::milliseconds wait) {
  zmq_pollitem_t items[1] = {{socket, 0, ZMQ_POLLOUT, 0}};
  poll(items, 1, wait);
}

// A persistent buffer and how many of its frames ZeroMQ still holds.
struct Slot {
  std::unique_ptr<char[]> data;
  std::size_t capacity = 0;
  std::atomic<std::size_t> frames_in_flight{0};
};

namespace {
// zmq_free_fn: called by whichever thread drops ZeroMQ's last reference to a frame, usually
// the I/O thread once the frame is on the socket.
void release_frame(void* /*data*/, void* hint) {
  static_cast<Slot*>(hint)->frames_in_flight.fetch_sub(1, std::memory_order_release);
}
}  // namespace

Outgoing::~Outgoing() {
  if (slot_ != nullptr && handed_out_ < frames_) {
    slot_->frames_in_flight.fetch_sub(frames_ - handed_out_, std::memory_order_release);
  }
}

void Outgoing::frame(std::size_t index, Message& frame) {
  if (slot_ == nullptr) {
    zmq_msg_move(frame.get(), owned_.get());  // closes the frame's old content
    ++handed_out_;
    return;
  }
  zmq_msg_close(frame.get());
  const std::size_t offset = index * kFrameBytes;
  const std::size_t length = std::min(kFrameBytes, size_ - offset);
  // Counted as handed out before the call: on failure ZeroMQ does not call the free function,
  // so release the frame here.
  ++handed_out_;
  if (zmq_msg_init_data(frame.get(), const_cast<char*>(data_) + offset, length, &release_frame,
                        slot_) != 0) {
    release_frame(nullptr, slot_);
    zmq_msg_init(frame.get());
    throw_zmq(ErrorKind::Io, "cannot wrap a frame of " + std::to_string(length) + " bytes");
  }
}

SendBuffers::SendBuffers() : slots_(std::make_unique<Slot[]>(kSlots)) {}

Slot* SendBuffers::acquire(std::size_t size) {
  Slot* free_slot = nullptr;
  for (std::size_t i = 0; i < kSlots; ++i) {
    Slot& slot = slots_[i];
    if (slot.frames_in_flight.load(std::memory_order_acquire) != 0) continue;
    if (slot.capacity >= size) return &slot;
    if (free_slot == nullptr) free_slot = &slot;
  }
  if (free_slot != nullptr) {
    // Room for a few more diagnostics next step without another reallocation.
    const std::size_t capacity = size + size / 8 + 64;
    free_slot->data.reset(new char[capacity]);
    free_slot->capacity = capacity;
  }
  return free_slot;
}

char* SendBuffers::slot_data(Slot& slot) {
  return slot.data.get();
}

void SendBuffers::mark_in_flight(Slot& slot, std::size_t frames) {
  slot.frames_in_flight.store(frames, std::memory_order_relaxed);
}

SendBuffers::~SendBuffers() = default;

Bytes receive_rest(void* socket, Message& first, Message& scratch, std::string& joined) {
  if (!first.more()) return {first.data(), first.size()};
  joined.assign(first.data(), first.size());
  do {
    if (zmq_msg_recv(scratch.get(), socket, ZMQ_DONTWAIT) < 0) {
      throw_zmq(ErrorKind::Io, "a multipart message arrived incomplete");
    }
    joined.append(scratch.data(), scratch.size());
  } while (scratch.more());
  return {joined.data(), joined.size()};
}

std::chrono::milliseconds remaining(std::chrono::steady_clock::time_point deadline) {
  // Rounded up, so a wait never ends just before its deadline and spins through the rest.
  const auto left =
      std::chrono::ceil<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
  return left.count() > 0 ? left : std::chrono::milliseconds(0);
}

}  // namespace bedsim::wire::detail
