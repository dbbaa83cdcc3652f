// The envelope helpers: role and payload names, the array-length contract of coupling.proto,
// the handshake checks and the Hello of this build.
#include "bedsim/wire/message.hpp"

#include <cmath>
#include <functional>
#include <set>
#include <string>
#include <unistd.h>
#include <vector>

#include <gtest/gtest.h>

#include "bedsim/proto/schema_hash.hpp"
#include "bedsim/wire/error.hpp"
#include "bedsim/wire/view.hpp"
#include "wire_test_support.hpp"

namespace bedsim::wire {
namespace {

// Runs `f`, expecting a WireError of `kind` whose message contains every one of `parts`.
void expect_wire_error(const std::function<void()>& f, ErrorKind kind,
                       const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no WireError, expected " << to_string(kind);
  } catch (const WireError& e) {
    EXPECT_EQ(e.kind(), kind) << e.what();
    for (const std::string& part : parts) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "'" << e.what() << "' lacks '" << part << "'";
    }
  }
}

// Scenario: role names are the ZeroMQ routing ids, and role_from_name inverts role_name.
TEST(Names, RoleNamesRoundTrip) {
  EXPECT_STREQ(role_name(pb::ROLE_DEM), "dem");
  EXPECT_STREQ(role_name(pb::ROLE_FLUID), "fluid");
  EXPECT_STREQ(role_name(pb::ROLE_ORCHESTRATOR), "orchestrator");
  for (pb::Role r : {pb::ROLE_DEM, pb::ROLE_FLUID, pb::ROLE_ORCHESTRATOR}) {
    EXPECT_EQ(role_from_name(role_name(r)), r);
  }
  EXPECT_EQ(role_from_name("DEM"), pb::ROLE_UNSPECIFIED);
  EXPECT_EQ(role_from_name(""), pb::ROLE_UNSPECIFIED);
  EXPECT_EQ(role_from_name(role_name(pb::ROLE_UNSPECIFIED)), pb::ROLE_UNSPECIFIED);
}

// Scenario: each payload kind is named after its oneof field in coupling.proto.
TEST(Names, PayloadNamesFollowTheSchema) {
  pb::Envelope e;
  EXPECT_STREQ(payload_name(e), "none");
  const auto* descriptor = pb::Envelope::descriptor();
  e.mutable_hello();
  EXPECT_EQ(payload_name(e), descriptor->FindFieldByNumber(e.payload_case())->name());
  e.mutable_mesh();
  EXPECT_EQ(payload_name(e), descriptor->FindFieldByNumber(e.payload_case())->name());
  e.mutable_particle_to_fluid();
  EXPECT_EQ(payload_name(e), descriptor->FindFieldByNumber(e.payload_case())->name());
  e.mutable_fluid_to_particle();
  EXPECT_EQ(payload_name(e), descriptor->FindFieldByNumber(e.payload_case())->name());
  e.mutable_control();
  EXPECT_EQ(payload_name(e), descriptor->FindFieldByNumber(e.payload_case())->name());
  e.mutable_error();
  EXPECT_EQ(payload_name(e), descriptor->FindFieldByNumber(e.payload_case())->name());
  e.mutable_ack();
  EXPECT_EQ(payload_name(e), descriptor->FindFieldByNumber(e.payload_case())->name());
}

// Scenario: every kind has a distinct short name for messages and logs.
TEST(Names, ErrorKindsHaveDistinctNames) {
  const std::vector<ErrorKind> kinds = {ErrorKind::Timeout,        ErrorKind::PeerGone,
                                        ErrorKind::Malformed,      ErrorKind::VersionMismatch,
                                        ErrorKind::SchemaMismatch, ErrorKind::CaseMismatch,
                                        ErrorKind::ArrayLength,    ErrorKind::Protocol,
                                        ErrorKind::Remote,         ErrorKind::Io,
                                        ErrorKind::Corrupt,        ErrorKind::NonFinite,
                                        ErrorKind::Refused};
  std::set<std::string> names;
  for (ErrorKind k : kinds) names.insert(to_string(k));
  EXPECT_EQ(names.size(), kinds.size());
  EXPECT_STREQ(to_string(ErrorKind::Timeout), "timeout");
}

constexpr std::size_t kCells = 10;

