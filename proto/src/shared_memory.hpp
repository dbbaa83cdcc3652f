// Internal to bedsim_wire: messages through shared memory between processes on one host
// (docs/transport.md, "Shared memory").
//
// A sender serializes a message into one of its regions (memfd_create, MAP_SHARED) and sends
// over ZeroMQ only a 64-byte descriptor: its pid, the region's descriptor number and inode,
// the region's length, the message's generation and size. The receiver opens the region
// through /proc/<pid>/fd/<fd> (the same user's process on the same host: the kernel checks
// it), maps it once and parses the bytes where they lie. So a message crosses no socket and
// is copied by nobody: encode writes it, decode reads it.
//
// Each region starts with a header of two counters. The sender stamps `generation` after
// writing a message; the receiver stores the same value into `consumed` once it has read it.
// A sender writes only into a region whose last message was consumed, and takes another
// region (at most kRegions) or sends the message inline when none is free, so it never waits
// and never overwrites unread bytes. The receiver checks the generation before and after
// reading, so bytes that changed under it are an error, never a silent wrong message.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <sys/types.h>
#include <utility>
#include <vector>

#include "bedsim/proto/coupling.pb.h"
#include "zmq_socket.hpp"

namespace bedsim::wire::detail {

/// The frame that stands for a message in shared memory. Native byte order (one host). Its
/// first byte is 0, which no serialized envelope starts with (a Protobuf field number 0 is
/// invalid), so a receiver tells the two apart by the frame alone.
struct ShmDescriptor {
  char magic[8];             ///< kShmMagic
  std::uint64_t pid;         ///< the sender's process id
  std::uint64_t fd;          ///< the region's file descriptor in the sender
  std::uint64_t inode;       ///< the region's inode (a reused descriptor number is caught)
  std::uint64_t length;      ///< the region's length in bytes, header included
  std::uint64_t generation;  ///< the message's generation in that region
  std::uint64_t size;        ///< the message's bytes, after the header
  std::uint64_t reserved;
};
static_assert(sizeof(ShmDescriptor) == 64, "the descriptor frame is 64 bytes");

inline constexpr char kShmMagic[8] = {'\0', 'B', 'S', 'H', 'M', '0', '1', '\0'};
/// The region's header: generation (written by the sender), consumed (by the receiver).
inline constexpr std::size_t kShmHeader = 64;

/// True if a received frame is a descriptor rather than a serialized envelope.
bool is_shm_descriptor(const char* data, std::size_t size);

/// A sender's regions. Not thread-safe (each Hub and Peer has its own, used by its owner).
class ShmSender {
 public:
  ShmSender() = default;
  ~ShmSender();
  ShmSender(const ShmSender&) = delete;
  ShmSender& operator=(const ShmSender&) = delete;

  /// Writes `size` bytes with `fill(char*)` into a free region and describes them in `out`.
  /// False if every region holds an unread message (send inline then). Throws Io if a
  /// region cannot be created or grown (memfd_create, ftruncate, mmap), naming the call.
  template <typename Fill>
  bool build(std::size_t size, Fill&& fill, ShmDescriptor& out) {
    Region* region = acquire(size);
    if (region == nullptr) return false;
    fill(region->base + kShmHeader);
    publish(*region, size, out);
    return true;
  }

  static constexpr std::size_t kRegions = 4;

 private:
  struct Region {
    int fd = -1;
    std::uint64_t inode = 0;
    std::size_t length = 0;
    char* base = nullptr;
    std::uint64_t generation = 0;
  };
  Region* acquire(std::size_t size);
  void grow(Region& region, std::size_t length);
  static void publish(Region& region, std::size_t size, ShmDescriptor& out);

  std::array<Region, kRegions> regions_{};
};

/// A receiver's view of its senders' regions: each mapped once (by pid, fd, inode), mapped
/// anew when it grew. Not thread-safe.
class ShmReader {
 public:
  ShmReader() = default;
  ~ShmReader();
  ShmReader(const ShmReader&) = delete;
  ShmReader& operator=(const ShmReader&) = delete;

  /// The bytes a descriptor frame stands for, valid until release(). `who` names the sender
  /// in errors. Throws Malformed for a descriptor that is not one of a bedsim region (another
  /// file, an inode that changed, a size beyond the region, a generation the region does not
  /// hold) and Io if the region cannot be opened or mapped (another host, another user).
  Bytes open(const char* frame, std::size_t size, const std::string& who);
  /// Checks that the bytes did not change while they were read (Malformed otherwise) and
  /// marks the message consumed, which frees the sender's region.
  void release(const std::string& who);
  /// Marks the open message consumed without the check: for a message its receiver could not
  /// use (its bytes did not parse), so that the sender's region is free again. No-op if none
  /// is open.
  void abandon() noexcept;

 private:
  struct Mapping {
    std::uint64_t pid = 0, fd = 0, inode = 0;
    std::size_t length = 0;
    char* base = nullptr;
    std::uint64_t used = 0;  // for eviction: the count of opens at its last use
  };
  Mapping& map(const ShmDescriptor& d, const std::string& who);

  static constexpr std::size_t kMappings = 8;
  std::vector<Mapping> mappings_;
  Mapping* current_ = nullptr;
  std::uint64_t current_generation_ = 0;
  std::uint64_t opens_ = 0;
};

/// Whether an envelope may go through shared memory: an Error or an Ack is often a process's
/// last message before it exits, and a receiver cannot open an exited sender's region (its
/// /proc/PID/fd link is gone: the error would replace the message). Both are small: inline.
inline bool may_share(const pb::Envelope& envelope) {
  return !envelope.has_error() && !envelope.has_ack();
}

/// What a Hub and a Peer do with every message they send: `size` bytes written by
/// `fill(char*)` go into a region of `shm` and `body` carries the descriptor, or, with `shm`
/// null or every region unread, `body` carries the bytes themselves. True if shared.
template <typename Fill>
bool build_outgoing(SendBuffers& buffers, ShmSender* shm, std::size_t size, Fill&& fill,
                    Outgoing& body) {
  ShmDescriptor descriptor{};
  if (shm != nullptr && shm->build(size, fill, descriptor)) {
    buffers.build(body, sizeof descriptor,
                  [&descriptor](char* out) { std::memcpy(out, &descriptor, sizeof descriptor); });
    return true;
  }
  buffers.build(body, size, std::forward<Fill>(fill));
  return false;
}

/// What a Hub and a Peer do with every message they receive: `consume(Bytes)` gets the bytes
/// of the message in shared memory that `frame` describes (read where they lie, released
/// after) or, when `frame` is no descriptor or `may_be_shared` is false, the frame's own.
/// `who` names the sender in errors. With `release` false the message stays held (its
/// region unread for the sender) until the caller's reader.release(who). True if shared.
/// If `consume` throws (bytes that do not parse), the message is abandoned first: a region
/// is never left held by a message nobody reads.
template <typename Consume>
bool read_message(ShmReader& reader, Bytes frame, bool may_be_shared, const std::string& who,
                  Consume&& consume, bool release = true) {
  if (!may_be_shared || !is_shm_descriptor(frame.data, frame.size)) {
    consume(frame);
    return false;
  }
  const Bytes bytes = reader.open(frame.data, frame.size, who);
  try {
    consume(bytes);
  } catch (...) {
    reader.abandon();
    throw;
  }
  if (release) reader.release(who);
  return true;
}

}  // namespace bedsim::wire::detail
