// A received step message whose per-cell arrays are read where they lie (in the sender's
// shared memory or in the received frame) instead of being copied into the envelope:
// docs/transport.md, "Reading arrays where they lie".
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "bedsim/wire/message.hpp"

namespace bedsim::wire {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "EnvelopeView reads Protobuf's little-endian doubles in place");

/// Packed doubles as they lie in a serialized message: not aligned, so each value is loaded
/// with memcpy (a plain unaligned load on x86-64 and arm64).
class DoubleArray {
 public:
  DoubleArray() = default;
  DoubleArray(const char* data, std::size_t size) : data_(data), size_(size) {}

  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  double operator[](std::size_t i) const {
    double v;
    std::memcpy(&v, data_ + 8 * i, sizeof v);
    return v;
  }
  /// The same as operator[] (the name Protobuf's repeated fields use).
  double Get(std::size_t i) const { return (*this)[i]; }
  /// The values' bytes (8 a value, little-endian, any alignment).
  const char* bytes() const { return data_; }
  /// Copies all values to `out`, which holds size() doubles.
  void copy_to(double* out) const {
    if (size_ > 0) std::memcpy(out, data_, 8 * size_);
  }

 private:
  const char* data_ = nullptr;
  std::size_t size_ = 0;
};

/// An envelope parsed without copying the arrays of its ParticleToFluid or FluidToParticle
/// payload: envelope() holds every other field (header, step, time, diagnostics; those arrays
/// empty), array(n) gives field n of the payload where it lies in the parsed bytes. Other
/// payloads are parsed whole into envelope(). The arrays stay valid while the bytes do: for
/// Peer::receive(EnvelopeView&), until the next receive on that peer.
class EnvelopeView {
 public:
  EnvelopeView() = default;
  // Not copied or moved: an array read from the view's own re-encoding points into it.
  EnvelopeView(const EnvelopeView&) = delete;
  EnvelopeView& operator=(const EnvelopeView&) = delete;

  /// Parses `size` bytes at `data`, which must outlive the use of the arrays. Throws as
  /// parse_envelope (Malformed, VersionMismatch). Bytes in another valid encoding than
  /// Protobuf's own (an array in several pieces or not packed) are parsed whole, re-encoded
  /// once into the view's own buffer and read there.
  void parse(const char* data, std::size_t size);

  const pb::Envelope& envelope() const { return envelope_; }
  /// Array field `field_number` of the step payload (pb::ParticleToFluid::kVoidageFieldNumber,
  /// ...), empty when the message holds none. Throws std::out_of_range unless the payload is a
  /// ParticleToFluid or a FluidToParticle and `field_number` one of its arrays.
  DoubleArray array(int field_number) const;

 private:
  bool parse_in_place(const char* data, std::size_t size);

  pb::Envelope envelope_;
  static constexpr std::size_t kFields = 16;
  std::array<DoubleArray, kFields> arrays_{};
  std::array<bool, kFields> is_array_{};  // a repeated double of the payload
  std::string rest_;                      // the bytes of every field but the arrays, re-encoded
  std::string payload_;                   // scratch: the payload's fields but the arrays
  std::string canonical_;                 // an irregular encoding re-encoded (see parse)
  pb::Envelope whole_;                    // scratch for that
};

/// check_array_lengths and check_finite (message.hpp) on a view: what every receiver runs.
void check_arrays(const EnvelopeView& view, std::uint64_t cell_count);

}  // namespace bedsim::wire
