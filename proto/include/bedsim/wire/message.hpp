// Helpers around the Envelope: naming payloads, checking versions and array lengths.
#pragma once

#include <cstdint>
#include <string>

#include "bedsim/proto/coupling.pb.h"
#include "bedsim/wire/error.hpp"

namespace bedsim::wire {

namespace pb = ::bedsim::coupling::v1;

/// The protocol version this build speaks (coupling.proto, PROTOCOL_VERSION_CURRENT).
inline constexpr std::uint32_t kProtocolVersion = pb::PROTOCOL_VERSION_CURRENT;

/// "dem", "fluid", "orchestrator" (also the ZeroMQ routing id of each peer).
const char* role_name(pb::Role role);
/// Inverse of role_name; ROLE_UNSPECIFIED for anything else.
pb::Role role_from_name(const std::string& name);
/// Name of the payload case, e.g. "particle_to_fluid", "none" when unset.
const char* payload_name(const pb::Envelope& envelope);

/// Throws WireError(ArrayLength) naming the message, the field, its length and the expected
/// length if any array of a ParticleToFluid / FluidToParticle / MeshDescription does not hold
/// exactly the values the cell count requires (optional arrays may also be empty).
void check_array_lengths(const pb::Envelope& envelope, std::uint64_t cell_count);

/// Throws WireError(NonFinite) at the first NaN or infinity in the arrays of a
/// ParticleToFluid / FluidToParticle / MeshDescription, naming the message, the field, the
/// cell (and component), the step and the time. The diagnostics maps are not checked here
/// (the orchestrator watches them at outputs).
void check_finite(const pb::Envelope& envelope);

/// check_array_lengths, then check_finite: what every receiver runs on a step or mesh message.
void check_arrays(const pb::Envelope& envelope, std::uint64_t cell_count);

/// Throws WireError(VersionMismatch / SchemaMismatch / CaseMismatch) if a Hello does not
/// match ours; the message names both values and which side is which. With `expected_role`
/// (the role the sender connected as: its routing id at the hub, the orchestrator at a peer),
/// a Hello announcing another role is Protocol.
void check_hello(const pb::Hello& theirs, const std::string& our_case_hash,
                 pb::Role expected_role = pb::ROLE_UNSPECIFIED);

/// The Error code a peer sends for a wire failure of this kind (a version, schema or case
/// mismatch by name; a malformed, wrongly sized or out-of-order message: CODE_BAD_MESSAGE;
/// I/O: CODE_IO; anything else: CODE_INTERNAL).
pb::Error::Code error_code(ErrorKind kind);

/// Fills a Hello for this build.
void fill_hello(pb::Hello& hello, pb::Role role, const std::string& program,
                const std::string& case_hash);

/// SHA-256 (hex, lower case) of a byte string, e.g. of the resolved case text.
std::string sha256_hex(const std::string& bytes);

}  // namespace bedsim::wire
