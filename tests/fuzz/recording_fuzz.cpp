// Fuzz target: a recording file (bedsim run --record) as bedsim replay reads it: the header,
// then every record, each message parsed as an Envelope. Only WireError may come out: Io,
// Corrupt (truncated, unparsable, out of order, CRC mismatch) or VersionMismatch, and for a
// record's message Malformed or VersionMismatch.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>
#include <unistd.h>

#include <google/protobuf/stubs/logging.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/recording.hpp"

namespace {

namespace wire = bedsim::wire;

const std::string& scratch_file() {
  static const std::string path =
      "/tmp/bedsim-fuzz-recording-" + std::to_string(::getpid()) + ".rec";
  return path;
}

}  // namespace

// Protobuf logs every string field that is not UTF-8 before the parse fails: quiet here.
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  google::protobuf::SetLogHandler(
      [](google::protobuf::LogLevel, const char*, int, const std::string&) {});
  return 0;
}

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
        if (e.kind() != wire::ErrorKind::Malformed &&
            e.kind() != wire::ErrorKind::VersionMismatch) {
          std::abort();
        }
      }
    }
  } catch (const wire::WireError& e) {
    if (e.kind() != wire::ErrorKind::Io && e.kind() != wire::ErrorKind::Corrupt &&
        e.kind() != wire::ErrorKind::VersionMismatch) {
      std::abort();
    }
  }
  return 0;
}
