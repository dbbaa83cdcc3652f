// Test support: small DEM scenes built in code, and the text of a small case file.
#pragma once

#include <string>
#include <vector>

#include "engine/engine.hpp"
#include "engine/insertion.hpp"

namespace bedsim::dem::test {

/// A case file's text with one type of the paper's steel cylinders ("pins"; extra_type_keys
/// are added to its table, `more` after it: other tables) and the [dem] table of a small box,
/// for the tests of the case reader's keys.
inline std::string case_text(const std::string& extra_type_keys, const std::string& more = "") {
  return R"(
[materials.steel]
density = 7874.0
youngs_modulus = 194.02e9
poisson_ratio = 0.3
heat_capacity = 500.0
conductivity = 16.3
[particles.pins]
material = "steel"
a = 1e-3
b = 1e-3
c = 3e-3
s1 = 20.0
)" + extra_type_keys + more + R"(
[dem]
dt = 2e-5
domain_lo = [0.0, 0.0, 0.0]
domain_hi = [0.05, 0.05, 0.3]
[dem.particle_particle]
k_n = 7000.0
k_t = 2000.0
restitution = 0.9
friction = 0.3
)";
}

inline Material steel() {
  Material m;
  m.name = "steel";
  m.density = 7874.0;
  m.youngs_modulus = 194.02e9;
  m.poisson_ratio = 0.3;
  m.heat_capacity = 500.0;
  m.conductivity = 16.3;
  return m;
}

/// The paper's cylinder: 2 x 6 mm, s1 = 20, s2 = 2.
inline ShapeParams pin() { return ShapeParams{1e-3, 1e-3, 3e-3, 20.0, 2.0}; }

inline ContactLaw law(double k_n, double k_t, double e, double mu) {
  ContactLaw l;
  l.k_n = k_n;
  l.k_t = k_t;
  l.restitution = e;
  l.friction = mu;
  l.derive();
  return l;
}

inline Wall plane(const Vec3& point, const Vec3& normal, WallThermal thermal = WallThermal::Adiabatic,
                  double T = 0.0) {
  Wall w;
  w.name = "wall";
  w.kind = Wall::Kind::Plane;
  w.point = point;
  w.direction = normal.normalized();
  w.thermal = thermal;
  w.temperature = T;
  return w;
}

/// Six planes around [lo, hi].
inline std::vector<Wall> box_walls(const Vec3& lo, const Vec3& hi) {
  return {plane(lo, Vec3::UnitX()),  plane(hi, -Vec3::UnitX()), plane(lo, Vec3::UnitY()),
          plane(hi, -Vec3::UnitY()), plane(lo, Vec3::UnitZ()),  plane(hi, -Vec3::UnitZ())};
}

struct SceneSpec {
  std::vector<Material> materials = {steel()};
  ShapeParams shape = pin();
  std::vector<Wall> walls;
  DemSettings settings;
};

inline DemSettings settings(double dt, const Vec3& g, const ContactLaw& pp, const ContactLaw& pw,
                            const Vec3& lo, const Vec3& hi) {
  DemSettings s;
  s.dt = dt;
  s.gravity = g;
  s.particle_particle = pp;
  s.particle_wall = pw;
  s.domain_lo = lo;
  s.domain_hi = hi;
  return s;
}

inline Engine make_engine(const SceneSpec& spec) {
  ParticleType t{Shape(spec.shape)};
  t.name = "p";
  t.material = 0;
  return Engine(spec.materials, {t}, spec.walls, spec.settings);
}

/// The gas's state at a particle (SI): interstitial velocity, temperature, density, viscosity,
/// conductivity, heat capacity, and the voidage there.
struct GasState {
  Vec3 velocity = Vec3::Zero();
  double temperature = 300.0, density = 1.2, viscosity = 1.8e-5, conductivity = 0.026,
         heat_capacity = 1005.0, voidage = 1.0;
};

/// The gas g at particle i of f (sized for it).
inline void set_gas_at(FluidForcing& f, std::size_t i, const GasState& g) {
  f.velocity[i] = g.velocity;
  f.temperature[i] = g.temperature;
  f.density[i] = g.density;
  f.viscosity[i] = g.viscosity;
  f.conductivity[i] = g.conductivity;
  f.heat_capacity[i] = g.heat_capacity;
  f.voidage[i] = g.voidage;
}

/// The same gas at every particle of `eng`, its forcing of them on (drag and buoyancy as asked).
inline void uniform_gas(Engine& eng, const GasState& g, bool drag, bool buoyancy) {
  FluidForcing& f = eng.fluid();
  f.active = true;
  f.drag = drag;
  f.buoyancy = buoyancy;
  f.resize(eng.size());
  for (std::size_t i = 0; i < eng.size(); ++i) set_gas_at(f, i, g);
}

/// A pour: `count` of the paper's cylinders (steel, k_n 7000 N/m, k_t 2000 N/m, friction 0.3,
/// restitution e) inserted at random (seed) into the closed box [0, hi], gravity on, dt 2e-5 s.
inline Engine poured_box(std::size_t count, std::uint64_t seed, const Vec3& hi, double e = 0.9) {
  SceneSpec spec;
  const ContactLaw l = law(7000.0, 2000.0, e, 0.3);
  const Vec3 lo(0, 0, 0);
  spec.walls = box_walls(lo, hi);
  spec.settings = settings(2e-5, Vec3(0, 0, -9.81), l, l, lo, hi);
  Engine eng = make_engine(spec);
  InsertionSpec ins;
  ins.count = count;
  ins.lo = lo;
  ins.hi = hi;
  ins.seed = seed;
  insert_particles(eng, ins);
  return eng;
}

/// Rotation taking the body z axis onto `axis`.
inline Quat axis_to(const Vec3& axis) { return Quat::FromTwoVectors(Vec3::UnitZ(), axis.normalized()); }

}  // namespace bedsim::dem::test
