// Messages through shared memory (see shared_memory.hpp, docs/transport.md).
#include "shared_memory.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <string>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "bedsim/wire/error.hpp"

namespace bedsim::wire::detail {
namespace {

// The region's two counters, shared between processes: aligned 8-byte words, lock-free.
std::uint64_t* generation_word(char* base) {
  return reinterpret_cast<std::uint64_t*>(base);
}
std::uint64_t* consumed_word(char* base) {
  return reinterpret_cast<std::uint64_t*>(base + 8);
}

[[noreturn]] void throw_errno(ErrorKind kind, const std::string& what) {
  throw WireError(kind, what + ": " + std::strerror(errno));
}

constexpr const char* kRegionName = "bedsim-wire";

}  // namespace

bool is_shm_descriptor(const char* data, std::size_t size) {
  return size == sizeof(ShmDescriptor) && std::memcmp(data, kShmMagic, sizeof kShmMagic) == 0;
}

// ---------------------------------------------------------------------------------------------

ShmSender::~ShmSender() {
  for (Region& r : regions_) {
    if (r.base != nullptr) ::munmap(r.base, r.length);
    if (r.fd >= 0) ::close(r.fd);
  }
}

ShmSender::Region* ShmSender::acquire(std::size_t size) {
  const std::size_t needed = kShmHeader + size;
  Region* free_region = nullptr;
  for (Region& r : regions_) {
    // Free: never used, or its last message read (the receiver stored its generation).
    const bool free =
        r.fd < 0 || __atomic_load_n(consumed_word(r.base), __ATOMIC_ACQUIRE) == r.generation;
    if (!free) continue;
    if (r.fd >= 0 && r.length >= needed) return &r;
    if (free_region == nullptr) free_region = &r;
  }
  if (free_region == nullptr) return nullptr;
  // Room for a few more diagnostics next step; whole pages.
  const std::size_t page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
  std::size_t length = needed + needed / 8;
  length = (length + page - 1) / page * page;
  grow(*free_region, length);
  return free_region;
}

void ShmSender::grow(Region& r, std::size_t length) {
  if (r.fd < 0) {
    r.fd = ::memfd_create(kRegionName, MFD_CLOEXEC);
    if (r.fd < 0) throw_errno(ErrorKind::Io, "cannot create a shared-memory region (memfd_create)");
    struct stat info {};
    if (::fstat(r.fd, &info) != 0)
      throw_errno(ErrorKind::Io, "cannot fstat a shared-memory region");
    r.inode = static_cast<std::uint64_t>(info.st_ino);
  }
  // Grows only: a receiver's older, shorter mapping stays valid.
  if (::ftruncate(r.fd, static_cast<off_t>(length)) != 0) {
    throw_errno(ErrorKind::Io, "cannot grow a shared-memory region to " + std::to_string(length) +
                                   " bytes (ftruncate; is /dev/shm or memory full?)");
  }
  // MAP_POPULATE: the pages are about to be written; one bulk allocation, not a fault each.
  void* base = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_POPULATE, r.fd, 0);
  if (base == MAP_FAILED) {
    throw_errno(ErrorKind::Io,
                "cannot map a shared-memory region of " + std::to_string(length) + " bytes");
  }
  if (r.base != nullptr) ::munmap(r.base, r.length);
  r.base = static_cast<char*>(base);
  r.length = length;
}

void ShmSender::publish(Region& r, std::size_t size, ShmDescriptor& out) {
  ++r.generation;
  // Release: the message's bytes are visible before its generation.
  __atomic_store_n(generation_word(r.base), r.generation, __ATOMIC_RELEASE);
  std::memcpy(out.magic, kShmMagic, sizeof kShmMagic);
  out.pid = static_cast<std::uint64_t>(::getpid());
  out.fd = static_cast<std::uint64_t>(r.fd);
  out.inode = r.inode;
  out.length = r.length;
  out.generation = r.generation;
  out.size = size;
  out.reserved = 0;
}

// ---------------------------------------------------------------------------------------------

ShmReader::~ShmReader() {
  for (Mapping& m : mappings_) ::munmap(m.base, m.length);
}

