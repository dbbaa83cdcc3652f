#include "io/case_config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace bedsim::dem {

using config::KeySpec;
using config::Reader;

const std::vector<KeySpec>& dem_keys() {
  static const std::vector<KeySpec> keys = {
      {"materials", "table", "-", "required", "Solid materials, one table [materials.<name>] each"},
      {"materials.<name>", "table", "-", "-", "A material"},
      {"materials.<name>.density", "number", "kg/m^3", "required", "Density"},
      {"materials.<name>.youngs_modulus", "number", "Pa", "required",
       "Real Young's modulus (Hertz contact radius, MODEL.md Eq. 22)"},
      {"materials.<name>.poisson_ratio", "number", "-", "required", "Poisson ratio, in [0, 0.5)"},
      {"materials.<name>.heat_capacity", "number", "J/(kg K)", "required", "Specific heat c_p"},
      {"materials.<name>.conductivity", "number", "W/(m K)", "required", "Thermal conductivity k"},
      {"materials.<name>.emissivity", "number", "-", "0", "Emissivity (recorded; radiation is not modelled)"},
      {"particles", "table", "-", "required", "Particle types, one table [particles.<name>] each"},
      {"particles.<name>", "table", "-", "-", "A particle type"},
      {"particles.<name>.material", "string", "-", "required", "Name of its material"},
      {"particles.<name>.a", "number", "m", "required", "Semi-axis along body x (MODEL.md Eq. 1)"},
      {"particles.<name>.b", "number", "m", "required", "Semi-axis along body y"},
      {"particles.<name>.c", "number", "m", "required", "Semi-axis along body z (the cylinder axis)"},
      {"particles.<name>.s1", "number", "-", "2", "Axial blockiness s1 (>= 2; 20 for the paper's cylinders)"},
      {"particles.<name>.s2", "number", "-", "2", "Cross-section blockiness s2 (>= 2)"},
      {"particles.<name>.subparticles", "integer", "-", "5",
       "Slabs along the axis whose volumes go to the cells holding their centroids (MODEL.md Eq. 7)"},
      {"particles.<name>.contact_model", "string", "-", "\"superellipsoid\"",
       "Contact geometry: \"superellipsoid\" (the shape itself) or \"multisphere\" (`spheres` "
       "glued spheres on the axis; mass, drag and heat stay the shape's; docs/dem.md)"},
      {"particles.<name>.spheres", "integer", "-", "required for multisphere",
       "Spheres of the multi-sphere clump: 1 (the equal-volume sphere) or 2 to 200 of radius a on "
       "the axis, the end spheres touching the ends"},
      {"particles.<name>.count", "integer", "-", "0", "How many particles of this type to insert"},
      {"particles.<name>.initial_temperature", "number", "K", "293.15", "Temperature at insertion"},
      {"particles.<name>.insertion", "table", "-", "required if count > 0", "Insertion region"},
      {"particles.<name>.insertion.region", "string", "-", "\"box\"", "\"box\" or \"cylinder\""},
      {"particles.<name>.insertion.lo", "vector3", "m", "required for a box", "Lower corner of the box"},
      {"particles.<name>.insertion.hi", "vector3", "m", "required for a box", "Upper corner of the box"},
      {"particles.<name>.insertion.centre", "vector3", "m", "[0, 0, 0]", "Cylinder: a point of its vertical axis"},
      {"particles.<name>.insertion.radius", "number", "m", "required for a cylinder", "Cylinder radius"},
      {"particles.<name>.insertion.z_min", "number", "m", "required for a cylinder", "Cylinder: lowest z"},
      {"particles.<name>.insertion.z_max", "number", "m", "required for a cylinder", "Cylinder: highest z"},
      {"particles.<name>.insertion.velocity", "vector3", "m/s", "[0, 0, 0]", "Initial velocity"},
      {"particles.<name>.insertion.seed", "integer", "-", "1", "Random seed (positions, orientations)"},
      {"particles.<name>.insertion.axis", "vector3", "-", "random",
       "Give every particle this axis direction instead of a random orientation"},
      {"walls", "table", "-", "none", "Rigid walls, one table [walls.<name>] each"},
      {"walls.<name>", "table", "-", "-", "A wall"},
      {"walls.<name>.kind", "string", "-", "\"plane\"", "\"plane\" or \"cylinder\" (particles inside)"},
      {"walls.<name>.point", "vector3", "m", "required", "A point of the plane, or of the cylinder axis"},
      {"walls.<name>.normal", "vector3", "-", "required for a plane", "Plane normal, pointing into the domain"},
      {"walls.<name>.axis", "vector3", "-", "[0, 0, 1]", "Cylinder axis direction"},
      {"walls.<name>.radius", "number", "m", "required for a cylinder", "Cylinder radius"},
      {"walls.<name>.thermal", "string", "-", "\"adiabatic\"", "\"adiabatic\" or \"isothermal\""},
      {"walls.<name>.temperature", "number", "K", "required if isothermal", "Wall temperature"},
      {"walls.<name>.material", "string", "-", "the first material", "Wall material (conduction)"},
      {"dem", "table", "-", "required", "DEM numerics"},
      {"dem.dt", "number", "s", "required", "DEM time step"},
      {"dem.gravity", "vector3", "m/s^2", "[0, 0, -9.81]", "Gravity"},
      {"dem.skin", "number", "m", "a tenth of the smallest semi-axis", "Verlet skin of the neighbour list"},
      {"dem.sort_interval", "integer", "steps", "1000",
       "DEM steps between spatial sorts of the particles (memory order follows the bed; 0: never; "
       "docs/dem.md)"},
      {"dem.sort_min_particles", "integer", "-", "512", "Beds with fewer particles are never sorted"},
      {"dem.contact_tolerance", "number", "-", "1e-6",
       "Contact solver: the midway Newton accepts a point when the normals' mismatch and the "
       "potentials' difference / L are below this (docs/contact.md, Tolerances)"},
      {"dem.contact_overlap_tolerance", "number", "-", "1e-8",
       "Contact solver: ... and the overlap error it predicts is below this times L (the smallest "
       "semi-axis of the pair)"},
      {"dem.contact_hold_steps", "integer", "steps", "16",
       "Held contacts: a touching contact with a unique point is taken from the last solve for at "
       "most this many steps while the pair has barely moved relative to itself (0: solve at every "
       "step; docs/contact.md, Held contacts)"},
      {"dem.contact_hold_tilt", "number", "rad", "2e-6",
       "Held contacts: ... while the two bodies' copies of the contact normal differ by at most "
       "this angle (the held normal, their bisector, is then within half of it of the true one)"},
      {"dem.domain_lo", "vector3", "m", "required", "Lower corner of the DEM domain (grid box; outside = escaped)"},
      {"dem.domain_hi", "vector3", "m", "required", "Upper corner of the DEM domain"},
      {"dem.particle_particle", "table", "-", "required", "Particle-particle contact law"},
      {"dem.particle_particle.k_n", "number", "N/m", "required", "Normal spring stiffness"},
      {"dem.particle_particle.k_t", "number", "N/m", "required", "Tangential spring stiffness"},
      {"dem.particle_particle.restitution", "number", "-", "required", "Coefficient of restitution e, in (0, 1]"},
      {"dem.particle_particle.friction", "number", "-", "required", "Coulomb friction coefficient"},
      {"dem.frozen_bed", "table", "-", "mode \"off\"",
       "Freeze a bed at rest: heat only on its contact network (docs/heat.md, Frozen bed)"},
      {"dem.frozen_bed.mode", "string", "-", "\"off\"",
       "\"off\", \"auto\" (freeze when at rest and the gas lifts less than max_lift of the "
       "weight; thaw above thaw_lift) or \"on\" (freeze at `after`, never thaw)"},
      {"dem.frozen_bed.after", "number", "s", "0.05", "Coupled time of full DEM before the bed may freeze"},
      {"dem.frozen_bed.max_speed", "number", "m/s", "settle.max_speed", "Freeze only when every particle is slower"},
      {"dem.frozen_bed.max_lift", "number", "-", "0.9",
       "auto: freeze only when the gas force along -g is below this share of the bed's weight"},
      {"dem.frozen_bed.thaw_lift", "number", "-", "1.0", "auto: thaw when the gas lifts this share of the weight"},
      {"dem.frozen_bed.dt_cfd", "number", "s", "coupling.dt_cfd",
       "Coupling interval once frozen (a whole number of DEM steps)"},
      {"dem.frozen_bed.safety", "number", "-", "0.5",
       "Heat step as a share of the explicit limit 1 / max((sum G + h A) / (m c))"},
      {"dem.particle_wall", "table", "-", "the particle_particle values", "Particle-wall contact law"},
      {"dem.particle_wall.k_n", "number", "N/m", "particle_particle.k_n", "Normal spring stiffness"},
      {"dem.particle_wall.k_t", "number", "N/m", "particle_particle.k_t", "Tangential spring stiffness"},
      {"dem.particle_wall.restitution", "number", "-", "particle_particle.restitution", "Restitution"},
      {"dem.particle_wall.friction", "number", "-", "particle_particle.friction", "Friction coefficient"},
      {"heat", "table", "-", "defaults", "Heat transfer (MODEL.md section 3)"},
      {"heat.enabled", "bool", "-", "true", "Integrate the particle energy equation (Eq. 4)"},
      {"heat.contact_radius", "string", "-", "\"hertz\"",
       "\"hertz\" (Eq. 22), \"overlap\" (geometric, from the DEM overlap) or \"zhou-yu-zulli\""},
      {"heat.particle_particle", "bool", "-", "true", "Particle-particle conduction (Eq. 19)"},
      {"heat.particle_wall", "bool", "-", "true", "Particle-wall conduction"},
      {"heat.convection", "bool", "-", "true", "Fluid-particle convection (Eq. 23)"},
      {"heat.intra_particle", "string", "-", "\"lumped\"",
       "Temperature inside a particle: \"lumped\" (uniform, MODEL.md 3), \"shells\" (radial shells "
       "on the equal-volume sphere) or \"auto\" (shells for a material once its Biot number passes 0.1)"},
      {"heat.shells", "integer", "-", "8", "Radial shells of equal thickness (2 to 16; docs/heat.md)"},
      {"heat.nusselt", "string", "-", "\"non-spherical\"",
       "\"non-spherical\" (Eq. 26), \"ranz-marshall\" or \"gunn\""},
      {"coupling", "table", "-", "defaults", "Particle-side coupling with the gas"},
      {"coupling.dt_cfd", "number", "s", "10 dem.dt", "Coupling interval (a whole number of DEM steps)"},
      {"coupling.drag", "bool", "-", "true", "Drag on the particles (Eq. 12)"},
      {"coupling.buoyancy", "bool", "-", "true", "Buoyancy -V_p rho g"},
      {"coupling.drag_area", "string", "-", "\"projected\"",
       "Drag reference area: \"projected\" (the paper) or \"equivalent-sphere\" (Holzer-Sommerfeld)"},
      {"coupling.drag_scheme", "string", "-", "\"explicit\"",
       "The drag in the particle velocity update: \"explicit\" (stable below dem.dt = 2 m / beta) or "
       "\"semi-implicit\" (stable at any step; docs/stability.md)"},
      {"coupling.forcing_update", "string", "-", "\"dem-step\"",
       "When a particle's drag coefficient and convective conductance (beta, h A) are evaluated: "
       "\"dem-step\" (every DEM step) or \"coupling-step\" (at the first DEM step of each coupling "
       "step, held over the others; the forces act on the current slip and temperatures; "
       "docs/coupling.md)"},
      {"settle", "table", "-", "disabled", "Pouring: stop the settling phase when the bed is at rest"},
      {"settle.enabled", "bool", "-", "false", "Run a settling phase before the timed run"},
      {"settle.max_speed", "number", "m/s", "0.01", "Settled when every particle is slower than this"},
      {"settle.hold_time", "number", "s", "0.02", "... for this long"},
      {"settle.max_time", "number", "s", "5", "Error if not settled by then"},
  };
  return keys;
}

