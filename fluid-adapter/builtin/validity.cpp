#include "builtin/validity.hpp"

#include <cmath>
#include <optional>

#include <fmt/format.h>

#include "common/gas_properties.hpp"

namespace bedsim::fluid {

double superellipsoid_volume(double a, double b, double c, double s1, double s2) {
  return a * b * c * (2.0 / s1) * (2.0 / s2) * std::beta(1.0 / s2, 1.0 / s2) *
         std::beta(1.0 / s1, 2.0 / s1 + 1.0);
}

double wen_yu_minimum_fluidization(double d, double rho_p, double rho_g, double mu, double g) {
  const double Ar = d * d * d * rho_g * (rho_p - rho_g) * g / (mu * mu);
  const double Re_mf = std::sqrt(33.7 * 33.7 + 0.0408 * Ar) - 33.7;
  return Re_mf * mu / (rho_g * d);
}

namespace {

constexpr double kPi = 3.14159265358979323846;

std::optional<double> raw_number(const toml::node_view<const toml::node>& v) {
  if (const auto x = v.value<double>()) return *x;
  return std::nullopt;
}

}  // namespace

ValidityReport validity_report(const BuiltinSettings& s, const toml::table& root) {
  ValidityReport r;
  const auto line = [&r](const std::string& text) {
    r.text += text + "\n";
    if (text.rfind("WARNING", 0) == 0) ++r.warnings;
  };
  const double T = s.inlet_temperature;
  const double rho = ideal_gas_density(s.pressure, T);
  const double mu = air_viscosity(T);
  const double k = air_conductivity(T);
  const double cp = air_heat_capacity(T);
  const double dz = s.spacing(2);
  const double U = s.inlet_velocity;
  const double g = std::sqrt(s.gravity[0] * s.gravity[0] + s.gravity[1] * s.gravity[1] +
                             s.gravity[2] * s.gravity[2]);

  line(
      fmt::format("bedsim-fluid (builtin): a column model on {} x {} x {} cells of {:.4g} x {:.4g} "
                  "x {:.4g} mm; "
                  "each of the {} (x, y) columns is an independent 1-D plug flow in +z",
                  s.cells[0], s.cells[1], s.cells[2], 1e3 * s.spacing(0), 1e3 * s.spacing(1),
                  1e3 * dz, s.cells[0] * s.cells[1]));
  line(
      fmt::format("  inlet: {} m/s superficial at {} K, p0 = {} Pa (rho = {:.4g} kg/m^3, G = "
                  "{:.4g} kg/(m^2 s)); "
                  "gas initially at {} K; air properties of MODEL.md section 4",
                  U, T, s.pressure, rho, rho * U, s.initial_temperature));
  line(
      "  mass: quasi-steady (G constant along a column); momentum: steady model B, "
      "0 = -dp/dz + eps rho g_z - Kd u + KdU_z + Fexp_z, outlet at gauge 0; energy: transient, "
      "implicit upwind in z, no gas conduction (docs/fluid-builtin.md)");
  line(
      "  NOTE the columns are independent: no lateral flow redistribution, so channeling along "
      "the walls or a voidage that varies across the columns does not move gas from one column "
      "to another (use fluid.backend = \"openfoam\" where that matters)");

  // Conduction along z against convection over one cell (interstitial u = U/eps >= U; the
  // voidage cancels, eps rho cp u dT/dz against eps k d2T/dz2).
  const double alpha = k / (rho * cp);
  const double peclet = U * dz / alpha;
  line(
      fmt::format("  cell Peclet number u dz / alpha >= {:.3g} (alpha = {:.3g} m^2/s at the inlet; "
                  "u = U/eps in the bed is larger): gas conduction is {} over a cell",
                  peclet, alpha, peclet >= 10.0 ? "negligible" : "NOT negligible"));
  if (peclet < 10.0) {
    line(
        fmt::format("WARNING: cell Peclet number {:.3g} < 10: gas conduction along z, which the "
                    "column model leaves out, is not small against convection: the model is not "
                    "valid here (slow flow or coarse cells); use openfoam",
                    peclet));
  }
  const double sound = std::sqrt(1.4 * kGasConstant * T / kMolarMassAir);
  line(
      fmt::format("  Mach number {:.2g} (low-Mach density rho(T, p0); valid while the pressure "
                  "drop dp_inlet_outlet stays << p0)",
                  U / sound));
  if (const auto dt = raw_number(root.at_path("coupling.dt_cfd"))) {
    line(
        fmt::format("  Courant number U dt / dz = {:.3g} at coupling.dt_cfd = {} s (implicit: "
                    "stable at any Courant number; u = U/eps in the bed raises it by 1/eps)",
                    U * *dt / dz, *dt));
  }

  // Fluidization: Wen & Yu (1966) with the equal-volume sphere of each particle type.
  const toml::table* particles = root["particles"].as_table();
  int checked = 0;
  if (particles != nullptr) {
    for (const auto& [name_key, node] : *particles) {
      const std::string name(name_key.str());
      const toml::table* table = node.as_table();
      if (table == nullptr) continue;
      const toml::table& pv = *table;
      const auto count = pv["count"].value<std::int64_t>();
      if (count && *count == 0) continue;
      const auto material = pv["material"].value<std::string>();
      const auto a = raw_number(pv["a"]), b = raw_number(pv["b"]), c = raw_number(pv["c"]);
      const double s1 = raw_number(pv["s1"]).value_or(2.0), s2 = raw_number(pv["s2"]).value_or(2.0);
      std::optional<double> rho_p;
      if (material) rho_p = raw_number(root.at_path("materials." + *material + ".density"));
      if (!a || !b || !c || !rho_p ||
          !(*a > 0.0 && *b > 0.0 && *c > 0.0 && s1 >= 2.0 && s2 >= 2.0)) {
        line(
            fmt::format("  particles.{}: its size or material density is missing or out of range "
                        "(bedsim-dem checks them); its fluidization is not checked here",
                        name));
        continue;
      }
      ++checked;
      const double V = superellipsoid_volume(*a, *b, *c, s1, s2);
      const double d = std::cbrt(6.0 * V / kPi);
      const double U_mf = wen_yu_minimum_fluidization(d, *rho_p, rho, mu, g);
      line(
          fmt::format("  particles.{}: equal-volume diameter {:.4g} mm, density {} kg/m^3: "
                      "U_mf = {:.4g} m/s (Wen & Yu 1966, gas at {} K); U_in / U_mf = {:.2f}",
                      name, 1e3 * d, *rho_p, U_mf, T, U / U_mf));
      if (U > U_mf) {
        line(fmt::format(
            "WARNING: the inlet velocity {} m/s exceeds the minimum fluidization velocity {:.3g} "
            "m/s "
            "of particles.{}: the bed fluidizes (bubbles, lateral mixing of gas and solids), so "
            "the "
            "independent plug-flow columns of bedsim-fluid are not valid; use fluid.backend = "
            "\"openfoam\"",
            U, U_mf, name));
      }
    }
  }
  if (checked == 0)
    line("  no particle type to check against fluidization (no [particles.*] with count > 0)");
  return r;
}

}  // namespace bedsim::fluid
