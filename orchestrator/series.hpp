// series.csv: one row per output time. The documented columns come first in a fixed order
// (docs/outputs.md), then every other DEM quantity in name order, then the fluid's quantities
// prefixed "fluid_". The header is fixed by the first row; a value missing later is left empty.
#pragma once

#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace bedsim::orch {

class SeriesWriter {
 public:
  /// Opens (creates) path; on resume, keeps the first `keep_rows` rows and the header.
  SeriesWriter(std::string path, std::size_t keep_rows, bool resume);

  /// Appends a row. [in] time (s), coupling step, the DEM's and the fluid's values.
  void add(double time, std::uint64_t step, const std::map<std::string, double>& dem,
           const std::map<std::string, double>& fluid);
  std::size_t rows() const { return rows_; }

  /// The documented leading columns.
  static const std::vector<std::string>& leading_columns();

 private:
  std::string path_;
  std::vector<std::string> columns_;
  std::size_t rows_ = 0;
  std::ofstream out_;
};

}  // namespace bedsim::orch
