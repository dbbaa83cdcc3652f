#include "io/limits.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "common/gas_properties.hpp"
#include "coupling/drag.hpp"
#include "heat/conduction.hpp"
#include "heat/convection.hpp"

namespace bedsim::dem {

namespace {

/// Blockiness and aspect ratio the narrow phase's robustness sweep covers.
constexpr double kTestedBlockiness = 40.0;
constexpr double kTestedAspectRatio = 10.0;

std::optional<double> number_at(const toml::table& root, const std::string& path) {
  const auto node = root.at_path(path);
  if (const auto x = node.value<double>()) return *x;
  return std::nullopt;
}

std::optional<Vec3> vector_at(const toml::table& root, const std::string& path) {
  const toml::array* a = root.at_path(path).as_array();
  if (a == nullptr || a->size() != 3) return std::nullopt;
  Vec3 v;
  for (int k = 0; k < 3; ++k) {
    const auto x = (*a)[k].value<double>();
    if (!x) return std::nullopt;
    v[k] = *x;
  }
  return v;
}

// A limit on dem.dt: an upper one on the step itself (s; hard: the explicit integration of a
// contact is unstable at or above it) or a lower one on the steps per contact (advice).
enum class DtBound { CriticalStep, StepsPerContact };
LimitReport dt_limit(DtBound bound, std::string name, double value, double limit,
                     std::string advice) {
  const bool critical = bound == DtBound::CriticalStep;
  LimitReport r;
  r.name = std::move(name);
  r.key = "dem.dt";
  r.value = value;
  r.limit = limit;
  r.unit = critical ? "s" : "-";
  r.hard = critical;
  r.violated = critical ? value >= limit : value < limit;
  r.advice = std::move(advice);
  return r;
}

// The largest (s x n)^T I^-1 (s x n) over the surface, 1/(kg m^2) x m^2 = 1/kg: how much a
// contact's rotation at its lever arm adds to its compliance, 1 / m. A normal force at the
// surface point s with normal n (the support point of n) turns the particle about its centre
// with the lever s x n; the point then moves along n as if the mass were 1 / (1 / m + that).
// Zero for spheres (n through the centre); for the paper's 2 x 2 x 6 mm cylinder 2.8 / m, a
// side touched at its end (lever c about a crosswise axis). The normals of one octant (the
// shapes are symmetric about their body planes), 64 x 64 of them, and around the largest
// again at a 64th of the spacing.
double lever_compliance(const Shape& shape, double density) {
  const Vec3 inv_I = (density * shape.inertia_per_density()).cwiseInverse();
  auto at = [&](double theta, double phi) {
    const Vec3 n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
    const Vec3 l = shape.support(n).cross(n);
    return l.cwiseProduct(l).dot(inv_I);
  };
  constexpr int kGrid = 64;
  const double h = 0.5 * M_PI / kGrid;
  double best = 0.0, best_theta = 0.0, best_phi = 0.0;
  for (int i = 0; i <= kGrid; ++i) {
    for (int j = 0; j <= kGrid; ++j) {
      const double v = at(i * h, j * h);
      if (v > best) {
        best = v;
        best_theta = i * h;
        best_phi = j * h;
      }
    }
  }
  const double center_theta = best_theta, center_phi = best_phi;
  for (int i = -kGrid; i <= kGrid; ++i) {
    for (int j = -kGrid; j <= kGrid; ++j) {
      best = std::max(best, at(center_theta + i * h / kGrid, center_phi + j * h / kGrid));
    }
  }
  return best;
}

}  // namespace

std::string format_limit(const LimitReport& l, bool forced) {
  const char* tag = l.violated ? (l.hard ? (forced ? "FORCED" : "REFUSED") : "WARNING") : "ok";
  // Lower limits (steps per contact, cells per slab) are reported as value / limit.
  const bool lower = l.unit == "-";
  const std::string unit = l.unit.empty() || l.unit == "-" ? std::string() : " " + l.unit;
  return fmt::format("[{}] {}: {:.4g}{} (limit {:.4g}{}, margin {:.3g}x)", tag, l.name, l.value,
                     unit, l.limit, unit, lower ? l.value / l.limit : l.limit / l.value);
}

double speed_bound(const DemCase& c, const std::optional<CouplingScene>& scene) {
  double v_in = 0.0;
  for (const InsertionSpec& ins : c.insertions) v_in = std::max(v_in, ins.velocity.norm());
  const Vec3& g = c.settings.gravity;
  const double gn = g.norm();
  const double H = gn > 0.0 ? std::abs((c.settings.domain_hi - c.settings.domain_lo).dot(g) / gn) : 0.0;
  const double u_gas = scene ? scene->velocity / kPackedVoidage : 0.0;
  return 3.0 * (v_in + std::sqrt(2.0 * gn * H) + u_gas) + 1.0;
}

namespace {

/// Air at the scene's inlet (MODEL.md section 4).
struct Air {
  double rho, mu, k, Pr;
  explicit Air(const CouplingScene& s)
      : rho(fluid::ideal_gas_density(s.pressure, s.temperature)),
        mu(fluid::air_viscosity(s.temperature)),
        k(fluid::air_conductivity(s.temperature)),
        Pr(fluid::air_viscosity(s.temperature) * fluid::air_heat_capacity(s.temperature) /
           fluid::air_conductivity(s.temperature)) {}
};

constexpr double kStefanBoltzmann = 5.670374419e-8;  // W/(m^2 K^4), CODATA 2018
constexpr double kCoordination = 6.0;  // contacts per particle in a random packing (about 6)

}  // namespace

double packed_lift_ratio(const DemCase& c, const ParticleType& t, const CouplingScene& s) {
  const Air air(s);
  const Shape& shape = t.shape;
  const double d = shape.equivalent_diameter();
  const double slip = s.velocity / kPackedVoidage;
  double drag = 0.0;
  const Vec3 axes[3] = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};
  for (const Vec3& n : axes) {
    const double A = c.coupling.drag_area == DragReferenceArea::Projected ? shape.projected_area(n)
                                                                          : 0.25 * M_PI * d * d;
    drag += drag_beta(air.rho, air.mu, kPackedVoidage, slip, d, shape.sphericity(),
                      shape.crosswise_sphericity(n), A) * slip / 3.0;
  }
  const double g = c.settings.gravity.norm();
  const double weight = (c.materials[t.material].density - air.rho) * shape.volume() * g;
  return weight > 0.0 ? drag / weight : 1e300;
}