// check_arrays through an EnvelopeView of the message's bytes (view.hpp): a receiver that
// reads the arrays where they lie must get the same verdict, with the same text.
void check_arrays_of_view(const pb::Envelope& e, std::uint64_t cells) {
  pb::Envelope stamped = e;
  testing::stamp_header(stamped, pb::ROLE_DEM, pb::ROLE_FLUID, 1);
  const std::string bytes = testing::serialize(stamped);
  EnvelopeView view;
  view.parse(bytes.data(), bytes.size());
  check_arrays(view, cells);
}

pb::Envelope full_step_to_fluid(std::size_t n) {
  testing::Random rng(11);
  pb::Envelope e;
  testing::StepToFluid::random(rng, n, true).fill(*e.mutable_particle_to_fluid());
  return e;
}

pb::Envelope full_step_to_particles(std::size_t n) {
  testing::Random rng(12);
  pb::Envelope e;
  testing::StepToParticles::random(rng, n, true).fill(*e.mutable_fluid_to_particle());
  return e;
}

pb::Envelope full_mesh(std::size_t n) {
  testing::Random rng(13);
  pb::Envelope e;
  testing::Mesh::random(rng, n).fill(*e.mutable_mesh());
  return e;
}

// The repeated double fields of a message, by name, through reflection: each is shortened by
// one value in turn, so a field the check forgets makes the test fail.
std::vector<std::string> double_arrays(const google::protobuf::Message& m) {
  std::vector<std::string> names;
  const auto* d = m.GetDescriptor();
  for (int i = 0; i < d->field_count(); ++i) {
    const auto* f = d->field(i);
    if (f->is_repeated() && f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) {
      names.push_back(f->name());
    }
  }
  return names;
}

void remove_last(google::protobuf::Message& m, const std::string& field) {
  const auto* f = m.GetDescriptor()->FindFieldByName(field);
  m.GetReflection()->RemoveLast(&m, f);
}

void clear_field(google::protobuf::Message& m, const std::string& field) {
  m.GetReflection()->ClearField(&m, m.GetDescriptor()->FindFieldByName(field));
}

// Scenario: a complete step message for 10 cells passes; one value short in any array fails
// with ArrayLength naming the message, the field, both lengths; the optional arrays
// (explicit_force, pressure_gradient) may be empty, the others may not.
TEST(ArrayLengths, StepMessagesEveryFieldChecked) {
  for (const bool to_fluid : {true, false}) {
    const pb::Envelope full =
        to_fluid ? full_step_to_fluid(kCells) : full_step_to_particles(kCells);
    EXPECT_NO_THROW(check_array_lengths(full, kCells));
    EXPECT_NO_THROW(check_arrays_of_view(full, kCells));
    const auto payload = [to_fluid](pb::Envelope& e) -> google::protobuf::Message& {
      if (to_fluid) return *e.mutable_particle_to_fluid();
      return *e.mutable_fluid_to_particle();
    };
    pb::Envelope probe = full;
    const std::vector<std::string> fields = double_arrays(payload(probe));
    EXPECT_EQ(fields.size(), to_fluid ? 6u : 7u);
    const std::string optional = to_fluid ? "explicit_force" : "pressure_gradient";
    for (const std::string& field : fields) {
      const google::protobuf::Message& values = payload(probe);
      const int size =
          values.GetReflection()->FieldSize(values, values.GetDescriptor()->FindFieldByName(field));
      EXPECT_TRUE(size == static_cast<int>(kCells) || size == 3 * static_cast<int>(kCells));
      pb::Envelope shorter = full;
      remove_last(payload(shorter), field);
      const std::vector<std::string> parts = {to_fluid ? "ParticleToFluid." : "FluidToParticle.",
                                              field + " holds " + std::to_string(size - 1),
                                              "expected " + std::to_string(size)};
      expect_wire_error([&] { check_array_lengths(shorter, kCells); }, ErrorKind::ArrayLength,
                        parts);
      expect_wire_error([&] { check_arrays_of_view(shorter, kCells); }, ErrorKind::ArrayLength,
                        parts);
      pb::Envelope empty = full;
      clear_field(payload(empty), field);
      if (field == optional) {
        EXPECT_NO_THROW(check_array_lengths(empty, kCells)) << field;
        EXPECT_NO_THROW(check_arrays_of_view(empty, kCells)) << field;
      } else {
        expect_wire_error([&] { check_array_lengths(empty, kCells); }, ErrorKind::ArrayLength,
                          {field + " holds 0 values"});
        expect_wire_error([&] { check_arrays_of_view(empty, kCells); }, ErrorKind::ArrayLength,
                          {field + " holds 0 values"});
      }
    }
    // The same message against another cell count.
    expect_wire_error([&] { check_array_lengths(full, kCells + 1); }, ErrorKind::ArrayLength,
                      {"x " + std::to_string(kCells + 1) + " cells"});
    expect_wire_error([&] { check_arrays_of_view(full, kCells + 1); }, ErrorKind::ArrayLength,
                      {"x " + std::to_string(kCells + 1) + " cells"});
  }
}