ShmReader::Mapping& ShmReader::map(const ShmDescriptor& d, const std::string& who) {
  for (Mapping& m : mappings_) {
    if (m.pid == d.pid && m.fd == d.fd && m.inode == d.inode && m.length >= d.length) return m;
  }
  const std::string path = "/proc/" + std::to_string(d.pid) + "/fd/" + std::to_string(d.fd);
  // Only bedsim's regions: a descriptor must not make this process read another file.
  char target[64] = {};
  const ssize_t n = ::readlink(path.c_str(), target, sizeof target - 1);
  const std::string expected = std::string("/memfd:") + kRegionName;
  if (n < 0) {
    throw_errno(ErrorKind::Io, "cannot open the " + who + "'s shared-memory region " + path +
                                   " (is it on another host, another user's, or gone?; "
                                   "BEDSIM_SHARED_MEMORY=0 sends through the socket)");
  }
  if (std::string(target, static_cast<std::size_t>(n)).rfind(expected, 0) != 0) {
    throw WireError(ErrorKind::Malformed, "the " + who + "'s shared-memory descriptor names " +
                                              path + " (" + target +
                                              "), which is not a bedsim region");
  }
  const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0)
    throw_errno(ErrorKind::Io, "cannot open the " + who + "'s shared-memory region " + path);
  struct stat info {};
  const bool stat_ok = ::fstat(fd, &info) == 0;
  if (!stat_ok || static_cast<std::uint64_t>(info.st_ino) != d.inode ||
      static_cast<std::uint64_t>(info.st_size) < d.length) {
    ::close(fd);
    throw WireError(ErrorKind::Malformed,
                    "the " + who + "'s shared-memory descriptor does not match " + path +
                        " (inode " + std::to_string(d.inode) + ", length " +
                        std::to_string(d.length) + " bytes announced; the region has inode " +
                        std::to_string(info.st_ino) + " and " + std::to_string(info.st_size) +
                        " bytes)");
  }
  // Populated now, once: on the project's machines a page fault costs about 28 us.
  void* base = ::mmap(nullptr, d.length, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_POPULATE, fd, 0);
  ::close(fd);  // the mapping keeps the region
  if (base == MAP_FAILED) {
    throw_errno(ErrorKind::Io, "cannot map the " + who + "'s shared-memory region " + path + " (" +
                                   std::to_string(d.length) + " bytes)");
  }
  // The same region mapped shorter before (it grew), or the least recently used one: replaced.
  auto old = std::find_if(mappings_.begin(), mappings_.end(),
                          [&d](const Mapping& m) { return m.pid == d.pid && m.fd == d.fd; });
  if (old == mappings_.end() && mappings_.size() >= kMappings) {
    old = std::min_element(mappings_.begin(), mappings_.end(),
                           [](const Mapping& a, const Mapping& b) { return a.used < b.used; });
  }
  if (old == mappings_.end()) {
    mappings_.emplace_back();
    old = mappings_.end() - 1;
  } else {
    ::munmap(old->base, old->length);
  }
  *old = Mapping{d.pid, d.fd, d.inode, static_cast<std::size_t>(d.length), static_cast<char*>(base),
                 0};
  return *old;
}

Bytes ShmReader::open(const char* frame, std::size_t size, const std::string& who) {
  ShmDescriptor d{};
  std::memcpy(&d, frame, std::min(size, sizeof d));
  if (d.length < kShmHeader || d.size > d.length - kShmHeader) {
    throw WireError(ErrorKind::Malformed, "the " + who + "'s shared-memory descriptor announces " +
                                              std::to_string(d.size) + " bytes in a region of " +
                                              std::to_string(d.length));
  }
  Mapping& m = map(d, who);
  m.used = ++opens_;
  const std::uint64_t now = __atomic_load_n(generation_word(m.base), __ATOMIC_ACQUIRE);
  if (now != d.generation) {
    throw WireError(ErrorKind::Malformed,
                    "the " + who + "'s shared-memory region holds message generation " +
                        std::to_string(now) + ", not the " + std::to_string(d.generation) +
                        " its descriptor names (written over before it was read)");
  }
  current_ = &m;
  current_generation_ = d.generation;
  return {m.base + kShmHeader, static_cast<std::size_t>(d.size)};
}

void ShmReader::release(const std::string& who) {
  if (current_ == nullptr) return;
  Mapping& m = *current_;
  current_ = nullptr;
  const std::uint64_t now = __atomic_load_n(generation_word(m.base), __ATOMIC_ACQUIRE);
  if (now != current_generation_) {
    throw WireError(ErrorKind::Malformed, "the " + who +
                                              "'s shared-memory message changed while it was "
                                              "read (generation " +
                                              std::to_string(current_generation_) + " became " +
                                              std::to_string(now) + ")");
  }
  __atomic_store_n(consumed_word(m.base), current_generation_, __ATOMIC_RELEASE);
}

void ShmReader::abandon() noexcept {
  if (current_ == nullptr) return;
  __atomic_store_n(consumed_word(current_->base), current_generation_, __ATOMIC_RELEASE);
  current_ = nullptr;
}

}  // namespace bedsim::wire::detail

namespace bedsim::wire {

bool shared_memory_from_environment() {
  const char* value = std::getenv("BEDSIM_SHARED_MEMORY");
  if (value == nullptr || *value == '\0' || std::strcmp(value, "0") == 0) return false;
  if (std::strcmp(value, "1") == 0) return true;
  throw WireError(ErrorKind::Io, std::string("BEDSIM_SHARED_MEMORY is '") + value +
                                     "': expected 1 (messages through shared memory, for "
                                     "processes on one host) or 0 (through the socket)");
}

}  // namespace bedsim::wire
