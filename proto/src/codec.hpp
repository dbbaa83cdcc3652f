// Internal to bedsim_wire: encoding and decoding of envelopes on the per-step message path.
// Both reuse the caller's objects so that a steady exchange allocates nothing per step
// (DESIGN.md, "Wire protocol": fresh messages every step cost 20x).
#pragma once

#include <cstddef>
#include <cstdint>

#include "bedsim/wire/message.hpp"

namespace bedsim::wire::detail {

/// Parses `size` bytes at `data` into `envelope`, with the result of Clear() then parse. When
/// the bytes carry the payload kind the envelope already holds, the payload object is kept
/// (cleared) so that its arrays keep their capacity. Throws WireError(Malformed) for bytes
/// that do not parse, carry no protocol version or no payload, and VersionMismatch for
/// another protocol version. On a throw the envelope's content is unspecified.
void parse_envelope(const char* data, std::size_t size, pb::Envelope& envelope);

/// Sets the header fields every sender stamps: protocol version, sender, receiver, sequence.
void stamp(pb::Envelope& envelope, pb::Role sender, pb::Role receiver, std::uint64_t sequence);

/// Serialized size of `envelope` (computes and caches the sizes that encode() uses).
/// Throws WireError(Malformed) above Protobuf's 2 GiB message limit.
std::size_t encoded_size(const pb::Envelope& envelope);

/// Serializes `envelope` into `out`, which holds exactly encoded_size(envelope) bytes; the
/// envelope must not change between the two calls.
void encode(const pb::Envelope& envelope, char* out, std::size_t size);

}  // namespace bedsim::wire::detail