// Scenario: a DEM-only run (no fluid cells) sends ParticleToFluid with every array empty.
TEST(ArrayLengths, ZeroCellsMeansEveryArrayEmpty) {
  pb::Envelope e;
  e.mutable_particle_to_fluid()->set_step(3);
  EXPECT_NO_THROW(check_array_lengths(e, 0));
  e.mutable_particle_to_fluid()->add_voidage(1.0);
  expect_wire_error([&] { check_array_lengths(e, 0); }, ErrorKind::ArrayLength,
                    {"voidage holds 1 values, expected 0"});
}

// Scenario: a mesh of 10 cells: centres 3n, volumes n, bounds 3 each, lattice cells
// nx*ny*nz, and the announced cell count must match.
TEST(ArrayLengths, MeshEveryFieldChecked) {
  const pb::Envelope full = full_mesh(kCells);
  EXPECT_NO_THROW(check_array_lengths(full, kCells));
  expect_wire_error([&] { check_array_lengths(full, kCells - 1); }, ErrorKind::ArrayLength,
                    {"cell_count is 10, expected 9"});
  for (const std::string field : {"centres", "volumes", "bounds_min", "bounds_max", "gravity"}) {
    pb::Envelope shorter = full;
    remove_last(*shorter.mutable_mesh(), field);
    expect_wire_error([&] { check_array_lengths(shorter, kCells); }, ErrorKind::ArrayLength,
                      {"MeshDescription." + field});
  }
  for (const std::string field : {"origin", "spacing", "dimensions", "cell"}) {
    pb::Envelope shorter = full;
    remove_last(*shorter.mutable_mesh()->mutable_lattice(), field);
    expect_wire_error([&] { check_array_lengths(shorter, kCells); }, ErrorKind::ArrayLength,
                      {"lattice." + field});
  }
  pb::Envelope no_gravity = full;
  no_gravity.mutable_mesh()->clear_gravity();
  EXPECT_NO_THROW(check_array_lengths(no_gravity, kCells));
  pb::Envelope grown = full;
  const auto nx = grown.mesh().lattice().dimensions(0);
  grown.mutable_mesh()->mutable_lattice()->set_dimensions(0, nx + 1);
  expect_wire_error([&] { check_array_lengths(grown, kCells); }, ErrorKind::ArrayLength,
                    {"lattice.cell holds"});
}

// Scenario: messages without per-cell arrays pass any cell count.
TEST(ArrayLengths, SmallMessagesHaveNoArrays) {
  pb::Envelope e;
  e.mutable_control()->set_kind(pb::Control::KIND_STOP);
  EXPECT_NO_THROW(check_array_lengths(e, 12345));
  e.mutable_hello();
  EXPECT_NO_THROW(check_array_lengths(e, 0));
}

// Sets value `index` of the repeated double `field` of `m`.
void set_value(google::protobuf::Message& m, const std::string& field, int index, double v) {
  m.GetReflection()->SetRepeatedDouble(&m, m.GetDescriptor()->FindFieldByName(field), index, v);
}

