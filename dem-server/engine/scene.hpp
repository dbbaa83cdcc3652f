// What a DEM scene is made of: materials, particle types, walls and the numerical settings.
// Plain data, filled from the case file by io/case_config and checked there.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "contact/force_law.hpp"
#include "contact/multisphere.hpp"
#include "contact/narrow_phase.hpp"
#include "coupling/drag.hpp"
#include "engine/math.hpp"
#include "shape/superellipsoid.hpp"

namespace bedsim::dem {

/// A solid material (MODEL.md Tables 1-3).
struct Material {
  std::string name;
  double density = 0.0;          // kg/m^3
  double youngs_modulus = 0.0;   // Pa, the REAL modulus (Hertz contact radius, Eq. 22)
  double poisson_ratio = 0.0;    // -
  double heat_capacity = 0.0;    // J/(kg K)
  double conductivity = 0.0;     // W/(m K)
  double emissivity = 0.0;       // -, recorded only: radiation is neglected (MODEL.md 3)

  /// (1 - v^2) / E, 1/Pa: the compliance that enters the effective modulus.
  double compliance() const { return (1.0 - poisson_ratio * poisson_ratio) / youngs_modulus; }
};

/// A particle type: a shape made of a material, with its derived mass properties.
struct ParticleType {
  std::string name;
  Shape shape;
  std::size_t material = 0;
  int subparticles = 1;  // slabs along the axis for the voidage (MODEL.md Eq. 7)
  /// The contact geometry: the super-ellipsoid itself (clump.count == 0) or a multi-sphere
  /// clump standing for it (contact/multisphere.hpp); everything else is the shape's.
  MultiSphere clump;

  // Derived by Scene::finish().
  double mass = 0.0, inv_mass = 0.0;  // kg, 1/kg
  Vec3 inertia = Vec3::Zero();         // principal moments, kg m^2
  Vec3 inv_inertia = Vec3::Zero();     // 1/(kg m^2)
  double bounding_radius = 0.0;        // m, of the contact geometry
  Vec3 half_extents = Vec3::Zero();    // m, body-frame box of the contact geometry
  double equivalent_radius = 0.0;      // r = d_p / 2, m
  DragShape drag;                      // the drag's factors of the shape's sphericity
  bool sphere = false;
  /// Equal principal moments (a sphere, a superball): omega = L / I in every frame, and the
  /// drift's free rotation is one exact step (drift_isotropic).
  bool isotropic = false;

  explicit ParticleType(const Shape& s) : shape(s) {}
};

enum class WallThermal : std::uint8_t { Adiabatic, Isothermal };

/// A rigid wall: a plane (normal into the domain) or the inside of a cylinder.
struct Wall {
  enum class Kind : std::uint8_t { Plane, CylinderInside };
  std::string name;
  Kind kind = Kind::Plane;
  Vec3 point = Vec3::Zero();     // m: a point of the plane, or a point of the cylinder axis
  Vec3 direction = Vec3::UnitZ();  // plane: unit normal into the domain; cylinder: unit axis
  double radius = 0.0;           // cylinder radius, m
  WallThermal thermal = WallThermal::Adiabatic;
  double temperature = 0.0;      // K, for isothermal walls
  std::size_t material = 0;      // for conduction (Eq. 19-22 with an infinite radius)
};

/// Contact-radius models for conduction (docs/heat.md).
enum class ContactRadiusModel : std::uint8_t {
  HertzEquivalentSphere,  // the paper's Eq. 22: Hertz on the equal-volume spheres, real E, F_n
  GeometricOverlap,       // the intersection circle of the equal-volume spheres at the overlap
  ZhouYuZulli,            // the overlap radius scaled by (E*_sim / E*_real)^(1/5)
};

/// Temperature inside a particle (docs/heat.md "Inside a particle"): uniform (the lumped model
/// of MODEL.md 3), or radial shells on its equal-volume sphere.
enum class IntraParticle : std::uint8_t { Lumped, Shells, Auto };

/// The most shells a particle can carry (nodes: shells + 1, from the centre to the surface).
inline constexpr int kMaxShells = 16;

struct HeatSettings {
  bool enabled = true;
  IntraParticle intra_particle = IntraParticle::Lumped;
  int shells = 8;  // radial shells of equal thickness (2 .. kMaxShells)
  ContactRadiusModel contact_radius = ContactRadiusModel::HertzEquivalentSphere;
  bool particle_particle = true;
  bool particle_wall = true;
  bool convection = true;
};

/// How the drag enters the particle velocity update (docs/stability.md): explicitly, with the
/// drag of the force evaluation (stable for dt < 2 m / beta), or semi-implicitly, on the kicked
/// velocity itself (stable at any step; exact momentum balance with the gas either way).
enum class DragScheme : unsigned char { Explicit, SemiImplicit };

struct DemSettings {
  double dt = 1e-5;                       // s
  Vec3 gravity = Vec3(0.0, 0.0, -9.81);   // m/s^2
  ContactLaw particle_particle;           // k_n, k_t, e, mu
  ContactLaw particle_wall;
  double skin = 0.0;                      // Verlet skin, m (0: a tenth of the smallest radius)
  Vec3 domain_lo = Vec3::Zero();          // the grid box, m; particles outside count as escaped
  Vec3 domain_hi = Vec3::Zero();
  NarrowPhaseOptions narrow_phase;
  HeatSettings heat;
  DragScheme drag_scheme = DragScheme::Explicit;
  /// How many DEM steps hold a particle's coefficients of exchange with the gas (the drag's
  /// beta and buoyancy, the convection's h A) after the step that evaluates them
  /// (docs/coupling.md, "Coefficients per coupling step"). 0: evaluated at every DEM step from
  /// the slip and orientation then. coupling.forcing_update = "coupling-step" sets the coupling
  /// step's DEM steps less one: evaluated at the step after each reset of the exchange (the
  /// server resets it when the gas's fields come) and at every (hold + 1)-th step since, so an
  /// engine stepped without resets does not keep its first coefficients. The drag beta (u - v)
  /// and the heat h A (T_f - T_p) still act on the current velocity and temperature; the gas
  /// is owed what they did.
  int forcing_hold_steps = 0;
  /// DEM steps between spatial sorts of the particles (Engine::sort_if_due; 0: never), for
  /// beds of at least sort_min_particles particles (below, one thread runs the loops, and the
  /// order hardly matters).
  std::uint64_t sort_interval = 1000;
  std::uint64_t sort_min_particles = 512;
};

}  // namespace bedsim::dem