const std::vector<std::string>& dem_sections() {
  static const std::vector<std::string> s = {"materials", "particles", "walls", "dem",
                                             "heat",      "coupling",  "settle"};
  return s;
}

namespace {

Vec3 vec(const std::array<double, 3>& a) { return Vec3(a[0], a[1], a[2]); }

std::size_t material_index(const DemCase& c, const Reader& r, std::string_view key,
                           const std::string& name) {
  for (std::size_t m = 0; m < c.materials.size(); ++m) {
    if (c.materials[m].name == name) return m;
  }
  std::string names;
  for (const Material& m : c.materials) names += (names.empty() ? "" : ", ") + m.name;
  r.fail(key, fmt::format("no material '{}'; defined: {}", name, names));
}

ContactLaw read_law(const Reader& r, const ContactLaw* defaults) {
  ContactLaw law;
  if (defaults == nullptr) {
    law.k_n = r.positive("k_n", r.number("k_n"));
    law.k_t = r.positive("k_t", r.number("k_t"));
    law.restitution = r.in_range("restitution", r.number("restitution"), 0.0, 1.0, true);
    law.friction = r.non_negative("friction", r.number("friction"));
  } else {
    law.k_n = r.positive("k_n", r.number("k_n", defaults->k_n));
    law.k_t = r.positive("k_t", r.number("k_t", defaults->k_t));
    law.restitution =
        r.in_range("restitution", r.number("restitution", defaults->restitution), 0.0, 1.0, true);
    law.friction = r.non_negative("friction", r.number("friction", defaults->friction));
  }
  law.derive();
  return law;
}

// A particle that cannot lie inside its insertion region (which lies inside the domain) in any
// of its axis-aligned orientations is refused here, naming its largest semi-axis: most often a
// size given in mm where the case wants metres. (Insertion itself would only say, after 20000
// failed tries, that the region is too small for the count.)
void check_fits(const Reader& p, const ShapeParams& sp, const InsertionSpec& spec) {
  std::array<double, 3> half = {sp.a, sp.b, sp.c};
  const char* names[] = {"a", "b", "c"};
  const int largest = static_cast<int>(std::max_element(half.begin(), half.end()) - half.begin());
  std::sort(half.begin(), half.end());
  bool fits = false;
  std::string region;
  if (spec.region == InsertionSpec::Region::Box) {
    std::array<double, 3> span = {spec.hi.x() - spec.lo.x(), spec.hi.y() - spec.lo.y(),
                                  spec.hi.z() - spec.lo.z()};
    region = fmt::format("box of {:.4g} x {:.4g} x {:.4g} m", span[0], span[1], span[2]);
    std::sort(span.begin(), span.end());
    fits = 2.0 * half[0] <= span[0] && 2.0 * half[1] <= span[1] && 2.0 * half[2] <= span[2];
  } else {
    const double height = spec.hi.z() - spec.lo.z();
    region = fmt::format("cylinder of radius {:.4g} m and height {:.4g} m", spec.radius, height);
    // One semi-axis vertical, the other two across: their corner must reach no further than R.
    for (int up = 0; up < 3 && !fits; ++up) {
      const double h1 = half[(up + 1) % 3], h2 = half[(up + 2) % 3];
      fits = 2.0 * half[up] <= height && std::hypot(h1, h2) <= spec.radius;
    }
  }
  if (!fits) {
    p.fail(names[largest],
           fmt::format("a particle of semi-axes {:.4g}, {:.4g}, {:.4g} m does not fit in its "
                       "insertion region ({}, inside the domain) in any orientation: a, b and c are semi-axes "
                       "in metres (half the diameter, half the length)",
                       sp.a, sp.b, sp.c, region));
  }
}

}  // namespace

