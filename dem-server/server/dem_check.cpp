#include "server/dem_check.hpp"

#include <fmt/format.h>

#include <cmath>
#include <iostream>

namespace bedsim::dem {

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
    const double k = p.law->k_n;
    const double omega0 = std::sqrt(k / p.m_eff);
    const double zeta = p.law->zeta;
    // Undamped stability limit of velocity Verlet for a linear spring: dt < 2 / omega0.
    const double critical = 2.0 / omega0;
    const double contact_time = M_PI / (omega0 * std::sqrt(std::max(1e-12, 1.0 - zeta * zeta)));
    LimitReport stab;
    stab.name = fmt::format("dem.dt against the critical step ({}, lightest particle '{}')",
                            p.name, lightest);
    stab.key = "dem.dt";
    stab.value = dt;
    stab.limit = critical;
    stab.unit = "s";
    stab.hard = true;
    stab.violated = dt >= critical;
    stab.advice = fmt::format("the explicit integration is unstable above 2 sqrt(m_eff / k_n) = "
                              "{:.3g} s; reduce dem.dt (to {:.3g} s for 20 steps per contact)",
                              critical, contact_time / 20.0);
    out.push_back(stab);
    LimitReport steps;
    steps.name = fmt::format("steps per {} contact", p.name);
    steps.key = "dem.dt";
    steps.value = contact_time / dt;
    steps.limit = 10.0;
    steps.unit = "-";
    steps.hard = false;
    steps.violated = steps.value < steps.limit;
    steps.advice = fmt::format(
        "contact time {:.3g} s; below about 10 steps per contact the restitution and the "
        "contact forces lose accuracy (20 steps keep e within 2 %)", contact_time);
    out.push_back(steps);
  }
  return out;
}

int check_command(const std::string& case_file, bool json) {
  std::vector<std::string> errors;
  std::vector<LimitReport> limits;
  std::string models;
  try {
    const toml::table root = config::load_case(case_file);
    auto consumed = std::make_shared<config::Consumed>();
    const DemCase c = read_dem_case(root, case_file, consumed);
    limits = dem_limits(c);
    for (const LimitReport& l : limits) {
      if (l.hard && l.violated) {
        errors.push_back(fmt::format("{}: key '{}': {} of {:.4g} {} exceeds the limit {:.4g} {}: {}",
                                     case_file, l.key, l.name, l.value, l.unit, l.limit, l.unit,
                                     l.advice));
      }
    }
    const char* radius[] = {"hertz (Eq. 22, equal-volume spheres, real moduli)",
                            "geometric overlap", "zhou-yu-zulli"};
    models = fmt::format("contact radius: {}; particle types: {}; walls: {}",
                         radius[static_cast<int>(c.settings.heat.contact_radius)], c.types.size(),
                         c.walls.size());
    const HeatSettings& h = c.settings.heat;
    models += h.intra_particle == IntraParticle::Lumped
                  ? std::string("; inside particles: lumped (MODEL.md 3; a run warns where the "
                                "Biot number passes 0.1)")
              : h.intra_particle == IntraParticle::Shells
                  ? fmt::format("; inside particles: {} radial shells on the equal-volume sphere",
                                h.shells)
                  : fmt::format("; inside particles: lumped, {} radial shells for a material "
                                "once its Biot number passes 0.1", h.shells);
    const FrozenBedSpec& f = c.frozen_bed;
    if (f.mode == FrozenBedSpec::Mode::Off) {
      models += "; frozen bed: off (full DEM throughout; dem.frozen_bed.mode = \"auto\" freezes "
                "a bed at rest)";
    } else {
      models += fmt::format(
          "; frozen bed: {} (after {} s of coupled run, once every particle is slower than {} "
          "m/s{}: heat only on the contact network, coupling step {} s{})",
          f.mode == FrozenBedSpec::Mode::Auto ? "auto" : "on", f.after, f.max_speed,
          f.mode == FrozenBedSpec::Mode::Auto
              ? fmt::format(" and the gas lifts less than {} of the bed's weight", f.max_lift)
              : std::string(),
          f.dt_cfd,
          f.mode == FrozenBedSpec::Mode::Auto
              ? fmt::format("; thaws above a lift of {}", f.thaw_lift)
              : std::string("; never thaws"));
    }
  } catch (const config::CaseError& e) {
    errors.emplace_back(e.what());
  } catch (const std::exception& e) {
    errors.emplace_back(e.what());
  }
  if (json) {
    std::string s = "{\"ok\": " + std::string(errors.empty() ? "true" : "false") + ", \"errors\": [";
    for (std::size_t i = 0; i < errors.size(); ++i) {
      std::string esc;
      for (char ch : errors[i]) {
        if (ch == '"' || ch == '\\') esc += '\\';
        esc += ch;
      }
      s += (i ? ", \"" : "\"") + esc + "\"";
    }
    s += "], \"limits\": [";
    for (std::size_t i = 0; i < limits.size(); ++i) {
      const LimitReport& l = limits[i];
      s += fmt::format("{}{{\"name\": \"{}\", \"value\": {:.6g}, \"limit\": {:.6g}, \"unit\": "
                       "\"{}\", \"hard\": {}, \"violated\": {}}}",
                       i ? ", " : "", l.name, l.value, l.limit, l.unit, l.hard, l.violated);
    }
    s += "]}";
    std::cout << s << "\n";
  } else {
    if (!models.empty()) std::cout << "DEM models: " << models << "\n";
    for (const LimitReport& l : limits) {
      const char* tag = l.violated ? (l.hard ? "REFUSED" : "WARNING") : "ok";
      std::cout << fmt::format("  [{}] {}: {:.4g} {} (limit {:.4g} {}, margin {:.3g}x)\n", tag,
                               l.name, l.value, l.unit, l.limit, l.unit,
                               l.unit == "-" ? l.value / l.limit : l.limit / l.value);
      if (l.violated) std::cout << "          " << l.advice << "\n";
    }
    for (const std::string& e : errors) std::cerr << "error: " << e << "\n";
  }
  return errors.empty() ? 0 : 2;
}

}  // namespace bedsim::dem
