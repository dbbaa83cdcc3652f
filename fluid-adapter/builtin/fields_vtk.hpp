// The gas fields of bedsim-fluid as a legacy-VTK file (STRUCTURED_POINTS, ASCII, cell data:
// eps, U, T, p, rho), one file per output; ParaView opens it and groups the numbered files of a
// run into a time series.
#pragma once

#include <string>

#include "builtin/column_gas.hpp"

namespace bedsim::fluid {

/// Writes `gas`'s fields of its last step to `directory`/fluid_<step>.vtk (the directory is
/// created if needed) and returns the file's path. Throws std::runtime_error naming the file.
std::string write_fields_vtk(const ColumnGas& gas, const std::string& directory);

}  // namespace bedsim::fluid