// Scenario: a NaN, +inf or -inf in any double array of a step message (found by reflection, so
// a field the check forgets fails) or of the mesh is refused with NonFinite naming the message,
// the field, the cell (4 here), the component of a vector (y: value 13 = 3 x 4 + 1), the step
// (17) and the time; check_arrays runs it after the length check; the same message with finite
// values passes. The diagnostics maps are not per cell and are left to the orchestrator.
TEST(FiniteValues, EveryArrayOfEveryMessageChecked) {
  const double bad[] = {std::nan(""), HUGE_VAL, -HUGE_VAL};
  const char* bad_name[] = {"holds nan", "holds +inf", "holds -inf"};
  for (const bool to_fluid : {true, false}) {
    pb::Envelope full = to_fluid ? full_step_to_fluid(kCells) : full_step_to_particles(kCells);
    if (to_fluid) {
      full.mutable_particle_to_fluid()->set_step(17);
      full.mutable_particle_to_fluid()->set_time(0.0017);
    } else {
      full.mutable_fluid_to_particle()->set_step(17);
      full.mutable_fluid_to_particle()->set_time(0.0017);
    }
    EXPECT_NO_THROW(check_arrays(full, kCells));
    const auto payload = [to_fluid](pb::Envelope& e) -> google::protobuf::Message& {
      if (to_fluid) return *e.mutable_particle_to_fluid();
      return *e.mutable_fluid_to_particle();
    };
    pb::Envelope probe = full;
    for (const std::string& field : double_arrays(payload(probe))) {
      const google::protobuf::Message& values = payload(probe);
      const int size =
          values.GetReflection()->FieldSize(values, values.GetDescriptor()->FindFieldByName(field));
      const bool vector = size == 3 * static_cast<int>(kCells);
      for (int k = 0; k < 3; ++k) {
        pb::Envelope broken = full;
        set_value(payload(broken), field, vector ? 13 : 4, bad[k]);
        EXPECT_NO_THROW(check_array_lengths(broken, kCells)) << field;
        const std::vector<std::string> parts = {
            std::string(to_fluid ? "ParticleToFluid." : "FluidToParticle.") + field + " " +
                bad_name[k] + " at cell 4" + (vector ? ", component y" : ""),
            "(step 17, t = 0.0017 s)"};
        expect_wire_error([&] { check_arrays(broken, kCells); }, ErrorKind::NonFinite, parts);
        expect_wire_error([&] { check_arrays_of_view(broken, kCells); }, ErrorKind::NonFinite,
                          parts);
      }
    }
  }
  const pb::Envelope mesh = full_mesh(kCells);
  EXPECT_NO_THROW(check_arrays(mesh, kCells));
  EXPECT_NO_THROW(check_arrays_of_view(mesh, kCells));
  for (const std::string field : {"centres", "volumes", "bounds_min", "bounds_max", "gravity"}) {
    pb::Envelope broken = mesh;
    set_value(*broken.mutable_mesh(), field, 1, std::nan(""));
    expect_wire_error([&] { check_finite(broken); }, ErrorKind::NonFinite,
                      {"MeshDescription." + field + " holds nan"});
    expect_wire_error([&] { check_arrays_of_view(broken, kCells); }, ErrorKind::NonFinite,
                      {"MeshDescription." + field + " holds nan"});
  }
  for (const std::string field : {"origin", "spacing"}) {
    pb::Envelope broken = mesh;
    set_value(*broken.mutable_mesh()->mutable_lattice(), field, 2, HUGE_VAL);
    expect_wire_error([&] { check_finite(broken); }, ErrorKind::NonFinite,
                      {"MeshDescription.lattice." + field + " holds +inf"});
  }
  EXPECT_EQ(error_code(ErrorKind::NonFinite), pb::Error::CODE_BAD_MESSAGE);
}

