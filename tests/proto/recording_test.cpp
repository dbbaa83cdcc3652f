// The recorder: 10,000 records written and read back exactly; a truncated file, a flipped
// byte and another format version detected and named; CRC-32 as zlib and IEEE define it.
#include "bedsim/wire/recording.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bedsim/proto/schema_hash.hpp"
#include "wire_test_support.hpp"

namespace bedsim::wire {
namespace {

// Scenario: the CRC-32 check value of "123456789" (0xCBF43926, the catalogue value of
// CRC-32/ISO-HDLC, which IEEE 802.3 and zlib use) and of the empty string (0).
TEST(Crc32, CheckValue) {
  EXPECT_EQ(crc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(crc32(""), 0u);
  EXPECT_EQ(crc32(std::string(32, '\0')), 0x190A55ADu);
}

struct Written {
  std::uint64_t sequence;
  pb::Role sender, receiver;
  std::string bytes;
  std::uint64_t offset;  // byte offset of the record in the file
};

// Writes `count` records of real step envelopes (0-40 cells) and returns what was written.
std::vector<Written> write_recording(const std::string& path, std::size_t count,
                                     std::uint32_t format_version = 0) {
  rec::RecordingHeader header;
  header.set_case_hash("case-hash");
  header.set_case_text("[case]\nname = \"test\"\n");
  header.set_format_version(format_version);
  RecordingWriter writer(path, header);
  testing::Random rng(41);
  std::vector<Written> written;
  pb::Envelope e;
  for (std::size_t i = 0; i < count; ++i) {
    const bool to_fluid = i % 2 == 0;
    testing::stamp_header(e, to_fluid ? pb::ROLE_DEM : pb::ROLE_FLUID,
                          to_fluid ? pb::ROLE_FLUID : pb::ROLE_DEM, i / 2 + 1);
    const std::size_t cells = rng.below(41);
    if (to_fluid) {
      testing::StepToFluid::random(rng, cells, true).fill(*e.mutable_particle_to_fluid());
    } else {
      testing::StepToParticles::random(rng, cells, false).fill(*e.mutable_fluid_to_particle());
    }
    Written w{e.sequence(), e.sender(), e.receiver(), testing::serialize(e),
              writer.bytes_written()};
    writer.write(w.sequence, w.sender, w.receiver, w.bytes);
    written.push_back(std::move(w));
  }
  writer.flush();
  EXPECT_EQ(writer.records_written(), count);
  EXPECT_EQ(writer.bytes_written(), std::filesystem::file_size(path));
  return written;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// Reads until the end or the first error; returns the records read and the error.
struct ReadResult {
  std::size_t records = 0;
  bool error = false;
  ErrorKind kind = ErrorKind::Io;
  std::string message;
};

ReadResult read_all(const std::string& path) {
  ReadResult result;
  try {
    RecordingReader reader(path);
    rec::Record record;
    while (reader.next(record)) ++result.records;
  } catch (const WireError& e) {
    result.error = true;
    result.kind = e.kind();
    result.message = e.what();
  }
  return result;
}

// Scenario: 10,000 step messages recorded and read back: the header as written (with the
// versions filled in), and per record its index, sequence, sender, receiver, the message
// bytes exactly, a CRC that matches, and non-decreasing wall times.
TEST(Recording, TenThousandRecordsReadBackExactly) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/run.rec";
  const std::vector<Written> written = write_recording(path, 10000);
  RecordingReader reader(path);
  EXPECT_EQ(reader.header().format_version(), kRecordingFormatVersion);
  EXPECT_EQ(reader.header().protocol_version(), kProtocolVersion);
  EXPECT_EQ(reader.header().schema_hash(), kSchemaHash);
  EXPECT_EQ(reader.header().software_version(), kSoftwareVersion);
  EXPECT_EQ(reader.header().case_hash(), "case-hash");
  EXPECT_EQ(reader.header().case_text(), "[case]\nname = \"test\"\n");
  EXPECT_EQ(reader.header().created_utc().size(), 20u);  // 2025-01-31T12:00:00Z
  rec::Record record;
  double last_time = 0;
  for (std::size_t i = 0; i < written.size(); ++i) {
    ASSERT_TRUE(reader.next(record)) << "record " << i;
    EXPECT_EQ(record.index(), i);
    EXPECT_EQ(record.sequence(), written[i].sequence);
    EXPECT_EQ(record.sender(), written[i].sender);
    EXPECT_EQ(record.receiver(), written[i].receiver);
    ASSERT_EQ(record.message(), written[i].bytes) << "record " << i;
    EXPECT_EQ(record.crc32(), crc32(written[i].bytes));
    EXPECT_GE(record.wall_time(), last_time);
    last_time = record.wall_time();
  }
  EXPECT_FALSE(reader.next(record));
  EXPECT_FALSE(reader.next(record));
}

// Scenario: the file is cut inside record 6789 (in its length prefix, in its body, and just
// before its last byte): the reader delivers records 0..6788 intact, then reports Corrupt
// naming record 6789 and its byte offset.
TEST(Recording, TruncatedFileNamesTheRecord) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/run.rec";
  const std::vector<Written> written = write_recording(path, 10000);
  const std::string whole = read_file(path);
  const std::size_t k = 6789;
  const std::uint64_t start = written[k].offset;
  const std::uint64_t end = written[k + 1].offset;
  for (const std::uint64_t cut : {start + 1, (start + end) / 2, end - 1}) {
    if (cut <= start || cut >= end) continue;
    write_file(path, whole.substr(0, cut));
    const ReadResult r = read_all(path);
    EXPECT_EQ(r.records, k) << "cut at " << cut;
    ASSERT_TRUE(r.error);
    EXPECT_EQ(r.kind, ErrorKind::Corrupt);
    EXPECT_NE(r.message.find("record 6789 at byte offset " + std::to_string(start)),
              std::string::npos)
        << r.message;
  }
  // A cut exactly between records is a clean (shorter) recording.
  write_file(path, whole.substr(0, start));
  const ReadResult clean = read_all(path);
  EXPECT_FALSE(clean.error) << clean.message;
  EXPECT_EQ(clean.records, k);
}

// Scenario: one byte flipped inside the message of record 4321: Corrupt, naming that record
// and its offset, after 4321 intact records. The same for a flip in its length prefix, which
// breaks the framing at that record.
TEST(Recording, FlippedByteNamesTheRecord) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/run.rec";
  const std::vector<Written> written = write_recording(path, 10000);
  const std::string whole = read_file(path);
  const std::size_t k = 4321;
  const std::uint64_t start = written[k].offset;
  // The message bytes sit inside the record: find them and flip one in their middle.
  const std::size_t in_message = whole.find(written[k].bytes, start);
  ASSERT_NE(in_message, std::string::npos);
  for (const std::size_t at :
       {in_message + written[k].bytes.size() / 2, static_cast<std::size_t>(start)}) {
    std::string damaged = whole;
    damaged[at] = static_cast<char>(damaged[at] ^ 0x10);
    write_file(path, damaged);
    const ReadResult r = read_all(path);
    EXPECT_EQ(r.records, k) << "flip at " << at;
    ASSERT_TRUE(r.error);
    EXPECT_EQ(r.kind, ErrorKind::Corrupt);
    EXPECT_NE(r.message.find("record 4321 at byte offset " + std::to_string(start)),
              std::string::npos)
        << r.message;
  }
}

// Scenario: a recording written as format 2 is refused with VersionMismatch naming both
// formats; a file without the magic, and one cut inside the header, are Corrupt; a missing
// file is Io.
TEST(Recording, WrongFormatMagicOrHeaderRefused) {
  testing::TempDir dir;
  const std::string path = dir.path() + "/run.rec";
  write_recording(path, 3, 2);
  ReadResult r = read_all(path);
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.kind, ErrorKind::VersionMismatch);
  EXPECT_NE(r.message.find("format 2, this build reads format 1"), std::string::npos) << r.message;

