#include "builtin/builtin_settings.hpp"

#include <cmath>

#include <fmt/format.h>

#include "common/box_grid.hpp"

namespace bedsim::fluid {

const std::vector<config::KeySpec>& builtin_keys() {
  static const std::vector<config::KeySpec> keys = {
      {"fluid", "table", "-", "-", "The gas"},
      {"fluid.backend", "string", "-", "-", "(read by bedsim)"},
      {"fluid.builtin", "table", "-", "required for backend builtin",
       "The built-in column gas model (docs/fluid-builtin.md)"},
      {"fluid.builtin.lo", "vector3", "m", "required", "Lower corner of the box grid"},
      {"fluid.builtin.hi", "vector3", "m", "required", "Upper corner of the box grid"},
      {"fluid.builtin.cells", "vector3", "-", "required",
       "Cells along x, y, z (integers); each (x, y) column is one plug flow in +z"},
      {"fluid.builtin.inlet_velocity", "number", "m/s", "required",
       "Superficial inlet velocity, +z (bottom face), > 0"},
      {"fluid.builtin.inlet_temperature", "number", "K", "required", "Inlet gas temperature"},
      {"fluid.builtin.initial_temperature", "number", "K", "inlet_temperature",
       "Gas temperature in every cell at the start"},
      {"fluid.builtin.pressure", "number", "Pa", "101325",
       "Thermodynamic pressure p0 (ideal-gas density; the outlet is at gauge 0)"},
      {"fluid.builtin.gravity", "vector3", "m/s^2", "[0, 0, -9.81]",
       "Gravity on the gas (its z component enters the column's pressure)"},
  };
  return keys;
}

BuiltinSettings read_builtin(const toml::table& root, const std::string& file) {
  auto consumed = std::make_shared<config::Consumed>();
  const config::Reader top = config::Reader::root(root, file, builtin_keys(), consumed);
  const config::Reader fluid = top.table("fluid", true);
  fluid.text("backend", "none");
  const config::Reader r = fluid.table("builtin", true);
  BuiltinSettings s;
  const BoxGrid grid = read_box_grid(r);
  s.lo = grid.lo;
  s.hi = grid.hi;
  s.cells = grid.cells;
  s.inlet_velocity = r.positive("inlet_velocity", r.number("inlet_velocity"));
  s.inlet_temperature = r.positive("inlet_temperature", r.number("inlet_temperature"));
  s.initial_temperature =
      r.positive("initial_temperature", r.number("initial_temperature", s.inlet_temperature));
  s.pressure = r.positive("pressure", r.number("pressure", 101325.0));
  s.gravity = r.vector3("gravity", {0.0, 0.0, -9.81});
  r.finish();
  return s;
}

}  // namespace bedsim::fluid