std::vector<std::string> mechanism_estimates(const DemCase& c, const CouplingScene& s,
                                             std::vector<LimitReport>* limits) {
  std::vector<std::string> out;
  const Air air(s);
  const double g = c.settings.gravity.norm();
  const Material* wall = nullptr;
  for (const Wall& w : c.walls) {
    if (w.thermal == WallThermal::Isothermal && w.material < c.materials.size()) {
      wall = &c.materials[w.material];
    }
  }
  for (const ParticleType& t : c.types) {
    const Shape& shape = t.shape;
    const Material& m = c.materials[t.material];
    const double d = shape.equivalent_diameter(), A = shape.surface_area();
    const double Re = air.rho * d * s.velocity / air.mu;
    const double h = nusselt(c.coupling.nusselt, Re, air.Pr, shape.sphericity(),
                             shape.crosswise_sphericity(Vec3::UnitX()), kPackedVoidage) *
                     air.k / d;
    // Conduction under the particle's own weight (the bottom of a bed bears more: the
    // conductance grows as F^(1/3)), the DEM overlap that of the linear spring.
    const double F = m.density * shape.volume() * g;
    const double r = 0.5 * d;
    const double R_pp = contact_radius(c.settings.heat.contact_radius, r, r, 2.0 * m.compliance(), F,
                                       F / c.settings.particle_particle.k_n);
    const double G_pp = conduction_factor(m.conductivity, m.conductivity) * R_pp;
    const double T_p = c.insertions.empty() ? s.temperature : c.insertions.front().temperature;
    const double T_m = 0.5 * (s.temperature + T_p);
    const double h_rad = 4.0 * m.emissivity * kStefanBoltzmann * T_m * T_m * T_m;
    std::string walls;
    if (wall != nullptr) {
      const double R_pw = contact_radius(c.settings.heat.contact_radius, r, 0.0,
                                         m.compliance() + wall->compliance(), F,
                                         F / c.settings.particle_wall.k_n);
      walls = fmt::format(", one isothermal-wall contact {:.3g} W/K (R_c {:.3g} um)",
                          conduction_factor(m.conductivity, wall->conductivity) * R_pw, 1e6 * R_pw);
    }
    out.push_back(fmt::format(
        "heat paths of a particle '{}' at rest in the packed bed (estimates): convection h A = "
        "{:.3g} W/K (h = {:.3g} W/(m^2 K), Re = {:.3g}); {} particle contacts {:.3g} W/K (R_c "
        "{:.3g} um each under its own weight, heat.contact_radius){}; radiation, neglected "
        "(MODEL.md 3), 4 sigma eps T^3 A = {:.3g} W/K at {:.4g} K ({:.1f} % of convection); "
        "frictional heating not modelled (nothing slides in a bed at rest)",
        t.name, h * A, h, Re, kCoordination, kCoordination * G_pp, 1e6 * R_pp, walls, h_rad * A,
        T_m, 100.0 * h_rad / h));
    if (limits != nullptr && h > 0.0) {
      limits->push_back(LimitReport{
          fmt::format("radiation against convection, particles '{}' (radiation is neglected)",
                      t.name),
          fmt::format("materials.{}.emissivity", m.name), h_rad / h, 0.1, "", false,
          h_rad / h > 0.1,
          fmt::format("4 sigma eps T^3 = {:.3g} W/(m^2 K) at {:.4g} K against h = {:.3g} W/(m^2 "
                      "K): above 10 % the bed's heating is understated by about that share, "
                      "more between particles, where the gas moves less",
                      h_rad, T_m, h)});
    }
    const double lift = packed_lift_ratio(c, t, s);
    out.push_back(fmt::format(
        "gas lift on a packed bed of '{}': drag / (weight - buoyancy) = {:.3g} at {:.3g} m/s "
        "superficial ({}); the frozen bed (dem.frozen_bed) needs it below its max_lift",
        t.name, lift, s.velocity,
        lift < 1.0 ? "the bed stays fixed" : "the bed fluidizes"));
  }
  return out;
}

