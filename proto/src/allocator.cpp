// glibc allocator settings for the wire's large messages (channel.hpp).
#include <limits>
#include <malloc.h>
#include <mutex>

#include "bedsim/wire/channel.hpp"

namespace bedsim::wire {

void keep_large_message_memory() {
  static std::once_flag once;
  std::call_once(once, [] {
    // 32 MiB is the largest mmap threshold glibc accepts (HEAP_MAX_SIZE / 2 on 64-bit,
    // malloc.c, do_set_mmap_threshold); frames are smaller (detail::kFrameBytes), so none is a
    // fresh mmap. Setting either value also stops glibc's dynamic threshold from moving them.
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
    // ZeroMQ's I/O thread allocates every incoming frame. In a per-thread arena, a heap (64 MiB
    // at most) that falls empty is unmapped whatever the trim threshold (arena.c, heap_trim),
    // so a message of more than one heap was faulted in again every step (measured: 3,600
    // faults per 1e6-cell round trip, none with one arena). One arena for all threads: the
    // wire's processes do not allocate in their parallel inner loops (STYLE.md).
    mallopt(M_ARENA_MAX, 1);
  });
}

}  // namespace bedsim::wire
