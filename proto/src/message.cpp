// Envelope helpers: role and payload names, the array-length contract of the step and mesh
// messages (coupling.proto), and the handshake checks (DESIGN.md, "Wire protocol").
#include "bedsim/wire/message.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <unistd.h>

#include "bedsim/proto/schema_hash.hpp"
#include "bedsim/wire/error.hpp"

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

void check_particle_to_fluid(const pb::ParticleToFluid& m, std::uint64_t n) {
  const char* name = "ParticleToFluid";
  expect_length(name, "voidage", m.voidage_size(), cells(1, n));
  expect_length(name, "drag_coefficient", m.drag_coefficient_size(), cells(1, n));
  expect_length(name, "drag_coefficient_velocity", m.drag_coefficient_velocity_size(), cells(3, n));
  expect_length(name, "explicit_force", m.explicit_force_size(), cells(3, n, true));
  expect_length(name, "heat_coefficient", m.heat_coefficient_size(), cells(1, n));
  expect_length(name, "heat_coefficient_temperature", m.heat_coefficient_temperature_size(),
                cells(1, n));
}

void check_fluid_to_particle(const pb::FluidToParticle& m, std::uint64_t n) {
  const char* name = "FluidToParticle";
  expect_length(name, "velocity", m.velocity_size(), cells(3, n));
  expect_length(name, "temperature", m.temperature_size(), cells(1, n));
  expect_length(name, "density", m.density_size(), cells(1, n));
  expect_length(name, "viscosity", m.viscosity_size(), cells(1, n));
  expect_length(name, "conductivity", m.conductivity_size(), cells(1, n));
  expect_length(name, "heat_capacity", m.heat_capacity_size(), cells(1, n));
  expect_length(name, "pressure_gradient", m.pressure_gradient_size(), cells(3, n, true));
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

// Throws WireError(NonFinite) at the first NaN or infinity of `values`, naming the message, the
// field, the cell (and the component of a vector), the step and the simulated time.
template <class Values>
void expect_finite(const char* message, const char* field, const Values& values, int per_cell,
                   std::uint64_t step, double time, const char* cause) {
  const int n = values.size();
  for (int i = 0; i < n; ++i) {
    const double v = values.Get(i);
    if (std::isfinite(v)) continue;
    std::string where = "cell " + std::to_string(i / per_cell);
    if (per_cell == 3) where += std::string(", component ") + "xyz"[i % 3];
    char t[32];
    std::snprintf(t, sizeof t, "%.9g", time);
    const char* value = std::isnan(v) ? "nan" : v > 0 ? "+inf" : "-inf";
    throw WireError(ErrorKind::NonFinite, std::string(message) + "." + field + " holds " + value +
                                              " at " + where + " (step " + std::to_string(step) +
                                              ", t = " + t + " s): " + cause);
  }
}

void check_finite_particle_to_fluid(const pb::ParticleToFluid& m) {
  const char* name = "ParticleToFluid";
  const char* cause =
      "the DEM sent a value that is not a number; its particles or its exchange sums "
      "diverged (see bedsim-dem's log and `bedsim check` for the time-step limits)";
  const std::uint64_t s = m.step();
  const double t = m.time();
  expect_finite(name, "voidage", m.voidage(), 1, s, t, cause);
  expect_finite(name, "drag_coefficient", m.drag_coefficient(), 1, s, t, cause);
  expect_finite(name, "drag_coefficient_velocity", m.drag_coefficient_velocity(), 3, s, t, cause);
  expect_finite(name, "explicit_force", m.explicit_force(), 3, s, t, cause);
  expect_finite(name, "heat_coefficient", m.heat_coefficient(), 1, s, t, cause);
  expect_finite(name, "heat_coefficient_temperature", m.heat_coefficient_temperature(), 1, s, t,
                cause);
}

void check_finite_fluid_to_particle(const pb::FluidToParticle& m) {
  const char* name = "FluidToParticle";
  const char* cause =
      "the fluid solver sent a value that is not a number; the gas solution diverged "
      "(see the fluid's log and the Courant number in `bedsim check`)";
  const std::uint64_t s = m.step();
  const double t = m.time();
  expect_finite(name, "velocity", m.velocity(), 3, s, t, cause);
  expect_finite(name, "temperature", m.temperature(), 1, s, t, cause);
  expect_finite(name, "density", m.density(), 1, s, t, cause);
  expect_finite(name, "viscosity", m.viscosity(), 1, s, t, cause);
  expect_finite(name, "conductivity", m.conductivity(), 1, s, t, cause);
  expect_finite(name, "heat_capacity", m.heat_capacity(), 1, s, t, cause);
  expect_finite(name, "pressure_gradient", m.pressure_gradient(), 3, s, t, cause);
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