// Scenario: a 1000-cell step (arrays of 1000 and 3000 values, scanned in blocks of 256) with
// an infinity at cell 900 and a NaN at cell 300 of the same array: the NaN, the first, is
// named, and so is a lone value at the last cell, at the first of a block (256), and one in
// the velocity's z at cell 999; through an envelope and through a view alike.
TEST(FiniteValues, FirstNonFiniteOfALongArrayIsNamed) {
  testing::Random rng(17);
  pb::Envelope e;
  testing::StepToParticles s = testing::StepToParticles::random(rng, 1000, false);
  for (std::vector<double>* v :
       {&s.velocity, &s.temperature, &s.density, &s.viscosity, &s.conductivity, &s.heat_capacity}) {
    for (double& x : *v) x = std::isfinite(x) ? x : 1.0;
  }
  const auto expect_named = [&](const std::string& what) {
    s.fill(*e.mutable_fluid_to_particle());
    expect_wire_error([&] { check_arrays(e, 1000); }, ErrorKind::NonFinite, {what});
    expect_wire_error([&] { check_arrays_of_view(e, 1000); }, ErrorKind::NonFinite, {what});
  };
  s.fill(*e.mutable_fluid_to_particle());
  EXPECT_NO_THROW(check_arrays(e, 1000));
  EXPECT_NO_THROW(check_arrays_of_view(e, 1000));
  s.density[900] = HUGE_VAL;
  s.density[300] = std::nan("");
  expect_named("FluidToParticle.density holds nan at cell 300 ");
  s.density[300] = 1.0;
  expect_named("FluidToParticle.density holds +inf at cell 900 ");
  s.density[900] = 1.0;
  for (const std::size_t cell : {std::size_t{999}, std::size_t{256}, std::size_t{0}}) {
    s.temperature[cell] = -HUGE_VAL;
    expect_named("FluidToParticle.temperature holds -inf at cell " + std::to_string(cell) + " ");
    s.temperature[cell] = 1.0;
  }
  s.velocity[3 * 999 + 2] = std::nan("");
  expect_named("FluidToParticle.velocity holds nan at cell 999, component z");
}

// Scenario: this build's Hello carries its role, program, protocol, schema hash, case hash
// and process id, and passes its own check.
TEST(Hello, FilledForThisBuildAndAccepted) {
  pb::Hello h;
  h.add_capabilities("stale");
  fill_hello(h, pb::ROLE_FLUID, "bedsim-fluid", "abc");
  EXPECT_EQ(h.role(), pb::ROLE_FLUID);
  EXPECT_EQ(h.program(), "bedsim-fluid");
  EXPECT_EQ(h.protocol_version(), 1u);
  EXPECT_EQ(h.schema_hash(), kSchemaHash);
  EXPECT_EQ(h.schema_hash().size(), 64u);
  EXPECT_EQ(h.case_hash(), "abc");
  EXPECT_EQ(h.pid(), static_cast<std::int64_t>(::getpid()));
  EXPECT_EQ(h.software_version(), kSoftwareVersion);
  EXPECT_EQ(h.capabilities_size(), 0);
  EXPECT_NO_THROW(check_hello(h, "abc"));
}

// Scenario: a fluid peer from another protocol, schema or case is refused with the specific
// kind and a message naming both values; with everything wrong, the protocol is reported
// first (then schema, then case), since the others mean nothing across protocols. A Hello whose
// role is not the one its sender connected as is a protocol error.
TEST(Hello, MismatchesRefusedInOrder) {
  pb::Hello ours;
  fill_hello(ours, pb::ROLE_FLUID, "bedsimFoam", "case-1");

  pb::Hello h = ours;
  h.set_protocol_version(2);
  expect_wire_error(
      [&] { check_hello(h, "case-1"); }, ErrorKind::VersionMismatch,
      {"fluid peer speaks protocol 2, this build speaks 1", "rebuild both from the same source"});
  h.set_schema_hash("0123");
  h.set_case_hash("case-2");
  expect_wire_error([&] { check_hello(h, "case-1"); }, ErrorKind::VersionMismatch, {});

  h = ours;
  h.set_schema_hash("0123");
  h.set_case_hash("case-2");
  expect_wire_error([&] { check_hello(h, "case-1"); }, ErrorKind::SchemaMismatch,
                    {"fluid peer", "0123", kSchemaHash});

  h = ours;
  h.set_case_hash("case-2");
  expect_wire_error([&] { check_hello(h, "case-1"); }, ErrorKind::CaseMismatch,
                    {"fluid peer", "case-2", "case-1"});
  h.set_role(pb::ROLE_DEM);
  expect_wire_error([&] { check_hello(h, "case-1"); }, ErrorKind::CaseMismatch, {"dem peer"});

  // A process connected as the fluid that announces itself as the DEM.
  h = ours;
  EXPECT_NO_THROW(check_hello(h, "case-1", pb::ROLE_FLUID));
  h.set_role(pb::ROLE_DEM);
  expect_wire_error([&] { check_hello(h, "case-1", pb::ROLE_FLUID); }, ErrorKind::Protocol,
                    {"connected as 'fluid' announces the role 'dem'", "bedsimFoam"});
}

}  // namespace
}  // namespace bedsim::wire