DemCase read_dem_case(const toml::table& root, const std::string& file,
                      const std::shared_ptr<config::Consumed>& consumed) {
  DemCase c;
  const Reader top = Reader::root(root, file, dem_keys(), consumed);

  // Materials.
  const Reader materials = top.table("materials", true);
  for (const std::string& name : materials.table_names()) {
    const Reader m = materials.named_table(name);
    Material mat;
    mat.name = name;
    mat.density = m.positive("density", m.number("density"));
    mat.youngs_modulus = m.positive("youngs_modulus", m.number("youngs_modulus"));
    mat.poisson_ratio = m.number("poisson_ratio");
    if (!(mat.poisson_ratio >= 0.0 && mat.poisson_ratio < 0.5)) {
      m.fail("poisson_ratio", fmt::format("expected a value in [0, 0.5), found {}", mat.poisson_ratio));
    }
    mat.heat_capacity = m.positive("heat_capacity", m.number("heat_capacity"));
    mat.conductivity = m.positive("conductivity", m.number("conductivity"));
    mat.emissivity = m.in_range("emissivity", m.number("emissivity", 0.0), 0.0, 1.0);
    c.materials.push_back(mat);
  }
  if (c.materials.empty()) materials.fail("", "define at least one [materials.<name>] table");

  // DEM numerics first: the domain is needed to check insertion regions.
  const Reader dem = top.table("dem", true);
  DemSettings& s = c.settings;
  s.dt = dem.positive("dt", dem.number("dt"));
  s.gravity = vec(dem.vector3("gravity", {0.0, 0.0, -9.81}));
  s.skin = dem.non_negative("skin", dem.number("skin", 0.0));
  const std::int64_t sort_interval = dem.integer("sort_interval", 1000);
  if (sort_interval < 0) dem.fail("sort_interval", "expected 0 (never) or a positive number of steps");
  s.sort_interval = static_cast<std::uint64_t>(sort_interval);
  const std::int64_t sort_min = dem.integer("sort_min_particles", 512);
  if (sort_min < 0) dem.fail("sort_min_particles", "expected a particle count, 0 or more");
  s.sort_min_particles = static_cast<std::uint64_t>(sort_min);
  s.narrow_phase.tolerance = dem.in_range(
      "contact_tolerance", dem.number("contact_tolerance", s.narrow_phase.tolerance), 1e-14, 1e-2);
  s.narrow_phase.overlap_tolerance = dem.in_range(
      "contact_overlap_tolerance",
      dem.number("contact_overlap_tolerance", s.narrow_phase.overlap_tolerance), 1e-16, 1e-2);
  const std::int64_t hold_steps = dem.integer("contact_hold_steps", s.narrow_phase.hold_steps);
  if (hold_steps < 0 || hold_steps > 1000000) {
    dem.fail("contact_hold_steps", "expected 0 (solve every step) or a number of steps up to 1e6");
  }
  s.narrow_phase.hold_steps = static_cast<int>(hold_steps);
  s.narrow_phase.hold_tilt = dem.in_range(
      "contact_hold_tilt", dem.number("contact_hold_tilt", s.narrow_phase.hold_tilt), 0.0, 1e-2);
  s.domain_lo = vec(dem.vector3("domain_lo"));
  s.domain_hi = vec(dem.vector3("domain_hi"));
  for (int d = 0; d < 3; ++d) {
    if (!(s.domain_hi[d] > s.domain_lo[d])) {
      dem.fail("domain_hi", fmt::format("must exceed domain_lo in every component (component {}: "
                                        "{} <= {})", d, s.domain_hi[d], s.domain_lo[d]));
    }
  }
  s.particle_particle = read_law(dem.table("particle_particle", true), nullptr);
  s.particle_wall = read_law(dem.table("particle_wall"), &s.particle_particle);

  // Particle types.
  const Reader particles = top.table("particles", true);
  for (const std::string& name : particles.table_names()) {
    const Reader p = particles.named_table(name);
    ShapeParams sp{p.number("a"), p.number("b"), p.number("c"), p.number("s1", 2.0),
                   p.number("s2", 2.0)};
    std::unique_ptr<Shape> shape;
    try {
      shape = std::make_unique<Shape>(sp);
    } catch (const std::invalid_argument& e) {
      p.fail("a", fmt::format("invalid shape: {}", e.what()));
    }
    ParticleType t(*shape);
    t.name = name;
    t.material = material_index(c, p, "material", p.text("material"));
    const std::int64_t sub = p.integer("subparticles", 5);
    if (sub < 1 || sub > 1000) p.fail("subparticles", fmt::format("expected 1 to 1000, found {}", sub));
    t.subparticles = static_cast<int>(sub);
    const std::string model =
        p.choice("contact_model", "superellipsoid", {"superellipsoid", "multisphere"});
    if (model == "multisphere") {
      if (!p.has("spheres")) p.fail("spheres", "required with contact_model = \"multisphere\"");
      const std::int64_t n = p.integer("spheres", 0);
      if (n < 1 || n > kMaxClumpSpheres) {
        p.fail("spheres", fmt::format("expected 1 to {}, found {}", kMaxClumpSpheres, n));
      }
      try {
        t.clump = MultiSphere::of(*shape, static_cast<int>(n));
      } catch (const std::invalid_argument& e) {
        p.fail("spheres", e.what());
      }
    } else if (p.has("spheres")) {
      p.fail("spheres", "only with contact_model = \"multisphere\"");
    }
    if (!c.types.empty() && c.types.front().clump.active() != t.clump.active()) {
      p.fail("contact_model",
             fmt::format("'{}' here but '{}' for particle type '{}': contacts between the two "
                         "models are not modelled; give every type the same contact_model",
                         model, c.types.front().clump.active() ? "multisphere" : "superellipsoid",
                         c.types.front().name));
    }
    c.types.push_back(t);

    const std::int64_t count = p.integer("count", 0);
    if (count < 0) p.fail("count", "expected a count >= 0");
    const double T0 = p.positive("initial_temperature", p.number("initial_temperature", 293.15));
    const Reader ins = p.table("insertion", count > 0);
    if (count > 0) {
      InsertionSpec spec;
      spec.type = c.types.size() - 1;
      spec.count = static_cast<std::size_t>(count);
      spec.temperature = T0;
      const std::string region = ins.choice("region", "box", {"box", "cylinder"});
      if (region == "box") {
        spec.region = InsertionSpec::Region::Box;
        spec.lo = vec(ins.vector3("lo"));
        spec.hi = vec(ins.vector3("hi"));
        for (int d = 0; d < 3; ++d) {
          if (!(spec.hi[d] > spec.lo[d])) ins.fail("hi", "must exceed lo in every component");
        }
      } else {
        spec.region = InsertionSpec::Region::Cylinder;
        spec.centre = vec(ins.vector3("centre", {0.0, 0.0, 0.0}));
        spec.radius = ins.positive("radius", ins.number("radius"));
        spec.lo = Vec3(spec.centre.x() - spec.radius, spec.centre.y() - spec.radius,
                       ins.number("z_min"));
        spec.hi = Vec3(spec.centre.x() + spec.radius, spec.centre.y() + spec.radius,
                       ins.number("z_max"));
        if (!(spec.hi.z() > spec.lo.z())) ins.fail("z_max", "must exceed z_min");
      }
      spec.velocity = vec(ins.vector3("velocity", {0.0, 0.0, 0.0}));
      if (ins.has("axis")) {
        spec.axis = vec(ins.vector3("axis"));
        if (!(spec.axis.norm() > 0.0)) ins.fail("axis", "expected a non-zero direction");
        spec.axis.normalize();
        spec.fixed_axis = true;
      }
      const std::int64_t seed = ins.integer("seed", 1);
      if (seed < 0) ins.fail("seed", "expected a non-negative integer");
      spec.seed = static_cast<std::uint64_t>(seed);
      check_fits(p, sp, spec);
      for (int d = 0; d < 3; ++d) {
        if (spec.lo[d] < s.domain_lo[d] || spec.hi[d] > s.domain_hi[d]) {
          ins.fail(region == "box" ? "lo" : "radius",
                   "the insertion region must lie inside [dem] domain_lo .. domain_hi");
        }
      }
      c.insertions.push_back(spec);
    }
  }
  if (c.types.empty()) particles.fail("", "define at least one [particles.<name>] table");

  // Walls.
  const Reader walls = top.table("walls");
  for (const std::string& name : walls.table_names()) {
    const Reader w = walls.named_table(name);
    Wall wall;
    wall.name = name;
    const std::string kind = w.choice("kind", "plane", {"plane", "cylinder"});
    wall.point = vec(w.vector3("point"));
    if (kind == "plane") {
      wall.kind = Wall::Kind::Plane;
      const Vec3 n = vec(w.vector3("normal"));
      if (!(n.norm() > 0.0)) w.fail("normal", "expected a non-zero vector");
      wall.direction = n.normalized();
    } else {
      wall.kind = Wall::Kind::CylinderInside;
      const Vec3 a = vec(w.vector3("axis", {0.0, 0.0, 1.0}));
      if (!(a.norm() > 0.0)) w.fail("axis", "expected a non-zero vector");
      wall.direction = a.normalized();
      wall.radius = w.positive("radius", w.number("radius"));
    }
    const std::string thermal = w.choice("thermal", "adiabatic", {"adiabatic", "isothermal"});
    if (thermal == "isothermal") {
      wall.thermal = WallThermal::Isothermal;
      wall.temperature = w.positive("temperature", w.number("temperature"));
    }
    wall.material = w.has("material") ? material_index(c, w, "material", w.text("material")) : 0;
    c.walls.push_back(wall);
  }

  // Heat.
  const Reader heat = top.table("heat");
  HeatSettings& h = s.heat;
  h.enabled = heat.flag("enabled", true);
  const std::string radius =
      heat.choice("contact_radius", "hertz", {"hertz", "overlap", "zhou-yu-zulli"});
  h.contact_radius = radius == "hertz"     ? ContactRadiusModel::HertzEquivalentSphere
                     : radius == "overlap" ? ContactRadiusModel::GeometricOverlap
                                           : ContactRadiusModel::ZhouYuZulli;
  const std::string intra = heat.choice("intra_particle", "lumped", {"lumped", "shells", "auto"});
  h.intra_particle = intra == "lumped" ? IntraParticle::Lumped
                     : intra == "shells" ? IntraParticle::Shells
                                         : IntraParticle::Auto;
  const std::int64_t shells = heat.integer("shells", 8);
  if (shells < 2 || shells > kMaxShells) {
    heat.fail("shells", fmt::format("must be 2 to {} (radial shells of equal thickness), not {}",
                                    kMaxShells, shells));
  }
  h.shells = static_cast<int>(shells);
  h.particle_particle = heat.flag("particle_particle", true);
  h.particle_wall = heat.flag("particle_wall", true);
  h.convection = heat.flag("convection", true);
  const std::string nu =
      heat.choice("nusselt", "non-spherical", {"non-spherical", "ranz-marshall", "gunn"});
  c.coupling.nusselt = nu == "non-spherical"   ? NusseltCorrelation::NonSpherical
                       : nu == "ranz-marshall" ? NusseltCorrelation::RanzMarshall
                                               : NusseltCorrelation::Gunn;

  // Coupling.
  const Reader cp = top.table("coupling");
  c.coupling.dt_cfd = cp.positive("dt_cfd", cp.number("dt_cfd", 10.0 * s.dt));
  const double ratio = c.coupling.dt_cfd / s.dt;
  if (std::abs(ratio - std::round(ratio)) > 1e-9 * ratio || ratio < 0.5) {
    cp.fail("dt_cfd", fmt::format("must be a whole multiple of dem.dt = {} s; dt_cfd / dt = {}",
                                  s.dt, ratio));
  }
  c.coupling.drag = cp.flag("drag", true);
  c.coupling.buoyancy = cp.flag("buoyancy", true);
  c.coupling.drag_area =
      cp.choice("drag_area", "projected", {"projected", "equivalent-sphere"}) == "projected"
          ? DragReferenceArea::Projected
          : DragReferenceArea::EquivalentSphere;
  c.settings.drag_scheme =
      cp.choice("drag_scheme", "explicit", {"explicit", "semi-implicit"}) == "explicit"
          ? DragScheme::Explicit
          : DragScheme::SemiImplicit;
  c.settings.forcing_hold_steps =
      cp.choice("forcing_update", "dem-step", {"dem-step", "coupling-step"}) == "dem-step"
          ? 0
          : static_cast<int>(std::lround(ratio)) - 1;

  // Settling.
  const Reader settle = top.table("settle");
  c.settle.enabled = settle.flag("enabled", false);
  c.settle.max_speed = settle.positive("max_speed", settle.number("max_speed", 0.01));
  c.settle.hold_time = settle.non_negative("hold_time", settle.number("hold_time", 0.02));
  c.settle.max_time = settle.positive("max_time", settle.number("max_time", 5.0));

  // Frozen bed.
  const Reader fb = top.table("dem").table("frozen_bed");
  const std::string mode = fb.choice("mode", "off", {"off", "auto", "on"});
  FrozenBedSpec& f = c.frozen_bed;
  f.mode = mode == "off" ? FrozenBedSpec::Mode::Off
           : mode == "auto" ? FrozenBedSpec::Mode::Auto
                            : FrozenBedSpec::Mode::On;
  f.after = fb.non_negative("after", fb.number("after", 0.05));
  f.max_speed = fb.positive("max_speed", fb.number("max_speed", c.settle.max_speed));
  f.max_lift = fb.positive("max_lift", fb.number("max_lift", 0.9));
  f.thaw_lift = fb.positive("thaw_lift", fb.number("thaw_lift", 1.0));
  if (f.thaw_lift < f.max_lift) {
    fb.fail("thaw_lift", fmt::format("must not be below max_lift = {} (a bed would thaw as it "
                                     "freezes)", f.max_lift));
  }
  f.dt_cfd = fb.positive("dt_cfd", fb.number("dt_cfd", c.coupling.dt_cfd));
  const double frozen_ratio = f.dt_cfd / s.dt;
  if (std::abs(frozen_ratio - std::round(frozen_ratio)) > 1e-9 * frozen_ratio || frozen_ratio < 0.5) {
    fb.fail("dt_cfd", fmt::format("must be a whole multiple of dem.dt = {} s; dt_cfd / dt = {}",
                                  s.dt, frozen_ratio));
  }
  f.safety = fb.positive("safety", fb.number("safety", 0.5));
  if (f.safety > 1.0) {
    fb.fail("safety", fmt::format("must be at most 1 (1 is the explicit step's limit), not {}", f.safety));
  }

  for (const std::string& section : dem_sections()) {
    const toml::node* n = root.get(section);
    if (n != nullptr && n->is_table()) {
      Reader::root(root, file, dem_keys(), consumed).table(section).finish();
    }
  }
  return c;
}

Engine make_engine(const DemCase& c) {
  return Engine(c.materials, c.types, c.walls, c.settings);
}

}  // namespace bedsim::dem
