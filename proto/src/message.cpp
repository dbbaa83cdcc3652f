// Envelope helpers: role and payload names, the array-length contract of the step and mesh
// messages (coupling.proto), and the handshake checks (DESIGN.md, "Wire protocol").
#include "bedsim/wire/message.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "bedsim/proto/schema_hash.hpp"
#include "bedsim/wire/error.hpp"
#include "bedsim/wire/view.hpp"

namespace bedsim::wire {

const char* role_name(pb::Role role) {
  switch (role) {
    case pb::ROLE_DEM:
      return "dem";
    case pb::ROLE_FLUID:
      return "fluid";
    case pb::ROLE_ORCHESTRATOR:
      return "orchestrator";
    default:
      return "unspecified";
  }
}

pb::Role role_from_name(const std::string& name) {
  if (name == "dem") return pb::ROLE_DEM;
  if (name == "fluid") return pb::ROLE_FLUID;
  if (name == "orchestrator") return pb::ROLE_ORCHESTRATOR;
  return pb::ROLE_UNSPECIFIED;
}

const char* payload_name(const pb::Envelope& envelope) {
  switch (envelope.payload_case()) {
    case pb::Envelope::kHello:
      return "hello";
    case pb::Envelope::kMesh:
      return "mesh";
    case pb::Envelope::kParticleToFluid:
      return "particle_to_fluid";
    case pb::Envelope::kFluidToParticle:
      return "fluid_to_particle";
    case pb::Envelope::kControl:
      return "control";
    case pb::Envelope::kError:
      return "error";
    case pb::Envelope::kAck:
      return "ack";
    case pb::Envelope::kProgress:
      return "progress";
    case pb::Envelope::PAYLOAD_NOT_SET:
      return "none";
  }
  return "none";
}

namespace {

// How many values an array must hold: `per_item` values for each of `items` cells (or
// voxels), or a fixed count (`item` null, `items` 1); `optional` arrays may also be empty.
struct Expected {
  std::uint64_t per_item;
  std::uint64_t items;
  const char* item;  // "cell", "voxel", or nullptr for a fixed count
  bool optional;
};

void expect_length(const char* message, const char* field, int actual, const Expected& e) {
  const std::uint64_t want = e.per_item * e.items;
  const auto have = static_cast<std::uint64_t>(actual);
  if (have == want || (e.optional && have == 0)) return;
  std::string what = std::string(message) + "." + field + " holds " + std::to_string(have) +
                     " values, expected " + std::to_string(want);
  if (e.item != nullptr) {
    what += " (" + std::to_string(e.per_item) + " per " + e.item + " x " + std::to_string(e.items) +
            " " + e.item + "s)";
  }
  if (e.optional) what += " or none";
  what +=
      ": the sender built it for another mesh or left it half filled; every array must "
      "match the cell count of the accepted MeshDescription (coupling.proto)";
  throw WireError(ErrorKind::ArrayLength, what);
}

Expected cells(std::uint64_t per_cell, std::uint64_t n, bool optional = false) {
  return {per_cell, n, "cell", optional};
}
Expected fixed(std::uint64_t count, bool optional = false) {
  return {count, 1, nullptr, optional};
}

// The per-cell arrays of the two step messages: field number, values per cell, and whether
// the array may also be empty. The field's name comes from the message's descriptor.
struct ArraySpec {
  int number;
  std::uint64_t per_cell;
  bool optional;
};
constexpr ArraySpec kToFluid[] = {
    {pb::ParticleToFluid::kVoidageFieldNumber, 1, false},
    {pb::ParticleToFluid::kDragCoefficientFieldNumber, 1, false},
    {pb::ParticleToFluid::kDragCoefficientVelocityFieldNumber, 3, false},
    {pb::ParticleToFluid::kExplicitForceFieldNumber, 3, true},
    {pb::ParticleToFluid::kHeatCoefficientFieldNumber, 1, false},
    {pb::ParticleToFluid::kHeatCoefficientTemperatureFieldNumber, 1, false},
};
constexpr ArraySpec kToParticles[] = {
    {pb::FluidToParticle::kVelocityFieldNumber, 3, false},
    {pb::FluidToParticle::kTemperatureFieldNumber, 1, false},
    {pb::FluidToParticle::kDensityFieldNumber, 1, false},
    {pb::FluidToParticle::kViscosityFieldNumber, 1, false},
    {pb::FluidToParticle::kConductivityFieldNumber, 1, false},
    {pb::FluidToParticle::kHeatCapacityFieldNumber, 1, false},
    {pb::FluidToParticle::kPressureGradientFieldNumber, 3, true},
};

using Doubles = google::protobuf::RepeatedField<double>;

const Doubles& array_of(const pb::ParticleToFluid& m, int number) {
  switch (number) {
    case pb::ParticleToFluid::kVoidageFieldNumber:
      return m.voidage();
    case pb::ParticleToFluid::kDragCoefficientFieldNumber:
      return m.drag_coefficient();
    case pb::ParticleToFluid::kDragCoefficientVelocityFieldNumber:
      return m.drag_coefficient_velocity();
    case pb::ParticleToFluid::kExplicitForceFieldNumber:
      return m.explicit_force();
    case pb::ParticleToFluid::kHeatCoefficientFieldNumber:
      return m.heat_coefficient();
    case pb::ParticleToFluid::kHeatCoefficientTemperatureFieldNumber:
      return m.heat_coefficient_temperature();
    default:
      throw std::logic_error("ParticleToFluid has no array field " + std::to_string(number));
  }
}

const Doubles& array_of(const pb::FluidToParticle& m, int number) {
  switch (number) {
    case pb::FluidToParticle::kVelocityFieldNumber:
      return m.velocity();
    case pb::FluidToParticle::kTemperatureFieldNumber:
      return m.temperature();
    case pb::FluidToParticle::kDensityFieldNumber:
      return m.density();
    case pb::FluidToParticle::kViscosityFieldNumber:
      return m.viscosity();
    case pb::FluidToParticle::kConductivityFieldNumber:
      return m.conductivity();
    case pb::FluidToParticle::kHeatCapacityFieldNumber:
      return m.heat_capacity();
    case pb::FluidToParticle::kPressureGradientFieldNumber:
      return m.pressure_gradient();
    default:
      throw std::logic_error("FluidToParticle has no array field " + std::to_string(number));
  }
}

const char* field_name(const google::protobuf::Descriptor* message, int number) {
  return message->FindFieldByNumber(number)->name().c_str();
}

// `get(number)` gives field `number`'s values (a repeated field or a DoubleArray).
template <std::size_t N, class Get>
void check_step_lengths(const google::protobuf::Descriptor* message, const ArraySpec (&specs)[N],
                        const Get& get, std::uint64_t n) {
  for (const ArraySpec& a : specs) {
    expect_length(message->name().c_str(), field_name(message, a.number),
                  static_cast<int>(get(a.number).size()), cells(a.per_cell, n, a.optional));
  }
}

void check_particle_to_fluid(const pb::ParticleToFluid& m, std::uint64_t n) {
  check_step_lengths(
      pb::ParticleToFluid::descriptor(), kToFluid,
      [&m](int f) -> const Doubles& { return array_of(m, f); }, n);
}

void check_fluid_to_particle(const pb::FluidToParticle& m, std::uint64_t n) {
  check_step_lengths(
      pb::FluidToParticle::descriptor(), kToParticles,
      [&m](int f) -> const Doubles& { return array_of(m, f); }, n);
}

void check_mesh(const pb::MeshDescription& m, std::uint64_t n) {
  if (m.cell_count() != n) {
    throw WireError(ErrorKind::ArrayLength,
                    "MeshDescription.cell_count is " + std::to_string(m.cell_count()) +
                        ", expected " + std::to_string(n) +
                        ": check the mesh against the cell count it announces");
  }
  const char* name = "MeshDescription";
  expect_length(name, "centres", m.centres_size(), cells(3, n));
  expect_length(name, "volumes", m.volumes_size(), cells(1, n));
  expect_length(name, "bounds_min", m.bounds_min_size(), fixed(3));
  expect_length(name, "bounds_max", m.bounds_max_size(), fixed(3));
  expect_length(name, "gravity", m.gravity_size(), fixed(3, true));
  const pb::Lattice& lattice = m.lattice();
  const char* lname = "MeshDescription.lattice";
  expect_length(lname, "origin", lattice.origin_size(), fixed(3));
  expect_length(lname, "spacing", lattice.spacing_size(), fixed(3));
  expect_length(lname, "dimensions", lattice.dimensions_size(), fixed(3));
  // nx ny nz are uint32, so their product fits in 96 bits; check it in two steps to stay in
  // 64 bits: any lattice that big could not be sent anyway (a message is below 2 GiB).
  const std::uint64_t nxny = std::uint64_t{lattice.dimensions(0)} * lattice.dimensions(1);
  const std::uint64_t nz = lattice.dimensions(2);
  if (nz != 0 && nxny > (std::uint64_t{1} << 40) / nz) {
    throw WireError(ErrorKind::ArrayLength,
                    "MeshDescription.lattice.dimensions " + std::to_string(lattice.dimensions(0)) +
                        " x " + std::to_string(lattice.dimensions(1)) + " x " + std::to_string(nz) +
                        " is more voxels than a message can hold: use a " + "coarser lattice");
  }
  expect_length(lname, "cell", lattice.cell_size(), Expected{1, nxny * nz, "voxel", false});
}

std::string peer_label(pb::Role role) {
  switch (role) {
    case pb::ROLE_DEM:
      return "dem peer";
    case pb::ROLE_FLUID:
      return "fluid peer";
    case pb::ROLE_ORCHESTRATOR:
      return "orchestrator";
    default:
      return "peer of unspecified role";
  }
}

std::string or_none(const std::string& s) {
  return s.empty() ? std::string("(none)") : s;
}

// The index of the first NaN or infinity among `n` doubles at `bytes` (any alignment), or n.
// Blocks of 256 are scanned first: x * 0 is 0 for a finite x and NaN otherwise, so the sum
// over the block stays 0 unless one is not finite. Two doubles a vector (SSE2 on x86-64, NEON
// on arm64) and four sums side by side: 8 MB in about 0.1 ms here, against 0.43 ms for the
// test of each value (bench: BM_StepView with check); only the block that has one is searched.
using Pair = double __attribute__((vector_size(16)));
std::size_t first_non_finite(const char* bytes, std::size_t n) {
  constexpr std::size_t kBlock = 256;
  std::size_t start = 0;
  for (; start + kBlock <= n; start += kBlock) {
    Pair s0 = {0.0, 0.0}, s1 = s0, s2 = s0, s3 = s0;
    for (const char* q = bytes + 8 * start; q != bytes + 8 * (start + kBlock); q += 64) {
      Pair x0, x1, x2, x3;
      std::memcpy(&x0, q, sizeof x0);
      std::memcpy(&x1, q + 16, sizeof x1);
      std::memcpy(&x2, q + 32, sizeof x2);
      std::memcpy(&x3, q + 48, sizeof x3);
      s0 += x0 * 0.0;
      s1 += x1 * 0.0;
      s2 += x2 * 0.0;
      s3 += x3 * 0.0;
    }
    const Pair sum = (s0 + s1) + (s2 + s3);
    if (!(sum[0] == 0.0 && sum[1] == 0.0)) break;
  }
  for (std::size_t i = start; i < n; ++i) {
    double v;
    std::memcpy(&v, bytes + 8 * i, sizeof v);
    if (!std::isfinite(v)) return i;
  }
  return n;
}

const char* bytes_of(const Doubles& values) {
  return reinterpret_cast<const char*>(values.data());
}
const char* bytes_of(const DoubleArray& values) {
  return values.bytes();
}

// Throws WireError(NonFinite) at the first NaN or infinity of `values`, naming the message, the
// field, the cell (and the component of a vector), the step and the simulated time.
template <class Values>
void expect_finite(const char* message, const char* field, const Values& values, int per_cell,
                   std::uint64_t step, double time, const char* cause) {
  const auto n = static_cast<std::size_t>(values.size());
  const std::size_t i = first_non_finite(bytes_of(values), n);
  if (i == n) return;
  const double v = values.Get(static_cast<int>(i));
  std::string where = "cell " + std::to_string(i / static_cast<std::size_t>(per_cell));
  if (per_cell == 3) where += std::string(", component ") + "xyz"[i % 3];
  char t[32];
  std::snprintf(t, sizeof t, "%.9g", time);
  const char* value = std::isnan(v) ? "nan" : v > 0 ? "+inf" : "-inf";
  throw WireError(ErrorKind::NonFinite, std::string(message) + "." + field + " holds " + value +
                                            " at " + where + " (step " + std::to_string(step) +
                                            ", t = " + t + " s): " + cause);
}

constexpr const char* kToFluidCause =
    "the DEM sent a value that is not a number; its particles or its exchange sums "
    "diverged (see bedsim-dem's log and `bedsim check` for the time-step limits)";
constexpr const char* kToParticlesCause =
    "the fluid solver sent a value that is not a number; the gas solution diverged "
    "(see the fluid's log and the Courant number in `bedsim check`)";

template <std::size_t N, class Get>
void check_step_finite(const google::protobuf::Descriptor* message, const ArraySpec (&specs)[N],
                       const Get& get, std::uint64_t step, double time, const char* cause) {
  for (const ArraySpec& a : specs) {
    expect_finite(message->name().c_str(), field_name(message, a.number), get(a.number),
                  static_cast<int>(a.per_cell), step, time, cause);
  }
}

void check_finite_particle_to_fluid(const pb::ParticleToFluid& m) {
  check_step_finite(
      pb::ParticleToFluid::descriptor(), kToFluid,
      [&m](int f) -> const Doubles& { return array_of(m, f); }, m.step(), m.time(), kToFluidCause);
}

void check_finite_fluid_to_particle(const pb::FluidToParticle& m) {
  check_step_finite(
      pb::FluidToParticle::descriptor(), kToParticles,
      [&m](int f) -> const Doubles& { return array_of(m, f); }, m.step(), m.time(),
      kToParticlesCause);
}

void check_finite_mesh(const pb::MeshDescription& m) {
  const char* name = "MeshDescription";
  const char* cause = "the fluid's mesh holds a value that is not a number; check the mesh";
  expect_finite(name, "centres", m.centres(), 3, 0, 0.0, cause);
  expect_finite(name, "volumes", m.volumes(), 1, 0, 0.0, cause);
  expect_finite(name, "bounds_min", m.bounds_min(), 3, 0, 0.0, cause);
  expect_finite(name, "bounds_max", m.bounds_max(), 3, 0, 0.0, cause);
  expect_finite(name, "gravity", m.gravity(), 3, 0, 0.0, cause);
  expect_finite("MeshDescription.lattice", "origin", m.lattice().origin(), 3, 0, 0.0, cause);
  expect_finite("MeshDescription.lattice", "spacing", m.lattice().spacing(), 3, 0, 0.0, cause);
}

}  // namespace

void check_finite(const pb::Envelope& envelope) {
  switch (envelope.payload_case()) {
    case pb::Envelope::kParticleToFluid:
      check_finite_particle_to_fluid(envelope.particle_to_fluid());
      break;
    case pb::Envelope::kFluidToParticle:
      check_finite_fluid_to_particle(envelope.fluid_to_particle());
      break;
    case pb::Envelope::kMesh:
      check_finite_mesh(envelope.mesh());
      break;
    default:
      break;  // no arrays of doubles
  }
}

void check_arrays(const pb::Envelope& envelope, std::uint64_t cell_count) {
  check_array_lengths(envelope, cell_count);
  check_finite(envelope);
}

void check_arrays(const EnvelopeView& view, std::uint64_t cell_count) {
  const pb::Envelope& e = view.envelope();
  const auto get = [&view](int f) { return view.array(f); };
  switch (e.payload_case()) {
    case pb::Envelope::kParticleToFluid: {
      const pb::ParticleToFluid& m = e.particle_to_fluid();
      check_step_lengths(pb::ParticleToFluid::descriptor(), kToFluid, get, cell_count);
      check_step_finite(pb::ParticleToFluid::descriptor(), kToFluid, get, m.step(), m.time(),
                        kToFluidCause);
      break;
    }
    case pb::Envelope::kFluidToParticle: {
      const pb::FluidToParticle& m = e.fluid_to_particle();
      check_step_lengths(pb::FluidToParticle::descriptor(), kToParticles, get, cell_count);
      check_step_finite(pb::FluidToParticle::descriptor(), kToParticles, get, m.step(), m.time(),
                        kToParticlesCause);
      break;
    }
    default:
      check_arrays(e, cell_count);  // parsed whole
  }
}

void check_array_lengths(const pb::Envelope& envelope, std::uint64_t cell_count) {
  switch (envelope.payload_case()) {
    case pb::Envelope::kParticleToFluid:
      check_particle_to_fluid(envelope.particle_to_fluid(), cell_count);
      break;
    case pb::Envelope::kFluidToParticle:
      check_fluid_to_particle(envelope.fluid_to_particle(), cell_count);
      break;
    case pb::Envelope::kMesh:
      check_mesh(envelope.mesh(), cell_count);
      break;
    default:
      break;  // no per-cell arrays
  }
}

pb::Error::Code error_code(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::VersionMismatch:
      return pb::Error::CODE_VERSION_MISMATCH;
    case ErrorKind::SchemaMismatch:
      return pb::Error::CODE_SCHEMA_MISMATCH;
    case ErrorKind::CaseMismatch:
      return pb::Error::CODE_CASE_MISMATCH;
    case ErrorKind::Malformed:
    case ErrorKind::ArrayLength:
    case ErrorKind::NonFinite:
    case ErrorKind::Protocol:
      return pb::Error::CODE_BAD_MESSAGE;
    case ErrorKind::Io:
      return pb::Error::CODE_IO;
    default:
      return pb::Error::CODE_INTERNAL;
  }
}

