// EnvelopeView (view.hpp): an envelope whose step arrays are read where they lie. The bytes
// are walked field by field (the Protobuf wire format: a varint tag, field number << 3 | wire
// type, then a varint, 8 or 4 bytes, or a varint length and that many bytes); every field but
// the payload's packed doubles is copied, verbatim, into a small message that Protobuf parses
// as usual, and each array is remembered as (pointer, count).
#include "bedsim/wire/view.hpp"

#include <stdexcept>

#include <climits>
#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/coded_stream.h>

#include "codec.hpp"

namespace bedsim::wire {
namespace {

using google::protobuf::io::CodedInputStream;

constexpr std::uint32_t kVarint = 0, kFixed64 = 1, kLengthDelimited = 2, kStartGroup = 3,
                        kEndGroup = 4, kFixed32 = 5;

void append_varint(std::string& out, std::uint64_t v) {
  while (v >= 0x80) {
    out.push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out.push_back(static_cast<char>(v));
}

// Skips the value of a field whose tag was just read, a group (wire type 3, Protobuf's old
// nested encoding, which only unknown fields can hold here) through its end tag; false for
// bytes that end early or do not nest. The depth allowed is above Protobuf's own limit (100),
// so that whatever Protobuf accepts is read here too.
bool skip_value(CodedInputStream& in, std::uint32_t tag, int depth = 0) {
  switch (tag & 7) {
    case kVarint: {
      std::uint64_t ignored;
      return in.ReadVarint64(&ignored);
    }
    case kFixed64:
      return in.Skip(8);
    case kLengthDelimited: {
      std::uint32_t length;
      return in.ReadVarint32(&length) && length <= static_cast<std::uint32_t>(INT_MAX) &&
             in.Skip(static_cast<int>(length));
    }
    case kStartGroup: {
      if (depth >= 1000) return false;
      for (;;) {
        const std::uint32_t inner = in.ReadTag();
        if (inner == 0) return false;
        if ((inner & 7) == kEndGroup) return (inner >> 3) == (tag >> 3);
        if (!skip_value(in, inner, depth + 1)) return false;
      }
    }
    case kFixed32:
      return in.Skip(4);
    default:
      return false;  // an end tag without its start, or wire types 6 and 7
  }
}

const google::protobuf::Descriptor* step_payload(int envelope_field) {
  if (envelope_field == pb::Envelope::kParticleToFluidFieldNumber) {
    return pb::ParticleToFluid::descriptor();
  }
  if (envelope_field == pb::Envelope::kFluidToParticleFieldNumber) {
    return pb::FluidToParticle::descriptor();
  }
  return nullptr;
}

// The repeated double fields of a step payload, from its descriptor, once per payload type
// (field numbers below kArrayFlags; EnvelopeView::parse_in_place checks the size agrees).
constexpr std::size_t kArrayFlags = 16;
using ArrayFlags = std::array<bool, kArrayFlags>;

ArrayFlags array_fields(const google::protobuf::Descriptor* payload) {
  ArrayFlags flags{};
  for (int i = 0; i < payload->field_count(); ++i) {
    const google::protobuf::FieldDescriptor* f = payload->field(i);
    if (f->is_repeated() && f->type() == google::protobuf::FieldDescriptor::TYPE_DOUBLE &&
        f->number() < static_cast<int>(kArrayFlags)) {
      flags[static_cast<std::size_t>(f->number())] = true;
    }
  }
  return flags;
}

const ArrayFlags& array_fields_of(int envelope_field) {
  static const ArrayFlags to_fluid = array_fields(pb::ParticleToFluid::descriptor());
  static const ArrayFlags to_particles = array_fields(pb::FluidToParticle::descriptor());
  return envelope_field == pb::Envelope::kParticleToFluidFieldNumber ? to_fluid : to_particles;
}

const std::uint8_t* bytes_at(const char* data) {
  return reinterpret_cast<const std::uint8_t*>(data);
}

}  // namespace

bool EnvelopeView::parse_in_place(const char* data, std::size_t size) {
  arrays_ = {};
  is_array_ = {};
  rest_.clear();
  if (size > static_cast<std::size_t>(INT_MAX)) return false;
  CodedInputStream in(bytes_at(data), static_cast<int>(size));
  int payload_field = 0;  // the step payload read in place, if any
  // A tag of 0 is invalid (Protobuf refuses it); ReadTag also gives 0 at the end.
  while (in.CurrentPosition() != static_cast<int>(size)) {
    const int start = in.CurrentPosition();
    const std::uint32_t tag = in.ReadTag();
    if (tag == 0) return false;
    const int field = static_cast<int>(tag >> 3);
    const std::uint32_t wire_type = tag & 7;
    const google::protobuf::Descriptor* payload = step_payload(field);
    if (payload == nullptr || wire_type != kLengthDelimited) {
      if (!skip_value(in, tag)) return false;
      rest_.append(data + start, static_cast<std::size_t>(in.CurrentPosition() - start));
      continue;
    }
    if (payload_field != 0) return false;  // a payload in two pieces (Protobuf merges them)
    payload_field = field;
    const int tag_end = in.CurrentPosition();
    std::uint32_t length;
    if (!in.ReadVarint32(&length) ||
        length > size - static_cast<std::size_t>(in.CurrentPosition())) {
      return false;
    }
    const char* body = data + in.CurrentPosition();
    static_assert(kArrayFlags == kFields, "one flag per array slot");
    is_array_ = array_fields_of(field);
    // The payload's fields: arrays remembered, the rest copied.
    payload_.clear();
    std::array<bool, kFields> seen{};
    CodedInputStream sub(bytes_at(body), static_cast<int>(length));
    while (sub.CurrentPosition() != static_cast<int>(length)) {
      const int sub_start = sub.CurrentPosition();
      const std::uint32_t sub_tag = sub.ReadTag();
      if (sub_tag == 0) return false;
      const auto number = static_cast<std::size_t>(sub_tag >> 3);
      // An array's number with a wire type that no double has is an unknown field to
      // Protobuf: copied with the rest below.
      const std::uint32_t type = sub_tag & 7;
      if (number < kFields && is_array_[number] && (type == kLengthDelimited || type == kFixed64)) {
        std::uint32_t bytes;
        // Not packed, in several pieces or not whole doubles: let Protobuf judge it.
        if (type != kLengthDelimited || seen[number] || !sub.ReadVarint32(&bytes) ||
            bytes % 8 != 0) {
          return false;
        }
        const int at = sub.CurrentPosition();
        if (!sub.Skip(static_cast<int>(bytes))) return false;
        arrays_[number] = DoubleArray(body + at, bytes / 8);
        seen[number] = true;
        continue;
      }
      if (!skip_value(sub, sub_tag)) return false;
      payload_.append(body + sub_start,
                      static_cast<std::size_t>(sub.CurrentPosition() - sub_start));
    }
    if (!in.Skip(static_cast<int>(length))) return false;
    rest_.append(data + start, static_cast<std::size_t>(tag_end - start));
    append_varint(rest_, payload_.size());
    rest_.append(payload_);
  }
  detail::parse_envelope(rest_.data(), rest_.size(), envelope_);
  // Another payload after the step's replaces it (a oneof keeps the last): read it whole.
  return payload_field == 0 || static_cast<int>(envelope_.payload_case()) == payload_field;
}

void EnvelopeView::parse(const char* data, std::size_t size) {
  if (parse_in_place(data, size)) return;
  // Another valid encoding (or bytes that do not parse: parse_envelope says how).
  detail::parse_envelope(data, size, whole_);
  const std::size_t canonical_size = detail::encoded_size(whole_);
  canonical_.resize(canonical_size);
  detail::encode(whole_, canonical_.data(), canonical_size);
  if (!parse_in_place(canonical_.data(), canonical_.size())) {
    throw WireError(ErrorKind::Malformed,
                    "a message that parses could not be read in place after re-encoding (a bug in "
                    "bedsim's EnvelopeView; receiving into an envelope avoids it)");
  }
}

DoubleArray EnvelopeView::array(int field_number) const {
  if (field_number < 0 || field_number >= static_cast<int>(kFields) ||
      !is_array_[static_cast<std::size_t>(field_number)]) {
    throw std::out_of_range("field " + std::to_string(field_number) + " of a " +
                            payload_name(envelope_) + " payload is no array of the step messages");
  }
  return arrays_[static_cast<std::size_t>(field_number)];
}

}  // namespace bedsim::wire
