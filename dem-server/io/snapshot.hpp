// Particle snapshots: one .vtp per output time (positions and, per particle: id, type,
// velocity, speed, angular velocity, axis, orientation quaternion, semi-axes, temperature,
// heat rate) and a particles.pvd collection beside them that ParaView opens as a time series.
// Glyph the points in ParaView with "axis" as orientation and "semi_axes" as scale to see the
// particles as cylinders.
#pragma once

#include <map>
#include <memory>
#include <string>

#include "engine/engine.hpp"
#include "io/vtk_writer.hpp"

namespace bedsim::dem {

class SnapshotWriter {
 public:
  /// [in] run directory (for messages only; paths given to write() are used as they are).
  explicit SnapshotWriter(std::string run_dir) : run_dir_(std::move(run_dir)) {}
  /// Writes the snapshot to `path` (.vtp) and adds it to the particles.pvd in its directory.
  void write(const Engine& engine, const std::string& path, double time);

 private:
  std::string run_dir_;
  std::map<std::string, std::unique_ptr<PvdCollection>> collections_;
};

/// The arrays of a snapshot (exposed for tests).
std::vector<VtkArray> snapshot_arrays(const Engine& engine);

}  // namespace bedsim::dem
