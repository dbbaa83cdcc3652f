// DEM checkpoints: the complete engine state (Engine::State) in one binary file, written
// atomically (temporary file, fsync, rename) and checked on reading (magic, format version,
// the case hash it belongs to, sizes, and an FNV-1a checksum over everything before it), so a
// torn or foreign file is refused with a message instead of being half-loaded.
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>

#include "engine/engine.hpp"

namespace bedsim::dem {

class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr std::uint32_t kCheckpointFormat = 4;

/// Named scalars stored beside the engine state (e.g. the server's coupling step counter).
using CheckpointExtras = std::map<std::string, double>;

/// Writes the state. [in] case_hash: the resolved case's hash, checked on load.
void write_checkpoint(const std::string& path, const Engine::State& state,
                      const CheckpointExtras& extras, const std::string& case_hash);

/// Reads a state; throws CheckpointError naming the file and what is wrong (missing, torn,
/// checksum, other format version, other case).
Engine::State read_checkpoint(const std::string& path, const std::string& case_hash,
                              CheckpointExtras& extras);

}  // namespace bedsim::dem