void check_hello(const pb::Hello& theirs, const std::string& our_case_hash,
                 pb::Role expected_role) {
  const std::string who = peer_label(theirs.role());
  if (expected_role != pb::ROLE_UNSPECIFIED && theirs.role() != expected_role) {
    throw WireError(ErrorKind::Protocol,
                    std::string("a peer connected as '") + role_name(expected_role) +
                        "' announces the role '" + role_name(theirs.role()) + "' in its Hello (" +
                        theirs.program() + ", pid " + std::to_string(theirs.pid()) +
                        "): a process started for another role, or not one of this run's");
  }
  if (theirs.protocol_version() != kProtocolVersion) {
    throw WireError(ErrorKind::VersionMismatch,
                    who + " speaks protocol " + std::to_string(theirs.protocol_version()) +
                        ", this build speaks " + std::to_string(kProtocolVersion) +
                        ": rebuild both from the same source (" + who + " reports '" +
                        theirs.software_version() + "', this build is '" + kSoftwareVersion + "')");
  }
  if (theirs.schema_hash() != kSchemaHash) {
    throw WireError(ErrorKind::SchemaMismatch,
                    who + " was built from a coupling.proto with SHA-256 " +
                        or_none(theirs.schema_hash()) + ", this build from " + kSchemaHash +
                        ": rebuild both from the same source");
  }
  if (theirs.case_hash() != our_case_hash) {
    throw WireError(ErrorKind::CaseMismatch,
                    who + " was given a case with SHA-256 " + or_none(theirs.case_hash()) +
                        ", this process has " + or_none(our_case_hash) +
                        ": start both from the same resolved case (the orchestrator passes it "
                        "to every peer)");
  }
}

void fill_hello(pb::Hello& hello, pb::Role role, const std::string& program,
                const std::string& case_hash) {
  hello.Clear();
  hello.set_role(role);
  hello.set_protocol_version(kProtocolVersion);
  hello.set_software_version(kSoftwareVersion);
  hello.set_schema_hash(kSchemaHash);
  hello.set_case_hash(case_hash);
  hello.set_pid(static_cast<std::int64_t>(::getpid()));
  hello.set_program(program);
}

}  // namespace bedsim::wire
