#include "server/dem_check.hpp"

#include <fmt/format.h>

#include <iostream>
#include <memory>

namespace bedsim::dem {

int check_command(const std::string& case_file, bool json, bool force) {
  std::vector<std::string> errors;
  std::vector<LimitReport> limits;
  std::string models;
  std::vector<std::string> notes;
  try {
    const toml::table root = config::load_case(case_file);
    auto consumed = std::make_shared<config::Consumed>();
    const DemCase c = read_dem_case(root, case_file, consumed);
    limits = dem_limits(c);
    for (LimitReport& l : shape_limits(c)) limits.push_back(std::move(l));
    if (const std::optional<CouplingScene> scene = coupling_scene_from_case(root)) {
      for (LimitReport& l : coupling_limits(c, *scene, &notes)) limits.push_back(std::move(l));
      for (std::string& n : mechanism_estimates(c, *scene, &limits)) notes.push_back(std::move(n));
    }
    for (const LimitReport& l : limits) {
      if (l.hard && l.violated && !force) {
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
    for (const ParticleType& t : c.types) {
      if (!t.clump.active()) continue;
      models += fmt::format("; contact geometry of '{}': multi-sphere, {} sphere{} of radius {:.4g} "
                            "mm on the axis (mass, drag and heat of the shape; docs/dem.md)",
                            t.name, t.clump.count, t.clump.count == 1 ? "" : "s",
                            1e3 * t.clump.radius);
    }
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
      std::cout << "  " << format_limit(l, force) << "\n";
      if (l.violated) std::cout << "          " << l.advice << "\n";
    }
    for (const std::string& n : notes) std::cout << "  note: " << n << "\n";
    for (const std::string& e : errors) std::cerr << "error: " << e << "\n";
  }
  return errors.empty() ? 0 : 2;
}

}  // namespace bedsim::dem
