// Recorder and reader of coupling exchanges (format in proto/recording.proto and
// docs/recording.md): a magic, a header, then one length-delimited Record per message.
#pragma once

#include <cstdint>
#include <fstream>
#include <memory>
#include <optional>
#include <string>

#include "bedsim/proto/recording.pb.h"
#include "bedsim/wire/error.hpp"
#include "bedsim/wire/message.hpp"

namespace bedsim::wire {

namespace rec = ::bedsim::recording::v1;

inline constexpr std::uint32_t kRecordingFormatVersion = 1;
inline constexpr char kRecordingMagic[] = "BEDSIM-RECORDING";  // 16 bytes written

/// CRC-32 (IEEE 802.3, as zlib's crc32) of a byte string.
std::uint32_t crc32(const std::string& bytes);

class RecordingWriter {
 public:
  /// Creates `path` (truncating) and writes the magic and header (format_version and
  /// protocol/schema fields are filled in if left empty). Throws WireError(Io).
  RecordingWriter(const std::string& path, rec::RecordingHeader header);
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  /// Appends one record with the message bytes as sent.
  void write(std::uint64_t sequence, pb::Role sender, pb::Role receiver,
             const std::string& message_bytes);
  /// Bytes written so far (for size limits).
  std::uint64_t bytes_written() const;
  std::uint64_t records_written() const;
  /// Flushes to the operating system.
  void flush();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class RecordingReader {
 public:
  /// Opens `path` and reads the magic and header. Throws WireError(Io) if it cannot be
  /// opened, Corrupt if the magic is wrong or the header truncated, VersionMismatch if the
  /// format version is not kRecordingFormatVersion (naming both).
  explicit RecordingReader(const std::string& path);
  ~RecordingReader();
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;

  const rec::RecordingHeader& header() const;

  /// Reads the next record into `record` (cleared first). Returns false at a clean end of
  /// file. Throws Corrupt, naming the record index and byte offset, for a truncated record,
  /// an unparsable one, an index out of order or a CRC mismatch.
  bool next(rec::Record& record);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bedsim::wire