  write_recording(path, 3);
  std::string whole = read_file(path);
  std::string bad_magic = whole;
  bad_magic[0] = 'X';
  write_file(path, bad_magic);
  r = read_all(path);
  EXPECT_EQ(r.kind, ErrorKind::Corrupt) << r.message;
  EXPECT_NE(r.message.find("BEDSIM-RECORDING"), std::string::npos) << r.message;

  write_file(path, whole.substr(0, 16 + 5));
  r = read_all(path);
  EXPECT_EQ(r.kind, ErrorKind::Corrupt) << r.message;
  EXPECT_NE(r.message.find("the header at byte offset 16"), std::string::npos) << r.message;

  write_file(path, whole.substr(0, 10));
  EXPECT_EQ(read_all(path).kind, ErrorKind::Corrupt);

  r = read_all(dir.path() + "/missing.rec");
  EXPECT_EQ(r.kind, ErrorKind::Io) << r.message;
}

// Scenario: a recording that cannot be created (its directory does not exist) is Io.
TEST(Recording, UncreatableFileIsIo) {
  testing::TempDir dir;
  try {
    RecordingWriter writer(dir.path() + "/no/such/dir/run.rec", rec::RecordingHeader{});
    ADD_FAILURE() << "writer created a file in a missing directory";
  } catch (const WireError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Io) << e.what();
  }
}

}  // namespace
}  // namespace bedsim::wire
