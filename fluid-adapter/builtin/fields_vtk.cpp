#include "builtin/fields_vtk.hpp"

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

#include <fmt/format.h>

#include "common/gas_properties.hpp"

namespace bedsim::fluid {

std::string write_fields_vtk(const ColumnGas& gas, const std::string& directory) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(directory, ec);
  std::string path =
      (fs::path(directory) / fmt::format("fluid_{:08d}.vtk", gas.last_step())).string();
  const BuiltinSettings& s = gas.settings();
  const std::size_t n = gas.cell_count();
  std::string text;
  text.reserve(n * 140 + 512);
  // Legacy VTK: the points of STRUCTURED_POINTS are the cell corners, so the cells are the
  // grid's, in its order (x fastest, then y, then z).
  text += fmt::format(
      "# vtk DataFile Version 3.0\nbedsim-fluid gas fields, step {}, time {:.17g} s\nASCII\n"
      "DATASET STRUCTURED_POINTS\nDIMENSIONS {} {} {}\nORIGIN {:.17g} {:.17g} {:.17g}\n"
      "SPACING {:.17g} {:.17g} {:.17g}\nCELL_DATA {}\n",
      gas.last_step(), gas.last_time(), s.cells[0] + 1, s.cells[1] + 1, s.cells[2] + 1, s.lo[0],
      s.lo[1], s.lo[2], s.spacing(0), s.spacing(1), s.spacing(2), n);
  const auto scalars = [&](const char* name, const auto& value) {
    text += fmt::format("SCALARS {} double 1\nLOOKUP_TABLE default\n", name);
    for (std::size_t c = 0; c < n; ++c) text += fmt::format("{:.17g}\n", value(c));
  };
  scalars("eps", [&](std::size_t c) { return gas.voidage()[c]; });
  text += "VECTORS U double\n";
  for (std::size_t c = 0; c < n; ++c) text += fmt::format("0 0 {:.17g}\n", gas.velocity_z()[c]);
  scalars("T", [&](std::size_t c) { return gas.temperature()[c]; });
  scalars("p", [&](std::size_t c) { return gas.pressure()[c]; });
  scalars("rho",
          [&](std::size_t c) { return ideal_gas_density(s.pressure, gas.temperature()[c]); });
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) throw std::runtime_error(fmt::format("cannot write the gas fields to {}", path));
  return path;
}

}  // namespace bedsim::fluid
