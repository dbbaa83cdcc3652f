// The numerical limits of a case (docs/stability.md): each the case's value against the limit,
// hard (refused) or advice (warned). `bedsim-dem check` reports them before a run; the server
// reports the coupling limits again on the mesh the fluid sends at run start.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "io/case_config.hpp"

namespace bedsim::dem {

/// Voidage of a packed bed of the cylinders and spheres bedsim is made for (random packing,
/// 0.36-0.45 measured for spheres and short cylinders; Zou & Yu, Powder Technol. 88 (1996) 71).
/// The coupling limits take the gas and the particles at this voidage as the densest state.
inline constexpr double kPackedVoidage = 0.4;

/// One limit: the case's value against the limit, with its margin (limit / value for upper
/// limits) and whether it is a hard limit (refused) or advice (warned).
struct LimitReport {
  std::string name;
  std::string key;  // the case key the limit is about, e.g. "dem.dt"
  double value = 0.0;
  double limit = 0.0;
  std::string unit;
  bool hard = false;
  bool violated = false;
  std::string advice;
};

/// The limits of a DEM case: time step against the critical step and the contact time of the
/// lightest particle and stiffest contact (particle-particle, particle-wall); steps per contact.
std::vector<LimitReport> dem_limits(const DemCase& c);

/// Shapes against the range the contact solver's robustness sweep covers (blockiness s1, s2 up
/// to 40, aspect ratio up to 10: tests/dem/contact_robustness_test.cpp); advice, not refusal.
std::vector<LimitReport> shape_limits(const DemCase& c);

/// What a coupled run's gas and mesh look like to the coupling limits. From the case file where
/// the fluid backend's mesh is a box grid (builtin, prescribed); from the mesh the fluid sends
/// at run start otherwise (OpenFOAM: min_cell_volume stays 0 at check time).
struct CouplingScene {
  std::string backend;             // "openfoam", "builtin", "prescribed"
  std::string mesh_source;         // where min_cell_volume comes from, for the report
  double min_cell_volume = 0.0;    // m^3; 0: not known yet
  double velocity = 0.0;           // superficial gas speed at the inlet, m/s
  double temperature = 0.0;        // inlet gas temperature, K
  double pressure = 101325.0;      // Pa
  bool courant_limited = false;    // the gas solver needs Co < 1 (bedsimFoam's PISO)
};

/// The scene of a case's fluid sections, or nothing for fluid.backend = "none" or a section the
/// fluid backend will refuse anyway (its own check names the key).
std::optional<CouplingScene> coupling_scene_from_case(const toml::table& root);

/// The limits of the particle-gas coupling (docs/stability.md): dem.dt against the particle
/// momentum response time (the drag is explicit in the particle velocity), coupling.dt_cfd
/// against it, the largest sub-particle against the smallest cell (voidage), the gas Courant
/// number (OpenFOAM), the Biot number (lumped model). `notes` receives what is not a limit
/// (the gas's own drag response time, which its semi-implicit drag makes harmless).
std::vector<LimitReport> coupling_limits(const DemCase& c, const CouplingScene& s,
                                         std::vector<std::string>* notes = nullptr);

/// What each heat path and the gas lift amount to for the case (docs/stability.md, "Models per
/// scene"), per particle type at rest in a packed bed in the case's stream: convection h A,
/// particle-particle and particle-wall conduction (Eq. 19-22 under the particle's own weight),
/// radiation (neglected, MODEL.md 3) as 4 sigma eps T^3 A, and the gas lift (drag over the
/// weight less buoyancy). Lines for the report; `limits` receives the advice that radiation is
/// not negligible (above 10 % of convection).
std::vector<std::string> mechanism_estimates(const DemCase& c, const CouplingScene& s,
                                             std::vector<LimitReport>* limits = nullptr);

/// The gas lift on a packed bed of particles of type t (drag over weight less buoyancy, the
/// body axes' mean) in the scene's stream at voidage kPackedVoidage: about 1 at minimum
/// fluidization.
double packed_lift_ratio(const DemCase& c, const ParticleType& t, const CouplingScene& s);

/// The one-line text of a limit, as `check` prints it (forced: a violated hard limit is
/// tagged FORCED instead of REFUSED).
std::string format_limit(const LimitReport& l, bool forced = false);

/// The speed no particle of the case can reach without the integration going unstable
/// (docs/stability.md, "Watches"): 3 (v_in + sqrt(2 |g| H) + U_gas / eps_packed) + 1 m/s, with
/// v_in the fastest insertion velocity, H the DEM domain's extent along gravity and U_gas the
/// scene's gas speed (0 without gas). Contacts only dissipate, a fall through the domain and
/// the drag towards the gas speed are the only sources; 3 covers a light particle struck by a
/// heavy one (twice the striker's speed at most, elastic).
double speed_bound(const DemCase& c, const std::optional<CouplingScene>& scene);

}  // namespace bedsim::dem