std::vector<LimitReport> shape_limits(const DemCase& c) {
  std::vector<LimitReport> out;
  for (const ParticleType& t : c.types) {
    const ShapeParams& p = t.shape.params();
    const double blockiness = std::max(p.s1, p.s2);
    LimitReport b;
    b.name = fmt::format("blockiness of particles '{}' against the contact solver's tested range",
                         t.name);
    b.key = fmt::format("particles.{}.{}", t.name, p.s1 >= p.s2 ? "s1" : "s2");
    b.value = blockiness;
    b.limit = kTestedBlockiness;
    b.unit = "";
    b.violated = blockiness > kTestedBlockiness;
    b.advice = fmt::format(
        "the narrow phase was swept over 1e5 poses for s1, s2 up to {} (Newton, homotopy, "
        "fallback; tests/dem/contact_robustness_test.cpp); sharper edges make the contact normal "
        "and overlap converge more slowly and are untested: expect more fallback solves",
        kTestedBlockiness);
    out.push_back(b);
    LimitReport a;
    a.name = fmt::format("aspect ratio of particles '{}' against the contact solver's tested range",
                         t.name);
    a.key = fmt::format("particles.{}.c", t.name);
    a.value = std::max({p.a, p.b, p.c}) / std::min({p.a, p.b, p.c});
    a.limit = kTestedAspectRatio;
    a.unit = "";
    a.violated = a.value > kTestedAspectRatio;
    a.advice = fmt::format(
        "the robustness sweep covers aspect ratios 1 to {}; longer particles have overlaps that "
        "are small against their length, where the midway-point Newton solve is least robust",
        kTestedAspectRatio);
    out.push_back(a);
  }
  return out;
}

