// Recorder and reader of coupling exchanges. Format (recording.proto, docs/recording.md):
// 16 bytes of magic, a varint-length-prefixed RecordingHeader, then varint-length-prefixed
// Records until the end of the file, each holding one envelope's bytes as sent with their
// CRC-32. The reader tracks byte offsets itself so that it can say where a file is damaged.
#include "bedsim/wire/recording.hpp"

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <string>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <climits>
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl.h>

#include "bedsim/proto/schema_hash.hpp"

namespace bedsim::wire {
namespace {

using google::protobuf::io::CodedInputStream;
using google::protobuf::io::CodedOutputStream;
using google::protobuf::io::FileInputStream;
using google::protobuf::io::FileOutputStream;

constexpr std::size_t kMagicSize = sizeof(kRecordingMagic) - 1;  // without the NUL
// Large blocks: a record of a 1e6-cell step is ~80 MB, read and written in few system calls.
constexpr int kBlockSize = 1 << 20;

std::string utc_now_iso8601() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

}  // namespace

std::uint32_t crc32(const std::string& bytes) {
  // zlib's CRC-32 is the IEEE 802.3 one (reflected polynomial 0xEDB88320), as the format says.
  const uLong initial = ::crc32_z(0L, Z_NULL, 0);
  return static_cast<std::uint32_t>(
      ::crc32_z(initial, reinterpret_cast<const Bytef*>(bytes.data()), bytes.size()));
}

// ---------------------------------------------------------------------------------------------

struct RecordingWriter::Impl {
  std::string path;
  int fd = -1;
  std::unique_ptr<FileOutputStream> out;
  rec::Record record;  // reused: its message buffer keeps its capacity
  std::uint64_t bytes = 0;
  std::uint64_t records = 0;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();

  [[noreturn]] void fail(const std::string& what) const {
    const int error = out ? out->GetErrno() : errno;
    throw WireError(ErrorKind::Io, what + " " + path + " failed: " + std::strerror(error) +
                                       ": check the directory and the free disk space");
  }

  // One length-delimited message (the varint size, then the bytes).
  void write_delimited(const google::protobuf::MessageLite& message) {
    const std::size_t size = message.ByteSizeLong();
    if (size > static_cast<std::size_t>(INT_MAX)) {
      throw WireError(ErrorKind::Io, "a record of " + std::to_string(size) +
                                         " bytes exceeds Protobuf's 2 GiB limit: " + path);
    }
    CodedOutputStream coded(out.get());
    coded.WriteVarint32(static_cast<std::uint32_t>(size));
    message.SerializeWithCachedSizes(&coded);
    coded.Trim();
    if (coded.HadError()) fail("writing record " + std::to_string(records) + " to");
    bytes += CodedOutputStream::VarintSize32(static_cast<std::uint32_t>(size)) + size;
  }
};

RecordingWriter::RecordingWriter(const std::string& path, rec::RecordingHeader header)
    : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.path = path;
  w.fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (w.fd < 0) w.fail("creating the recording");
  w.out = std::make_unique<FileOutputStream>(w.fd, kBlockSize);
  w.out->SetCloseOnDelete(true);
  if (header.format_version() == 0) header.set_format_version(kRecordingFormatVersion);
  if (header.protocol_version() == 0) header.set_protocol_version(kProtocolVersion);
  if (header.schema_hash().empty()) header.set_schema_hash(kSchemaHash);
  if (header.software_version().empty()) header.set_software_version(kSoftwareVersion);
  if (header.created_utc().empty()) header.set_created_utc(utc_now_iso8601());
  {
    CodedOutputStream coded(w.out.get());
    coded.WriteRaw(kRecordingMagic, static_cast<int>(kMagicSize));
    coded.Trim();
    if (coded.HadError()) w.fail("writing the magic of");
  }
  w.bytes = kMagicSize;
  w.write_delimited(header);
}

// The stream flushes and closes the file (SetCloseOnDelete); errors here cannot be reported,
// flush() reports them while the writer is alive.
RecordingWriter::~RecordingWriter() = default;

void RecordingWriter::write(std::uint64_t sequence, pb::Role sender, pb::Role receiver,
                            const std::string& message_bytes) {
  Impl& w = *impl_;
  rec::Record& r = w.record;
  r.Clear();
  r.set_index(w.records);
  r.set_sequence(sequence);
  r.set_sender(sender);
  r.set_receiver(receiver);
  r.mutable_message()->assign(message_bytes);
  r.set_crc32(crc32(message_bytes));
  r.set_wall_time(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - w.start).count());
  w.write_delimited(r);
  ++w.records;
}

std::uint64_t RecordingWriter::bytes_written() const {
  return impl_->bytes;
}

std::uint64_t RecordingWriter::records_written() const {
  return impl_->records;
}

void RecordingWriter::flush() {
  if (!impl_->out->Flush()) impl_->fail("flushing the recording");
}

// ---------------------------------------------------------------------------------------------

