#include "prescribed/prescribed_gas.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "common/box_grid.hpp"
#include "common/gas_properties.hpp"

namespace bedsim::fluid {

const std::vector<config::KeySpec>& prescribed_keys() {
  static const std::vector<config::KeySpec> keys = {
      {"fluid", "table", "-", "-", "The gas"},
      {"fluid.backend", "string", "-", "-", "(read by bedsim)"},
      {"fluid.prescribed", "table", "-", "required for backend prescribed", "A given gas state"},
      {"fluid.prescribed.lo", "vector3", "m", "required", "Lower corner of the box mesh"},
      {"fluid.prescribed.hi", "vector3", "m", "required", "Upper corner of the box mesh"},
      {"fluid.prescribed.cells", "vector3", "-", "[1, 1, 1]", "Cells along x, y, z (integers)"},
      {"fluid.prescribed.velocity", "vector3", "m/s", "[0, 0, 0]", "Interstitial gas velocity"},
      {"fluid.prescribed.temperature", "number", "K", "required", "Gas temperature"},
      {"fluid.prescribed.pressure", "number", "Pa", "101325", "Pressure (ideal-gas density)"},
      {"fluid.prescribed.properties", "string", "-", "\"air\"",
       "\"air\" (MODEL.md polynomials at the temperature) or \"constant\""},
      {"fluid.prescribed.density", "number", "kg/m^3", "required if constant", "Gas density"},
      {"fluid.prescribed.viscosity", "number", "Pa s", "required if constant", "Dynamic viscosity"},
      {"fluid.prescribed.conductivity", "number", "W/(m K)", "required if constant", "Conductivity"},
      {"fluid.prescribed.heat_capacity", "number", "J/(kg K)", "required if constant", "c_p"},
      {"fluid.prescribed.table", "table", "-", "none", "A state tabulated in time (linear)"},
      {"fluid.prescribed.table.time", "array", "s", "required", "Times, increasing"},
      {"fluid.prescribed.table.velocity_z", "array", "m/s", "velocity", "Vertical velocity at each time"},
      {"fluid.prescribed.table.temperature", "array", "K", "temperature", "Temperature at each time"},
  };
  return keys;
}

namespace {
double interpolate(const std::vector<double>& t, const std::vector<double>& v, double x) {
  if (x <= t.front()) return v.front();
  if (x >= t.back()) return v.back();
  const auto it = std::upper_bound(t.begin(), t.end(), x);
  const std::size_t i = static_cast<std::size_t>(it - t.begin());
  const double w = (x - t[i - 1]) / (t[i] - t[i - 1]);
  return v[i - 1] + w * (v[i] - v[i - 1]);
}
}  // namespace

void PrescribedGas::at(double t, std::array<double, 3>& u, double& T, double& rho, double& mu,
                       double& k, double& cp) const {
  u = velocity;
  T = temperature;
  if (!table_time.empty()) {
    if (!table_velocity_z.empty()) u[2] = interpolate(table_time, table_velocity_z, t);
    if (!table_temperature.empty()) T = interpolate(table_time, table_temperature, t);
  }
  if (air) {
    rho = ideal_gas_density(pressure, T);
    mu = air_viscosity(T);
    k = air_conductivity(T);
    cp = air_heat_capacity(T);
  } else {
    rho = density;
    mu = viscosity;
    k = conductivity;
    cp = heat_capacity;
  }
}

PrescribedGas read_prescribed(const toml::table& root, const std::string& file) {
  auto consumed = std::make_shared<config::Consumed>();
  const config::Reader top = config::Reader::root(root, file, prescribed_keys(), consumed);
  const config::Reader fluid = top.table("fluid", true);
  fluid.text("backend", "none");
  const config::Reader r = fluid.table("prescribed", true);
  PrescribedGas g;
  const BoxGrid grid = read_box_grid(r, std::array<double, 3>{1.0, 1.0, 1.0});
  g.lo = grid.lo;
  g.hi = grid.hi;
  g.cells = grid.cells;
  g.velocity = r.vector3("velocity", {0.0, 0.0, 0.0});
  g.temperature = r.positive("temperature", r.number("temperature"));
  g.pressure = r.positive("pressure", r.number("pressure", 101325.0));
  g.air = r.choice("properties", "air", {"air", "constant"}) == "air";
  if (!g.air) {
    g.density = r.positive("density", r.number("density"));
    g.viscosity = r.positive("viscosity", r.number("viscosity"));
    g.conductivity = r.positive("conductivity", r.number("conductivity"));
    g.heat_capacity = r.positive("heat_capacity", r.number("heat_capacity"));
  }
  if (r.has("table")) {
    const config::Reader t = r.table("table");
    g.table_time = t.numbers("time");
    for (std::size_t i = 1; i < g.table_time.size(); ++i) {
      if (!(g.table_time[i] > g.table_time[i - 1])) t.fail("time", "times must increase");
    }
    if (g.table_time.empty()) t.fail("time", "expected at least one time");
    if (t.has("velocity_z")) g.table_velocity_z = t.numbers("velocity_z");
    if (t.has("temperature")) g.table_temperature = t.numbers("temperature");
    if (!g.table_velocity_z.empty() && g.table_velocity_z.size() != g.table_time.size()) {
      t.fail("velocity_z", fmt::format("expected {} values (one per time)", g.table_time.size()));
    }
    if (!g.table_temperature.empty() && g.table_temperature.size() != g.table_time.size()) {
      t.fail("temperature", fmt::format("expected {} values (one per time)", g.table_time.size()));
    }
  }
  r.finish();
  return g;
}

}  // namespace bedsim::fluid