std::optional<CouplingScene> coupling_scene_from_case(const toml::table& root) {
  const auto backend = root.at_path("fluid.backend").value<std::string>();
  if (!backend || (*backend != "openfoam" && *backend != "builtin" && *backend != "prescribed")) {
    return std::nullopt;
  }
  CouplingScene s;
  s.backend = *backend;
  const std::string base = "fluid." + *backend + ".";
  s.pressure = number_at(root, base + "pressure").value_or(101325.0);
  if (*backend == "prescribed") {
    const auto u = vector_at(root, base + "velocity");
    const auto T = number_at(root, base + "temperature");
    if (!T) return std::nullopt;
    s.velocity = u ? u->norm() : 0.0;
    if (const toml::array* table = root.at_path(base + "table.velocity_z").as_array()) {
      for (const toml::node& x : *table) s.velocity = std::max(s.velocity, std::abs(x.value_or(0.0)));
    }
    s.temperature = *T;
  } else {
    const auto u = number_at(root, base + "inlet_velocity");
    const auto T = number_at(root, base + "inlet_temperature");
    if (!u || !T) return std::nullopt;
    s.velocity = *u;
    s.temperature = *T;
  }
  if (!(s.temperature > 0.0 && s.pressure > 0.0 && std::isfinite(s.velocity))) return std::nullopt;
  s.courant_limited = *backend == "openfoam";
  if (*backend == "openfoam") {
    s.mesh_source = "the OpenFOAM mesh";
    return s;
  }
  const auto lo = vector_at(root, base + "lo"), hi = vector_at(root, base + "hi");
  const toml::array* cells = root.at_path(base + "cells").as_array();
  if (lo && hi && cells != nullptr && cells->size() == 3) {
    double v = 1.0;
    for (int k = 0; k < 3; ++k) {
      const auto n = (*cells)[k].value<std::int64_t>();
      if (!n || *n <= 0) return s;
      v *= ((*hi)[k] - (*lo)[k]) / static_cast<double>(*n);
    }
    if (v > 0.0) {
      s.min_cell_volume = v;
      s.mesh_source = fmt::format("the box grid {}cells", base);
    }
  }
  return s;
}

