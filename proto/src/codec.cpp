// Envelope encoding and decoding (see codec.hpp).
#include "codec.hpp"

#include <stdexcept>
#include <string>

#include <climits>
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/wire_format_lite.h>

#include "bedsim/wire/error.hpp"

namespace bedsim::wire {
namespace detail {
namespace {

using google::protobuf::internal::WireFormatLite;
using google::protobuf::io::CodedInputStream;

// The payload field (its number, which is also its PayloadCase) that the bytes set last, so
// the one a parse would keep; PAYLOAD_NOT_SET if none or if the bytes do not scan. Reads only
// the top-level tags: a payload is skipped by its length, so this costs a few dozen bytes.
pb::Envelope::PayloadCase scan_payload_case(const char* data, std::size_t size) {
  CodedInputStream in(reinterpret_cast<const std::uint8_t*>(data), static_cast<int>(size));
  int found = pb::Envelope::PAYLOAD_NOT_SET;
  for (;;) {
    const std::uint32_t tag = in.ReadTag();
    if (tag == 0) break;
    const int field = WireFormatLite::GetTagFieldNumber(tag);
    if (field >= pb::Envelope::kHelloFieldNumber && field <= pb::Envelope::kAckFieldNumber &&
        WireFormatLite::GetTagWireType(tag) == WireFormatLite::WIRETYPE_LENGTH_DELIMITED) {
      found = field;
    }
    if (!WireFormatLite::SkipField(&in, tag)) return pb::Envelope::PAYLOAD_NOT_SET;
  }
  return static_cast<pb::Envelope::PayloadCase>(found);
}

// Envelope::Clear() deletes the oneof's message; detach it, clear it and put it back so its
// repeated fields keep their buffers. Only the payloads with per-cell arrays are worth it.
template <typename Payload>
void clear_keeping(pb::Envelope& envelope, Payload* (pb::Envelope::*release)(),
                   void (pb::Envelope::*set_allocated)(Payload*)) {
  Payload* payload = (envelope.*release)();
  envelope.Clear();
  payload->Clear();
  (envelope.*set_allocated)(payload);
}

bool clear_for(pb::Envelope& envelope, pb::Envelope::PayloadCase incoming) {
  if (incoming == pb::Envelope::PAYLOAD_NOT_SET || incoming != envelope.payload_case()) {
    return false;
  }
  switch (incoming) {
    case pb::Envelope::kParticleToFluid:
      clear_keeping(envelope, &pb::Envelope::release_particle_to_fluid,
                    &pb::Envelope::set_allocated_particle_to_fluid);
      return true;
    case pb::Envelope::kFluidToParticle:
      clear_keeping(envelope, &pb::Envelope::release_fluid_to_particle,
                    &pb::Envelope::set_allocated_fluid_to_particle);
      return true;
    case pb::Envelope::kMesh:
      clear_keeping(envelope, &pb::Envelope::release_mesh, &pb::Envelope::set_allocated_mesh);
      return true;
    default:
      return false;
  }
}

}  // namespace

void parse_envelope(const char* data, std::size_t size, pb::Envelope& envelope) {
  if (size > static_cast<std::size_t>(INT_MAX)) {
    throw WireError(ErrorKind::Malformed,
                    "a message of " + std::to_string(size) +
                        " bytes exceeds Protobuf's 2 GiB limit: no bedsim peer sends one; "
                        "check what is connected to the hub");
  }
  bool parsed = false;
  if (clear_for(envelope, scan_payload_case(data, size))) {
    // Merging into a cleared envelope whose attached payload the bytes also set is exactly a
    // parse into an empty one.
    CodedInputStream in(reinterpret_cast<const std::uint8_t*>(data), static_cast<int>(size));
    parsed = envelope.MergeFromCodedStream(&in) && in.ConsumedEntireMessage();
  } else {
    parsed = envelope.ParseFromArray(data, static_cast<int>(size));
  }
  if (!parsed) {
    throw WireError(ErrorKind::Malformed,
                    std::to_string(size) +
                        " bytes do not parse as a bedsim.coupling.v1.Envelope (truncated or "
                        "not a bedsim message): check that the sender speaks the bedsim "
                        "protocol and that nothing else uses this endpoint");
  }
  if (envelope.protocol_version() == 0) {
    throw WireError(ErrorKind::Malformed,
                    "a message of " + std::to_string(size) +
                        " bytes carries no protocol version, so it is no bedsim envelope: "
                        "check what is connected to this endpoint");
  }
  if (envelope.protocol_version() != kProtocolVersion) {
    throw WireError(ErrorKind::VersionMismatch,
                    std::string("a message from the ") + role_name(envelope.sender()) +
                        " side speaks protocol " + std::to_string(envelope.protocol_version()) +
                        ", this build speaks " + std::to_string(kProtocolVersion) +
                        ": rebuild both from the same source");
  }
  if (envelope.payload_case() == pb::Envelope::PAYLOAD_NOT_SET) {
    throw WireError(ErrorKind::Malformed,
                    std::string("a message from the ") + role_name(envelope.sender()) +
                        " side (sequence " + std::to_string(envelope.sequence()) +
                        ") carries no payload: every bedsim message sets one (coupling.proto)");
  }
}

void stamp(pb::Envelope& envelope, pb::Role sender, pb::Role receiver, std::uint64_t sequence) {
  envelope.set_protocol_version(kProtocolVersion);
  envelope.set_sequence(sequence);
  envelope.set_sender(sender);
  envelope.set_receiver(receiver);
}

std::size_t encoded_size(const pb::Envelope& envelope) {
  const std::size_t size = envelope.ByteSizeLong();
  if (size > static_cast<std::size_t>(INT_MAX)) {
    throw WireError(ErrorKind::Malformed,
                    std::string("a ") + payload_name(envelope) + " message of " +
                        std::to_string(size) +
                        " bytes exceeds Protobuf's 2 GiB limit: use a coarser mesh");
  }
  return size;
}

void encode(const pb::Envelope& envelope, char* out, std::size_t size) {
  const std::uint8_t* end =
      envelope.SerializeWithCachedSizesToArray(reinterpret_cast<std::uint8_t*>(out));
  if (end != reinterpret_cast<const std::uint8_t*>(out) + size) {
    throw std::logic_error(
        "bedsim::wire::detail::encode: the envelope changed between "
        "encoded_size() and encode()");
  }
}

}  // namespace detail

void parse_envelope(const std::string& bytes, pb::Envelope& envelope) {
  detail::parse_envelope(bytes.data(), bytes.size(), envelope);
}

}  // namespace bedsim::wire