struct RecordingReader::Impl {
  std::string path;
  std::unique_ptr<FileInputStream> in;
  std::uint64_t file_size = 0;
  rec::RecordingHeader header;
  std::uint64_t next_index = 0;

  // Bytes consumed so far: exact whenever no CodedInputStream is alive (each backs up what it
  // read ahead when it is destroyed).
  std::uint64_t offset() const { return static_cast<std::uint64_t>(in->ByteCount()); }

  [[noreturn]] void corrupt(const std::string& where, std::uint64_t at,
                            const std::string& what) const {
    throw WireError(ErrorKind::Corrupt,
                    path + ": " + where + " at byte offset " + std::to_string(at) + " " + what);
  }

  std::string record_name() const { return "record " + std::to_string(next_index); }

  // Reads one varint-prefixed message at the current offset into `message` (cleared first:
  // a parse merges otherwise).
  void read_delimited(CodedInputStream& coded, google::protobuf::MessageLite& message,
                      const std::string& where, std::uint64_t at) {
    std::uint32_t size = 0;
    if (!coded.ReadVarint32(&size)) {
      corrupt(where, at,
              "is truncated inside its length prefix: the file was cut (the recording "
              "process died or the disk filled); what precedes it is intact");
    }
    const std::uint64_t body = at + CodedOutputStream::VarintSize32(size);
    if (body + size > file_size) {
      corrupt(where, at,
              "declares " + std::to_string(size) + " bytes but only " +
                  std::to_string(file_size - std::min(body, file_size)) +
                  " remain: the file is truncated (the recording process died or the disk "
                  "filled); what precedes it is intact");
    }
    if (size > static_cast<std::uint32_t>(INT_MAX)) {
      corrupt(where, at, "declares " + std::to_string(size) + " bytes, more than any record");
    }
    const auto limit = coded.PushLimit(static_cast<int>(size));
    message.Clear();
    const bool ok = message.MergeFromCodedStream(&coded) && coded.ConsumedEntireMessage();
    coded.PopLimit(limit);
    if (!ok) {
      corrupt(where, at,
              "does not parse (" + std::to_string(size) +
                  " bytes): the file is corrupted from here on");
    }
  }
};

RecordingReader::RecordingReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  Impl& r = *impl_;
  r.path = path;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    throw WireError(ErrorKind::Io, "cannot open the recording " + path + ": " +
                                       std::strerror(errno) + ": check the path");
  }
  r.in = std::make_unique<FileInputStream>(fd, kBlockSize);
  r.in->SetCloseOnDelete(true);
  struct stat info {};
  if (::fstat(fd, &info) != 0) {
    throw WireError(ErrorKind::Io,
                    "cannot inspect the recording " + path + ": " + std::strerror(errno));
  }
  r.file_size = static_cast<std::uint64_t>(info.st_size);

  CodedInputStream coded(r.in.get());
  char magic[kMagicSize];
  if (!coded.ReadRaw(magic, static_cast<int>(kMagicSize)) ||
      std::memcmp(magic, kRecordingMagic, kMagicSize) != 0) {
    throw WireError(ErrorKind::Corrupt, path + " does not start with '" + kRecordingMagic +
                                            "': it is no bedsim recording (or was cut before "
                                            "its header)");
  }
  r.read_delimited(coded, r.header, "the header", kMagicSize);
  if (r.header.format_version() != kRecordingFormatVersion) {
    throw WireError(ErrorKind::VersionMismatch,
                    path + " is recording format " + std::to_string(r.header.format_version()) +
                        ", this build reads format " + std::to_string(kRecordingFormatVersion) +
                        ": replay it with the bedsim that wrote it ('" +
                        r.header.software_version() + "')");
  }
}

RecordingReader::~RecordingReader() = default;

const rec::RecordingHeader& RecordingReader::header() const {
  return impl_->header;
}

bool RecordingReader::next(rec::Record& record) {
  Impl& r = *impl_;
  const std::uint64_t at = r.offset();
  if (at >= r.file_size) return false;
  {
    CodedInputStream coded(r.in.get());
    r.read_delimited(coded, record, r.record_name(), at);
  }
  if (record.index() != r.next_index) {
    r.corrupt(r.record_name(), at,
              "carries index " + std::to_string(record.index()) +
                  ": records are missing, repeated or the file is corrupted");
  }
  const std::uint32_t crc = crc32(record.message());
  if (crc != record.crc32()) {
    r.corrupt(r.record_name(), at,
              "fails its checksum (CRC-32 of the message " + std::to_string(crc) + ", recorded " +
                  std::to_string(record.crc32()) + "): the file is corrupted");
  }
  if (!pb::Role_IsValid(record.sender()) || !pb::Role_IsValid(record.receiver())) {
    r.corrupt(r.record_name(), at,
              "names no valid sender or receiver (" + std::to_string(record.sender()) + ", " +
                  std::to_string(record.receiver()) + "): the file is corrupted");
  }
  ++r.next_index;
  return true;
}

}  // namespace bedsim::wire