std::vector<LimitReport> coupling_limits(const DemCase& c, const CouplingScene& s,
                                         std::vector<std::string>* notes) {
  std::vector<LimitReport> out;
  const auto note = [notes](const std::string& text) {
    if (notes != nullptr) notes->push_back(text);
  };
  const double T = s.temperature;
  const Air air(s);
  const double rho = air.rho, mu = air.mu, k_f = air.k, Pr = air.Pr;
  // The densest state: particles at rest in a packed bed, the gas at U / eps between them.
  const double eps = kPackedVoidage;
  const double slip = s.velocity / eps;
  const double cell = s.min_cell_volume > 0.0 ? std::cbrt(s.min_cell_volume) : 0.0;

  double tau_min = 1e300, tau_gas = 1e300;
  std::string tau_type;
  std::vector<double> h_max(c.materials.size(), 0.0);
  std::vector<std::string> h_type(c.materials.size());
  double slab_ratio = 0.0;
  std::string slab_type;
  for (const ParticleType& t : c.types) {
    const Shape& shape = t.shape;
    const double m = c.materials[t.material].density * shape.volume();
    const double d = shape.equivalent_diameter();
    const double phi = shape.sphericity();
    const double Re = rho * d * eps * slip / mu;
    // The particle's orientation is not known before the run: the body axes bracket it.
    const Vec3 axes[3] = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};
    for (const Vec3& n : axes) {
      const double phi_perp = shape.crosswise_sphericity(n);
      const double A = c.coupling.drag_area == DragReferenceArea::Projected
                           ? shape.projected_area(n)
                           : 0.25 * M_PI * d * d;
      const double beta = drag_beta(rho, mu, eps, slip, d, phi, phi_perp, A);
      if (c.coupling.drag && m / beta < tau_min) {
        tau_min = m / beta;
        tau_type = t.name;
      }
      // The gas of a packed cell against the drag of its particles: K = beta (1 - eps) / V_p.
      if (c.coupling.drag) {
        tau_gas = std::min(tau_gas, eps * rho * shape.volume() / (beta * (1.0 - eps)));
      }
      const double h = nusselt(c.coupling.nusselt, Re, Pr, phi, phi_perp, eps) * k_f / d;
      if (h > h_max[t.material]) {
        h_max[t.material] = h;
        h_type[t.material] = t.name;
      }
    }
    double largest = 0.0;
    for (const SubParticle& sp : shape.subparticles(t.subparticles)) {
      largest = std::max(largest, sp.volume_fraction);
    }
    const double ratio = largest * shape.volume() / std::max(s.min_cell_volume, 1e-300);
    if (s.min_cell_volume > 0.0 && ratio > slab_ratio) {
      slab_ratio = ratio;
      slab_type = t.name;
    }
  }
  const std::string stream = fmt::format(
      "{:.3g} m/s superficial air at {:.4g} K through a packed bed (voidage {})", s.velocity, T,
      eps);

  if (c.coupling.drag && tau_min < 1e300) {
    const double dt = c.settings.dt;
    const bool explicit_drag = c.settings.drag_scheme == DragScheme::Explicit;
    LimitReport hard;
    hard.name = fmt::format(
        "dem.dt against the particle momentum response time ({} drag, particles '{}')",
        explicit_drag ? "explicit" : "semi-implicit", tau_type);
    hard.key = "dem.dt";
    hard.value = dt;
    hard.limit = 2.0 * tau_min;
    hard.unit = "s";
    hard.hard = true;
    hard.violated = dt >= hard.limit;
    hard.advice = fmt::format(
        "the drag beta (u - v) enters the particle velocity explicitly in each DEM step, which "
        "multiplies the slip by (1 - dt / tau_p) per step: unstable above 2 tau_p; tau_p = m / "
        "beta = {:.3g} s for {}; reduce dem.dt below {:.3g} s, or coupling.drag_scheme = "
        "\"semi-implicit\"",
        tau_min, stream, 0.2 * tau_min);
    if (explicit_drag) {
      out.push_back(hard);
    } else {
      note(fmt::format("semi-implicit drag (coupling.drag_scheme): stable at any dem.dt; the "
                       "explicit one would need dem.dt < 2 tau_p = {:.3g} s",
                       2.0 * tau_min));
    }
    LimitReport steps;
    steps.name = fmt::format("DEM steps per particle response time (particles '{}')", tau_type);
    steps.key = "dem.dt";
    steps.value = tau_min / dt;
    steps.limit = 5.0;
    steps.unit = "-";
    steps.violated = steps.value < steps.limit;
    steps.advice = fmt::format(
        "tau_p = {:.3g} s; with fewer than 5 steps per tau_p the explicit relaxation of the slip "
        "is more than 10 % off per step (stable, but the drag history is inaccurate)",
        tau_min);
    out.push_back(steps);
    LimitReport lag;
    lag.name = fmt::format(
        "coupling.dt_cfd against the particle momentum response time (particles '{}')", tau_type);
    lag.key = "coupling.dt_cfd";
    lag.value = c.coupling.dt_cfd;
    lag.limit = tau_min;
    lag.unit = "s";
    lag.violated = c.coupling.dt_cfd > tau_min;
    lag.advice = fmt::format(
        "the particles see the gas velocity of the last coupling step; above tau_p = {:.3g} s "
        "they settle to it within one step, before the gas feels them, so the momentum "
        "exchange lags by a step (stable here: the gas takes the drag semi-implicitly)",
        tau_min);
    out.push_back(lag);
    if (s.backend != "prescribed") note(fmt::format(
        "gas drag response time in a packed cell eps rho / K = {:.3g} s ({}): an explicit drag "
        "in the gas would diverge above coupling.dt_cfd = {:.3g} s; {} takes K u implicitly, "
        "stable at any dt_cfd",
        tau_gas, stream, 2.0 * tau_gas, s.backend == "openfoam" ? "bedsimFoam" : "the gas"));
  }

  if (s.min_cell_volume > 0.0 && slab_ratio > 0.0) {
    // Each sub-particle counts whole in the cell of its centroid: one more or less moves that
    // cell's voidage by V_s / V_c, and one larger than the cell makes its voidage negative
    // wherever it sits alone. Between the two, packing can still gather more solid than a cell
    // holds (centroids of long sub-particles bunched in one cell): the run's voidage watch
    // stops such a run and names the cell.
    const std::string key = fmt::format("particles.{}.subparticles", slab_type);
    out.push_back(LimitReport{
        fmt::format("largest sub-particle of '{}' against the smallest fluid cell (voidage, Eq. 7)",
                    slab_type),
        key, slab_ratio, 1.0, "", true, slab_ratio >= 1.0,
        fmt::format("a sub-particle larger than the cell gives it a negative voidage wherever it "
                    "sits; use more sub-particles or coarser cells (cells from {})",
                    s.mesh_source)});
    out.push_back(LimitReport{
        fmt::format("voidage step of one sub-particle of '{}' in the smallest fluid cell", slab_type),
        key, slab_ratio, 0.02, "", false, slab_ratio > 0.02,
        fmt::format("a sub-particle crossing a cell face moves that cell's voidage by V_sub / "
                    "V_cell = {:.3g}; above 0.02 (5 % of a packed voidage of 0.4, about 18 % of the "
                    "Ergun drag, which goes as (1 - eps) / eps^3) the drag and the pressure "
                    "flicker from step to step; more sub-particles ({}) or coarser cells smooth it",
                    slab_ratio, key)});
  } else if (!s.mesh_source.empty()) {
    note("sub-particles against the cells" +
         std::string(s.courant_limited ? " and the gas Courant number" : "") +
         ": checked by bedsim-dem on " + s.mesh_source + " when it arrives at run start");
  }

  if (s.courant_limited && cell > 0.0) {
    const auto courant = [&](double dt_cfd, const char* key, const char* what) {
      LimitReport co;
      co.name = fmt::format("gas Courant number (U / eps) dt / dx in the packed bed, {}", what);
      co.key = key;
      co.value = slip * dt_cfd / cell;
      co.limit = 1.0;
      co.unit = "";
      co.violated = co.value > 1.0 + 1e-9;  // dt_cfd chosen at Co = 1 is not past it by round-off
      co.advice = fmt::format(
          "bedsimFoam's PISO loop is accurate and robust below Co = 1 (measured on the fixed bed: "
          "Co = 1 runs, Co = 10 fails in the pressure solver); dx = V_min^(1/3) = {:.3g} m of {}; "
          "reduce {} below {:.3g} s",
          cell, s.mesh_source, key, cell / slip);
      out.push_back(co);
    };
    courant(c.coupling.dt_cfd, "coupling.dt_cfd", "coupling step");
    if (c.frozen_bed.mode != FrozenBedSpec::Mode::Off) {
      courant(c.frozen_bed.dt_cfd, "dem.frozen_bed.dt_cfd", "frozen-bed coupling step");
    }
  }

  const HeatSettings& heat = c.settings.heat;
  for (std::size_t m = 0; m < c.materials.size(); ++m) {
    if (h_type[m].empty() || !heat.enabled) continue;
    const ParticleType* type = nullptr;
    for (const ParticleType& t : c.types) {
      if (t.name == h_type[m]) type = &t;
    }
    const double bi = h_max[m] * type->shape.equivalent_diameter() / c.materials[m].conductivity;
    if (heat.intra_particle == IntraParticle::Lumped) {
      LimitReport b;
      b.name = fmt::format("Biot number of material '{}' (lumped temperature, particles '{}')",
                           c.materials[m].name, h_type[m]);
      b.key = "heat.intra_particle";
      b.value = bi;
      b.limit = 0.1;
      b.unit = "";
      b.violated = bi > 0.1;
      b.advice = fmt::format(
          "Bi = h d_p / k_p with h = {:.3g} W/(m^2 K) for {}: above 0.1 a particle's inside lags "
          "its surface and the lumped model overstates the core's heating; heat.intra_particle = "
          "\"auto\" (or \"shells\") resolves it",
          h_max[m], stream);
      out.push_back(b);
    } else {
      note(fmt::format(
          "Biot number of material '{}' about {:.3g} (h = {:.3g} W/(m^2 K) for {}): {}",
          c.materials[m].name, bi, h_max[m], stream,
          heat.intra_particle == IntraParticle::Shells
              ? std::string("radial shells throughout")
              : bi > 0.1 ? std::string("radial shells will switch on once the run's Biot number "
                                       "passes 0.1")
                         : std::string("lumped (below 0.1) unless the run's Biot number passes 0.1")));
    }
  }
  return out;
}

