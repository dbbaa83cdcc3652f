// Reading a message's arrays where they lie (view.hpp, docs/transport.md "Reading arrays
// where they lie"), and the hub parsing in place (Hub::receive into an envelope). The
// independent expectation is Protobuf's own parser, given the same bytes.
#include "bedsim/wire/view.hpp"

#include <chrono>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>
#include <zmq.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "raw_socket.hpp"
#include "wire_test_support.hpp"

namespace bedsim::wire {
namespace {

using google::protobuf::util::MessageDifferencer;
using std::chrono::milliseconds;
constexpr milliseconds kPatience(5000);

std::string bytes_of(pb::Envelope e) {
  testing::stamp_header(e, pb::ROLE_DEM, pb::ROLE_FLUID, 7);
  return testing::serialize(e);
}

// Every repeated double of the view's step payload against `expected` (a message Protobuf
// parsed), bit for bit, by reflection over the schema; and every other field equal.
void expect_same(const EnvelopeView& view, const pb::Envelope& expected) {
  ASSERT_EQ(view.envelope().payload_case(), expected.payload_case());
  const google::protobuf::Message& want =
      expected.has_particle_to_fluid()
          ? static_cast<const google::protobuf::Message&>(expected.particle_to_fluid())
          : expected.fluid_to_particle();
  pb::Envelope rest = expected;
  google::protobuf::Message& rest_payload =
      expected.has_particle_to_fluid()
          ? static_cast<google::protobuf::Message&>(*rest.mutable_particle_to_fluid())
          : *rest.mutable_fluid_to_particle();
  const auto* d = want.GetDescriptor();
  const auto* r = want.GetReflection();
  int arrays = 0;
  for (int i = 0; i < d->field_count(); ++i) {
    const auto* f = d->field(i);
    if (!f->is_repeated() || f->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) {
      continue;
    }
    ++arrays;
    const DoubleArray got = view.array(f->number());
    ASSERT_EQ(got.size(), static_cast<std::size_t>(r->FieldSize(want, f))) << f->name();
    for (std::size_t k = 0; k < got.size(); ++k) {
      const double w = r->GetRepeatedDouble(want, f, static_cast<int>(k));
      ASSERT_TRUE(testing::same_bits(got[k], w)) << f->name() << "[" << k << "]";
    }
    std::vector<double> copied(got.size());
    got.copy_to(copied.data());
    for (std::size_t k = 0; k < got.size(); ++k) ASSERT_TRUE(testing::same_bits(copied[k], got[k]));
    rest_payload.GetReflection()->ClearField(&rest_payload, f);
  }
  EXPECT_GE(arrays, 6);
  EXPECT_TRUE(MessageDifferencer::Equals(view.envelope(), rest))
      << view.envelope().DebugString() << "\nagainst\n"
      << rest.DebugString();
}

// Scenario: step messages of 0, 1 and 1000 cells (arbitrary bit patterns, optional arrays
// present or not), one view reused for all: every array where it lies equals what Protobuf
// parses, bit for bit, the rest of the envelope too, and the view's envelope holds no array
// (nothing was copied). Messages without step arrays (mesh, hello, control) are parsed whole:
// the envelope equals Protobuf's, and array() of them is refused.
TEST(EnvelopeView, EveryMessageAsProtobufParsesIt) {
  testing::Random rng(41);
  EnvelopeView view;
  for (std::size_t cells : {std::size_t{0}, std::size_t{1}, std::size_t{1000}}) {
    for (const bool optional : {false, true}) {
      pb::Envelope to_fluid, to_particles;
      const testing::StepToFluid a = testing::StepToFluid::random(rng, cells, optional);
      a.fill(*to_fluid.mutable_particle_to_fluid());
      const testing::StepToParticles b = testing::StepToParticles::random(rng, cells, optional);
      b.fill(*to_particles.mutable_fluid_to_particle());
      for (const pb::Envelope* e : {&to_fluid, &to_particles}) {
        const std::string bytes = bytes_of(*e);
        view.parse(bytes.data(), bytes.size());
        pb::Envelope parsed;
        ASSERT_TRUE(parsed.ParseFromString(bytes));
        expect_same(view, parsed);
      }
      const std::string bytes = bytes_of(to_fluid);
      view.parse(bytes.data(), bytes.size());
      a.expect_in(view);
      const std::string back = bytes_of(to_particles);
      view.parse(back.data(), back.size());
      b.expect_in(view);
    }
  }
  pb::Envelope mesh, hello, control;
  testing::Mesh::random(rng, 50).fill(*mesh.mutable_mesh());
  fill_hello(*hello.mutable_hello(), pb::ROLE_FLUID, "view_test", "case");
  control.mutable_control()->set_kind(pb::Control::KIND_STOP);
  for (const pb::Envelope* e : {&mesh, &hello, &control}) {
    const std::string bytes = bytes_of(*e);
    view.parse(bytes.data(), bytes.size());
    pb::Envelope parsed;
    ASSERT_TRUE(parsed.ParseFromString(bytes));
    EXPECT_TRUE(MessageDifferencer::Equals(view.envelope(), parsed)) << payload_name(parsed);
    EXPECT_THROW(view.array(pb::ParticleToFluid::kVoidageFieldNumber), std::out_of_range);
  }
  const std::string bytes = bytes_of([&] {
    pb::Envelope e;
    testing::StepToFluid::random(rng, 3, true).fill(*e.mutable_particle_to_fluid());
    return e;
  }());
  view.parse(bytes.data(), bytes.size());
  EXPECT_THROW(view.array(pb::ParticleToFluid::kStepFieldNumber), std::out_of_range);
  EXPECT_THROW(view.array(pb::ParticleToFluid::kDiagnosticsFieldNumber), std::out_of_range);
  EXPECT_THROW(view.array(-1), std::out_of_range);
  EXPECT_THROW(view.array(1000), std::out_of_range);
}

// The Protobuf wire format by hand, for encodings Protobuf's own serializer never writes.
void varint(std::string& out, std::uint64_t v) {
  while (v >= 0x80) {
    out.push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out.push_back(static_cast<char>(v));
}
void tag(std::string& out, int field, int wire_type) {
  varint(out, static_cast<std::uint64_t>(field) << 3 | static_cast<std::uint64_t>(wire_type));
}
void length_delimited(std::string& out, int field, const std::string& body) {
  tag(out, field, 2);
  varint(out, body.size());
  out += body;
}
std::string packed(const std::vector<double>& v) {
  std::string s(8 * v.size(), '\0');
  if (!v.empty()) std::memcpy(s.data(), v.data(), s.size());
  return s;
}

// Scenario: bytes in valid encodings that Protobuf's serializer does not write but every
// Protobuf parser accepts: the voidage not packed (one fixed64 per value), the voidage packed
// in two pieces, the payload in two pieces (Protobuf merges them), the arrays before the
// step. The view gives what Protobuf parses from the same bytes.
TEST(EnvelopeView, OtherValidEncodingsReadAsProtobufReadsThem) {
  testing::Random rng(43);
  const testing::StepToFluid s = testing::StepToFluid::random(rng, 40, true);
  pb::Envelope header;
  testing::stamp_header(header, pb::ROLE_DEM, pb::ROLE_FLUID, 3);
  const std::string head = testing::serialize(header);
  pb::ParticleToFluid without_voidage;
  s.fill(without_voidage);
  without_voidage.clear_voidage();
  const std::string others = without_voidage.SerializeAsString();
  const int payload = pb::Envelope::kParticleToFluidFieldNumber;
  const int voidage = pb::ParticleToFluid::kVoidageFieldNumber;

  std::string unpacked = others;
  for (double v : s.voidage) {
    tag(unpacked, voidage, 1);
    unpacked += packed({v});
  }
  std::string two_pieces = others;
  const std::size_t half = s.voidage.size() / 2;
  length_delimited(two_pieces, voidage,
                   packed(std::vector<double>(s.voidage.begin(), s.voidage.begin() + half)));
  length_delimited(two_pieces, voidage,
                   packed(std::vector<double>(s.voidage.begin() + half, s.voidage.end())));
  std::string arrays_first;
  length_delimited(arrays_first, voidage, packed(s.voidage));
  arrays_first += others;

  std::vector<std::string> encodings;
  for (const std::string* body : {&unpacked, &two_pieces, &arrays_first}) {
    std::string bytes = head;
    length_delimited(bytes, payload, *body);
    encodings.push_back(bytes);
  }
  pb::ParticleToFluid first_part;
  first_part.set_step(s.step);
  first_part.set_time(s.time);
  pb::ParticleToFluid second_part;
  s.fill(second_part);
  second_part.clear_step();
  second_part.clear_time();
  std::string split = head;
  length_delimited(split, payload, first_part.SerializeAsString());
  length_delimited(split, payload, second_part.SerializeAsString());
  encodings.push_back(split);

  for (const std::string& bytes : encodings) {
    pb::Envelope parsed;
    ASSERT_TRUE(parsed.ParseFromString(bytes));
    EnvelopeView view;
    view.parse(bytes.data(), bytes.size());
    expect_same(view, parsed);
    s.expect_in(view);
  }
}

// Scenario: random bytes, a valid step message cut at every length, a packed array of 7
// bytes, and another protocol version: the view refuses exactly what parse_envelope refuses,
// with the same kind of error, and accepts the rest.
TEST(EnvelopeView, BadBytesRefusedAsTheParserRefusesThem) {
  const auto kind_of = [](auto&& f) -> std::string {
    try {
      f();
    } catch (const WireError& e) {
      return to_string(e.kind());
    }
    return "accepted";
  };
  const auto expect_agree = [&](const std::string& bytes) {
    pb::Envelope e;
    EnvelopeView view;
    const std::string envelope_says = kind_of([&] { parse_envelope(bytes, e); });
    const std::string view_says = kind_of([&] { view.parse(bytes.data(), bytes.size()); });
    EXPECT_EQ(view_says, envelope_says) << bytes.size() << " bytes";
    return envelope_says;
  };
  testing::Random rng(47);
  for (int i = 0; i < 2000; ++i) {
    std::string bytes(rng.below(120), '\0');
    for (char& c : bytes) c = static_cast<char>(rng.below(256));
    expect_agree(bytes);
  }
  pb::Envelope step;
  testing::StepToParticles::random(rng, 5, true).fill(*step.mutable_fluid_to_particle());
  const std::string whole = bytes_of(step);
  int refused = 0;
  for (std::size_t cut = 0; cut < whole.size(); ++cut) {
    refused += expect_agree(whole.substr(0, cut)) != "accepted";
  }
  EXPECT_GT(refused, static_cast<int>(whole.size()) / 2);
  EXPECT_EQ(expect_agree(whole), "accepted");

  pb::Envelope header;
  testing::stamp_header(header, pb::ROLE_DEM, pb::ROLE_FLUID, 3);
  std::string body;
  length_delimited(body, pb::ParticleToFluid::kVoidageFieldNumber, std::string(7, '\1'));
  std::string bytes = testing::serialize(header);
  length_delimited(bytes, pb::Envelope::kParticleToFluidFieldNumber, body);
  EXPECT_EQ(expect_agree(bytes), "malformed");

  // Found by the fuzzer (tests/fuzz/corpus/envelope/view-*.bin): a tag of 0 at the end of the
  // payload (Protobuf refuses it), and the voidage's field number with a varint (an unknown
  // field to Protobuf, which accepts it).
  EXPECT_EQ(expect_agree(std::string("\x08\x01\x62\x01\x00", 5)), "malformed");
  EXPECT_EQ(expect_agree(std::string("\x08\x01\x00", 3)), "malformed");
  EXPECT_EQ(expect_agree(std::string("\x08\x01\x62\x11\x11\x08\x18\x18\x18\x18\x18\x18"
                                     "\x18\x18\x18\x18\x18\x18\x18\x18\x03",
                                     21)),
            "accepted");

  pb::Envelope future = step;
  testing::stamp_header(future, pb::ROLE_DEM, pb::ROLE_FLUID, 3);
  future.set_protocol_version(kProtocolVersion + 1);
  EXPECT_EQ(expect_agree(testing::serialize(future)), to_string(ErrorKind::VersionMismatch));
}

constexpr const char* kProgram = "view_test";

// Scenario: a shared-memory DEM receives a step into a view and keeps reading it while the hub
// sends 6 more: the held message's region is not written over (the hub has 4 regions: one
// held, 3 take new messages, the last 3 go inline) and the view still reads the first step
// exact. The next receives (into the same view) release it and read the 6, exact; the regions
// are free again. A fluid peer without shared memory reads its view in the received frame.
TEST(PeerView, ArraysStayWhereTheyLieUntilTheNextReceive) {
  testing::TempDir dir;
  Hub hub(ipc_endpoint(dir.path(), "hub"));
  Peer dem(hub.endpoint(), pb::ROLE_DEM, testing::with_shared_memory());
  Peer fluid(hub.endpoint(), pb::ROLE_FLUID);
  testing::send_hello(dem, kProgram);
  testing::send_hello(fluid, kProgram);
  hub.receive(kPatience);
  hub.receive(kPatience);

  testing::Random rng(53);
  std::vector<testing::StepToParticles> sent;
  pb::Envelope out;
  for (int i = 0; i < 7; ++i) {
    sent.push_back(testing::StepToParticles::random(rng, 1000 + 100 * i, i % 2 == 0));
  }
  EnvelopeView view;
  sent[0].fill(*out.mutable_fluid_to_particle());
  hub.send(pb::ROLE_DEM, out);
  dem.receive(view, kPatience);
  sent[0].expect_in(view);
  for (int i = 1; i < 7; ++i) {
    sent[static_cast<std::size_t>(i)].fill(*out.mutable_fluid_to_particle());
    hub.send(pb::ROLE_DEM, out);
  }
  EXPECT_EQ(hub.counts().sent_shared, 4u);
  EXPECT_EQ(hub.counts().sent_inline, 3u);
  sent[0].expect_in(view);  // still there, unchanged
  for (int i = 1; i < 7; ++i) {
    dem.receive(view, kPatience);
    sent[static_cast<std::size_t>(i)].expect_in(view);
  }
  const TransferCounts d = dem.counts();
  EXPECT_EQ(d.received_shared, 4u);
  EXPECT_EQ(d.received_inline, 3u);
  // The last message came inline: all four regions are free again.
  for (int i = 0; i < 3; ++i) hub.send(pb::ROLE_DEM, out);
  EXPECT_EQ(hub.counts().sent_shared, 7u);
  for (int i = 0; i < 3; ++i) {
    dem.receive(view, kPatience);
    sent[6].expect_in(view);
  }

  sent[1].fill(*out.mutable_fluid_to_particle());
  hub.send(pb::ROLE_FLUID, out);
  EnvelopeView fluid_view;
  fluid.receive(fluid_view, kPatience);
  sent[1].expect_in(fluid_view);
  EXPECT_EQ(fluid.counts().received_inline, 1u);
}

// Scenario: the hub receives steps parsed in place: from a shared-memory DEM (out of its
// region, no copy into a Frame) and from a fluid peer over the socket, each exact with its
// sender; a Hello in three frames is joined; a foreign routing id is Protocol; bytes that do
// not parse are Malformed and their sender still counts as connected (it spoke).
TEST(HubEnvelope, ReceivesParsedInPlaceFromSharedMemoryAndTheSocket) {
  testing::TempDir dir;
  const std::string endpoint = ipc_endpoint(dir.path(), "hub");
  Hub hub(endpoint);
  Peer dem(hub.endpoint(), pb::ROLE_DEM, testing::with_shared_memory());
  Peer fluid(hub.endpoint(), pb::ROLE_FLUID);
  testing::Random rng(59);
  pb::Envelope out, in;
  for (std::size_t cells : {std::size_t{0}, std::size_t{10}, std::size_t{20000}}) {
    const testing::StepToFluid a = testing::StepToFluid::random(rng, cells, true);
    a.fill(*out.mutable_particle_to_fluid());
    dem.send(out, pb::ROLE_FLUID);
    EXPECT_EQ(hub.receive(in, kPatience), pb::ROLE_DEM);
    a.expect_in(in.particle_to_fluid());
    const testing::StepToParticles b = testing::StepToParticles::random(rng, cells, true);
    b.fill(*out.mutable_fluid_to_particle());
    fluid.send(out, pb::ROLE_DEM);
    EXPECT_EQ(hub.receive(in, kPatience), pb::ROLE_FLUID);
    b.expect_in(in.fluid_to_particle());
  }
  EXPECT_EQ(hub.counts().received_shared, 3u);
  EXPECT_EQ(hub.counts().received_inline, 3u);

  Hub raw_hub(ipc_endpoint(dir.path(), "raw"));
  testing::RawSocket stranger(ZMQ_DEALER);
  stranger.connect_as("xyz", raw_hub.endpoint());
  stranger.send("hello?");
  try {
    raw_hub.receive(in, kPatience);
    ADD_FAILURE() << "no Protocol error";
  } catch (const WireError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Protocol) << e.what();
    EXPECT_NE(std::string(e.what()).find("'xyz'"), std::string::npos) << e.what();
  }
  pb::Envelope hello;
  testing::stamp_header(hello, pb::ROLE_DEM, pb::ROLE_ORCHESTRATOR, 1);
  fill_hello(*hello.mutable_hello(), pb::ROLE_DEM, "raw", "case");
  const std::string bytes = testing::serialize(hello);
  testing::RawSocket chunked(ZMQ_DEALER);
  chunked.connect_as("dem", raw_hub.endpoint());
  chunked.send_in_three_frames(bytes);
  EXPECT_EQ(raw_hub.receive(in, kPatience), pb::ROLE_DEM);
  EXPECT_TRUE(MessageDifferencer::Equals(in, hello));
  testing::RawSocket garbled(ZMQ_DEALER);
  garbled.connect_as("fluid", raw_hub.endpoint());
  garbled.send(std::string("\x0a\xff\xff\xff", 4));
  try {
    raw_hub.receive(in, kPatience);
    ADD_FAILURE() << "no Malformed error";
  } catch (const WireError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Malformed) << e.what();
  }
  EXPECT_TRUE(raw_hub.connected(pb::ROLE_FLUID));
}

}  // namespace
}  // namespace bedsim::wire
