// Fuzz target: bytes as they arrive on the wire. The receivers parse them into an Envelope
// (reused, as on the step path), then check the arrays against a cell count (the announced
// one, and a wrong one) and a Hello against this build. Only WireError may come out, of the
// kinds the receive path documents.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include <google/protobuf/util/field_comparator.h>
#include <google/protobuf/util/message_differencer.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "fuzz_support.hpp"

namespace {

namespace wire = bedsim::wire;
namespace pb = bedsim::wire::pb;
namespace fuzz = bedsim::fuzz;

std::uint64_t announced_cells(const pb::Envelope& e) {
  switch (e.payload_case()) {
    case pb::Envelope::kMesh:
      return e.mesh().cell_count();
    case pb::Envelope::kParticleToFluid:
      return static_cast<std::uint64_t>(e.particle_to_fluid().voidage_size());
    case pb::Envelope::kFluidToParticle:
      return static_cast<std::uint64_t>(e.fluid_to_particle().temperature_size());
    default:
      return 0;
  }
}

using fuzz::expect;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static pb::Envelope envelope;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    wire::parse_envelope(bytes, envelope);
  } catch (const wire::WireError& e) {
    expect(e, {wire::ErrorKind::Malformed, wire::ErrorKind::VersionMismatch});
    return 0;
  }
  (void)wire::payload_name(envelope);
  const std::uint64_t cells = announced_cells(envelope);
  for (const std::uint64_t n : {cells, cells + 1}) {
    try {
      wire::check_arrays(envelope, n);
    } catch (const wire::WireError& e) {
      expect(e, {wire::ErrorKind::ArrayLength, wire::ErrorKind::NonFinite});
    }
  }
  if (envelope.has_hello()) {
    try {
      wire::check_hello(envelope.hello(), "fuzz-case-hash");
    } catch (const wire::WireError& e) {
      expect(e, {wire::ErrorKind::VersionMismatch, wire::ErrorKind::SchemaMismatch,
                 wire::ErrorKind::CaseMismatch});
    }
  }
  // What parsed re-encodes and parses back to the same message (compared field by field: a
  // map's order on the wire is unspecified; NaN equals NaN here).
  static google::protobuf::util::DefaultFieldComparator values;
  values.set_treat_nan_as_equal(true);
  google::protobuf::util::MessageDifferencer same;
  same.set_field_comparator(&values);
  static pb::Envelope copy;
  if (!copy.ParseFromString(envelope.SerializeAsString()) || !same.Compare(envelope, copy)) {
    std::abort();
  }
  return 0;
}