std::vector<LimitReport> dem_limits(const DemCase& c) {
  std::vector<LimitReport> out;
  double m_min = 1e300;
  std::string lightest;
  for (const ParticleType& t : c.types) {
    const double m = c.materials[t.material].density * t.shape.volume();
    if (m < m_min) {
      m_min = m;
      lightest = t.name;
    }
  }
  // Multi-sphere clumps side by side (or lying on a wall) touch through up to one spring per
  // sphere, in parallel: N k_n, and sqrt(N) times the damping ratio.
  int springs = 1;
  for (const ParticleType& t : c.types) springs = std::max(springs, t.clump.count);
  const double dt = c.settings.dt;
  struct Pairing {
    const char* name;
    const ContactLaw* law;
    double m_eff;
  };
  const Pairing pairings[] = {{"particle-particle", &c.settings.particle_particle, 0.5 * m_min},
                              {"particle-wall", &c.settings.particle_wall, m_min}};
  for (const Pairing& p : pairings) {
    if (std::string(p.name) == "particle-wall" && c.walls.empty()) continue;
    const double k = springs * p.law->k_n;
    const double omega0 = std::sqrt(k / p.m_eff);
    const double zeta = std::min(0.999, std::sqrt(static_cast<double>(springs)) * p.law->zeta);
    const std::string clumps =
        springs > 1 ? fmt::format(", {} sphere springs in parallel", springs) : std::string();
    // Undamped stability limit of velocity Verlet for a linear spring: dt < 2 / omega0.
    const double critical = 2.0 / omega0;
    const double contact_time = M_PI / (omega0 * std::sqrt(std::max(1e-12, 1.0 - zeta * zeta)));
    out.push_back(dt_limit(DtBound::CriticalStep,
        fmt::format("dem.dt against the critical step ({}, lightest particle '{}'{})", p.name,
                    lightest, clumps),
        dt, critical,
        fmt::format("the explicit integration is unstable above 2 sqrt(m_eff / k_n) = {:.3g} s; "
                    "reduce dem.dt (to {:.3g} s for 20 steps per contact)",
                    critical, contact_time / 20.0)));
    out.push_back(dt_limit(DtBound::StepsPerContact,
        fmt::format("steps per {} contact{}", p.name, clumps), contact_time / dt, 10.0,
        fmt::format("contact time {:.3g} s; below about 10 steps per contact the restitution and "
                    "the contact forces lose accuracy (20 steps keep e within 2 %)",
                    contact_time)));
  }
  // The same contacts where they turn the particle (an elongated particle touched at its end):
  // the stiffest mode of a contact is k_n over 1 / (1/m + lever compliance) per particle, and
  // it is what the six-step oscillation of pellets resting on pellets in the poured fluidized
  // bed is (omega dt = 1.05 at dt = 4e-5 s; docs/contact.md, "Known limits"). Reported where
  // the turning adds more than 10 % to some type's compliance (not for spheres).
  double w_max = 0.0, w_trans = 0.0;
  std::string turned;
  for (const ParticleType& t : c.types) {
    const double density = c.materials[t.material].density;
    const double m = density * t.shape.volume();
    const double w = 1.0 / m + lever_compliance(t.shape, density);
    if (w > 1.1 / m && w > w_max) {
      w_max = w;
      w_trans = 1.0 / m;
      turned = t.name;
    }
  }
  if (w_max > 0.0) {
    for (const Pairing& p : pairings) {
      if (std::string(p.name) == "particle-wall" && c.walls.empty()) continue;
      // Two particles alike both turn: their compliances add (a wall's is zero).
      const double w = std::string(p.name) == "particle-wall" ? w_max : 2.0 * w_max;
      const double omega = std::sqrt(springs * p.law->k_n * w);
      const double critical = 2.0 / omega;
      const double contact_time = M_PI / omega;
      out.push_back(dt_limit(DtBound::CriticalStep,
          fmt::format("dem.dt against the critical step of a {} contact turning '{}' at its "
                      "lever arm", p.name, turned),
          dt, critical,
          fmt::format("a contact at the end of an elongated particle turns it, and moves as if "
                      "the particle's mass were {:.3g} of what it is; the explicit integration "
                      "is unstable above 2 / omega = {:.3g} s; reduce dem.dt (to {:.3g} s for 10 "
                      "steps per contact)", w_trans / w_max, critical, contact_time / 10.0)));
      // The limit lies between what the poured fluidized bed showed at its two steps: 4.2
      // (dt = 4e-5 s, pellets resting on pellets kept rocking at six steps per period) and 8.5
      // (2e-5 s, the same damped within 2 ms).
      out.push_back(dt_limit(DtBound::StepsPerContact,
          fmt::format("steps per {} contact turning '{}' at its lever arm", p.name, turned),
          contact_time / dt, 6.0,
          fmt::format("contact time {:.3g} s in the mode where the contact turns the particle; "
                      "at 4.2 steps per contact pellets resting on others in a poured bed kept "
                      "rocking at six steps per period and the bed did not settle, at 8.5 they "
                      "came to rest (docs/stability.md)", contact_time)));
    }
  }
  return out;
}

}  // namespace bedsim::dem
