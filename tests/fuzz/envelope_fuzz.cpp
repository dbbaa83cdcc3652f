// Fuzz target: bytes as they arrive on the wire. The receivers parse them into an Envelope
// (reused, as on the step path), then check the arrays against a cell count (the announced
// one, and a wrong one) and a Hello against this build. Only WireError may come out, of the
// kinds the receive path documents. An EnvelopeView of the same bytes must agree with the
// envelope in everything: verdict, values, checks.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

#include <google/protobuf/util/field_comparator.h>
#include <google/protobuf/util/message_differencer.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "bedsim/wire/view.hpp"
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

// The kind of WireError `f` throws, or "accepted"; any other exception propagates.
template <typename F>
std::string verdict(F&& f, std::string* message = nullptr) {
  try {
    f();
  } catch (const wire::WireError& e) {
    if (message != nullptr) *message = e.what();
    return wire::to_string(e.kind());
  }
  return "accepted";
}

// An EnvelopeView of the same bytes (view.hpp) against the envelope Protobuf parsed: every
// step array equal bit for bit where it lies, every other field equal, and the same verdict of
// check_arrays, message included.
void compare_view(const wire::EnvelopeView& view, const pb::Envelope& envelope,
                  google::protobuf::util::MessageDifferencer& same) {
  static pb::Envelope rest;
  rest = envelope;
  google::protobuf::Message* payload = nullptr;
  if (rest.has_particle_to_fluid()) payload = rest.mutable_particle_to_fluid();
  if (rest.has_fluid_to_particle()) payload = rest.mutable_fluid_to_particle();
  if (payload != nullptr) {
    const auto* d = payload->GetDescriptor();
    const auto* r = payload->GetReflection();
    for (int i = 0; i < d->field_count(); ++i) {
      const auto* f = d->field(i);
      if (!f->is_repeated() || f->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) {
        continue;
      }
      const wire::DoubleArray a = view.array(f->number());
      if (a.size() != static_cast<std::size_t>(r->FieldSize(*payload, f))) std::abort();
      for (std::size_t k = 0; k < a.size(); ++k) {
        const double want = r->GetRepeatedDouble(*payload, f, static_cast<int>(k));
        const double got = a[k];
        if (std::memcmp(&want, &got, sizeof got) != 0) std::abort();
      }
      r->ClearField(payload, f);
    }
  }
  if (!same.Compare(view.envelope(), rest)) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static pb::Envelope envelope;
  static wire::EnvelopeView view;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  const std::string parsed = verdict([&] { wire::parse_envelope(bytes, envelope); });
  // The view refuses exactly what the parser refuses, with the same kind.
  if (verdict([&] { view.parse(bytes.data(), bytes.size()); }) != parsed) std::abort();
  if (parsed != "accepted") {
    try {
      wire::parse_envelope(bytes, envelope);
    } catch (const wire::WireError& e) {
      expect(e, {wire::ErrorKind::Malformed, wire::ErrorKind::VersionMismatch});
    }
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
    std::string of_envelope, of_view;
    if (verdict([&] { wire::check_arrays(envelope, n); }, &of_envelope) !=
            verdict([&] { wire::check_arrays(view, n); }, &of_view) ||
        of_envelope != of_view) {
      std::abort();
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
  compare_view(view, envelope, same);
  return 0;
}
