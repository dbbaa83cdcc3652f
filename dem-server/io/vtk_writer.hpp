// Particle snapshots for ParaView: VTK XML PolyData (.vtp) with one vertex per particle and
// its data as point arrays, binary (raw appended, little endian, UInt64 headers), and a
// ParaView collection (.pvd) listing the snapshots with their times.
// Files are written to a temporary name and renamed, so a reader never sees half a file.
#pragma once

#include <string>
#include <vector>

#include "engine/math.hpp"

namespace bedsim::dem {

/// One point array: `components` values per point, point-major.
struct VtkArray {
  std::string name;
  int components = 1;
  std::vector<double> values;
};

/// Writes points and arrays to `path` (.vtp). Throws std::runtime_error naming the path on an
/// I/O failure.
void write_vtp(const std::string& path, const std::vector<Vec3>& points,
               const std::vector<VtkArray>& arrays);

/// A .pvd collection file: add() a snapshot, then the file is rewritten (atomically).
class PvdCollection {
 public:
  explicit PvdCollection(std::string path) : path_(std::move(path)) {}
  /// [in] time (s), file relative to the .pvd's directory.
  void add(double time, const std::string& file);
  /// Re-reads an existing collection (on resume), keeping entries up to time `until`.
  void load(double until);

 private:
  void write() const;
  std::string path_;
  std::vector<std::pair<double, std::string>> entries_;
};

/// Writes `text` to `path` via a temporary file and rename; throws on failure.
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace bedsim::dem
