// Fuzz target: a recording file (bedsim run --record) as bedsim replay reads it: the header,
// then every record, each message parsed as an Envelope. Only WireError may come out: Io,
// Corrupt (truncated, unparsable, out of order, CRC mismatch) or VersionMismatch, and for a
// record's message Malformed or VersionMismatch.
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>
#include <unistd.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/recording.hpp"
#include "fuzz_support.hpp"

namespace {

namespace wire = bedsim::wire;

const std::string& scratch_file() {
  static const std::string path =
      "/tmp/bedsim-fuzz-recording-" + std::to_string(::getpid()) + ".rec";
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  {
    std::ofstream out(scratch_file(), std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    wire::RecordingReader reader(scratch_file());
    wire::rec::Record record;
    wire::pb::Envelope envelope;
    while (reader.next(record)) {
      try {
        wire::parse_envelope(record.message(), envelope);
      } catch (const wire::WireError& e) {
        bedsim::fuzz::expect(e, {wire::ErrorKind::Malformed, wire::ErrorKind::VersionMismatch});
      }
    }
  } catch (const wire::WireError& e) {
    bedsim::fuzz::expect(
        e, {wire::ErrorKind::Io, wire::ErrorKind::Corrupt, wire::ErrorKind::VersionMismatch});
  }
  return 0;
}
