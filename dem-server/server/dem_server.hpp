// bedsim-dem as a server: the DEM side of the coupling protocol (docs/protocol.md).
//
// Sequence, as seen from the DEM:
//   connect -> Hello to the hub, the hub's Hello back (versions, schema and case hashes)
//   <- MeshDescription (from the fluid; cell_count 0 for a DEM-only run) -> Ack or Error
//   fresh run: insert particles, settle the bed if asked (Progress messages meanwhile),
//              -> ParticleToFluid(0): voidage of the initial bed, zero exchange
//   resumed:   load the checkpoint (the state of a DEM waiting for FluidToParticle(k))
//   loop:
//     <- FluidToParticle(k): gas at particles (sub-particle weights), dt_cfd/dt DEM steps,
//        exchange fields of that interval -> ParticleToFluid(k+1)
//     <- Control OUTPUT (series quantities in the Ack, a snapshot if a path is given),
//        CHECKPOINT (state to <path>/dem.state), STOP -> Ack
#pragma once

#include <memory>
#include <string>

namespace bedsim::dem {

struct ServeOptions {
  std::string endpoint;
  std::string case_file;
  std::string case_hash;  // of the resolved case, compared at the handshake
  std::string output_dir;
  std::string resume_from;  // a checkpoint file, or empty for a fresh run
  // Non-empty: resume_from is another run's checkpoint, of this case hash (bedsim run --from):
  // its particles start this case, the contact history afresh (Engine::start_from).
  std::string start_hash;
  double start_time = 0.0;  // s: the simulated time of that checkpoint (its conductor's)
  int threads = 1;
  int heartbeat_interval_ms = 1000;
  int heartbeat_timeout_ms = 10000;
  int step_timeout_ms = 600000;  // the longest wait for the next message
  bool force_limits = false;     // hard coupling limits at run start are warnings
};

/// Runs the server until STOP (returns 0) or an error (returns a non-zero exit status after
/// telling the hub, when it is reachable, what went wrong).
int serve(const ServeOptions& options);

}  // namespace bedsim::dem
