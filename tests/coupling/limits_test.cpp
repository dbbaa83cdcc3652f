// Methods pushed past their limits (io/limits.hpp, docs/stability.md): the failure is real, and
// the limit bedsim checks predicts it.
#include <gtest/gtest.h>

#include <cmath>

#include "../engine/scene_support.hpp"
#include "coupling/coupler.hpp"
#include "engine/engine.hpp"
#include "io/limits.hpp"

namespace bedsim::dem {
namespace {

Material light_material(double density) {
  Material m;
  m.name = "light";
  m.density = density;
  m.youngs_modulus = 1e9;
  m.poisson_ratio = 0.3;
  m.heat_capacity = 1500.0;
  m.conductivity = 0.2;
  return m;
}

DemSettings quiet_settings(double dt, const Vec3& lo, const Vec3& hi) {
  DemSettings s;
  s.dt = dt;
  s.gravity = Vec3::Zero();
  s.particle_particle.k_n = 1000.0;
  s.particle_particle.k_t = 300.0;
  s.particle_particle.restitution = 0.9;
  s.particle_particle.friction = 0.3;
  s.particle_particle.derive();
  s.particle_wall = s.particle_particle;
  s.domain_lo = lo;
  s.domain_hi = hi;
  s.heat.enabled = false;
  return s;
}

using test::GasState;
using test::set_gas_at;

/// A 0.1 mm sphere of 100 kg/m^3 moving at v0 through still air (1.2 kg/m^3, 1.8e-5 Pa s,
/// voidage 1), drag only, in DEM steps of dt; returns the velocity along x after each step.
/// (with `scheme`; `momentum_error`: |m (v_end - v0) - (int beta (u - v) dt)| / (m max |v|),
/// the particle's momentum change against what the exchange with the gas recorded).
std::vector<double> relax(double dt, double v0, int steps, double* beta_out = nullptr,
                          DragScheme scheme = DragScheme::Explicit, double* momentum_error = nullptr) {
  const double r = 0.5e-4;
  ParticleType t{Shape(ShapeParams{r, r, r, 2.0, 2.0})};
  t.name = "dust";
  DemSettings settings = quiet_settings(dt, Vec3::Constant(-2e-3), Vec3::Constant(2e-3));
  settings.drag_scheme = scheme;
  Engine eng({light_material(100.0)}, {t}, {}, settings);
  eng.add_particle(0, Vec3::Zero(), Quat::Identity(), Vec3(v0, 0, 0), Vec3::Zero(), 300.0);
  FluidForcing& f = eng.fluid();
  f.active = true;
  f.drag = true;
  f.buoyancy = false;
  f.resize(1);
  set_gas_at(f, 0, GasState{Vec3::Zero(), 300.0, 1.2, 1.8e-5, 0.026, 1005.0, 1.0});
  std::vector<double> v;
  for (int s = 0; s < steps; ++s) {
    eng.step();
    if (s == 0 && beta_out != nullptr) *beta_out = eng.particles().beta[0];
    v.push_back(eng.particles().v[0].x());
  }
  if (momentum_error != nullptr) {
    // Still gas (u = 0): the particle gains int beta (u - v) dt = -int beta v dt.
    const double m = eng.types()[0].mass;
    double largest = v0;
    for (double x : v) largest = std::max(largest, std::abs(x));
    *momentum_error = std::abs(m * (v.back() - v0) + eng.exchange().beta_v[0].x()) / (m * largest);
  }
  return v;
}

// Scenario: the drag enters the particle velocity explicitly in each DEM step, so the slip is
// multiplied by (1 - dt / tau_p) per step, tau_p = m / beta (docs/stability.md): a step of 2.2
// tau_p makes it grow by about 1.2 per step with alternating sign (more than 20-fold in 19
// steps), one of 1.8 tau_p lets it decay (below 5 % in 19 steps), and each step's ratio is
// 1 - dt / tau_p within 5 % (beta varies a little with the slip's Reynolds number, < 0.1 here).
TEST(Limits, ExplicitDragDivergesAboveTwiceTheResponseTime) {
  const double v0 = 1e-4;
  double beta = 0.0;
  relax(1e-6, v0, 1, &beta);
  const double m = 100.0 * 4.0 / 3.0 * M_PI * std::pow(0.5e-4, 3);
  const double tau = m / beta;
  // Stokes for the 0.1 mm sphere: beta = 3 pi mu d; Holzer-Sommerfeld adds 3 / sqrt(Re) to
  // 24 / Re, a few % at Re ~ 1e-3.
  EXPECT_NEAR(beta / (3.0 * M_PI * 1.8e-5 * 1e-4), 1.0, 0.05);
  for (double a : {2.2, 1.8}) {
    const std::vector<double> v = relax(a * tau, v0, 20);
    for (std::size_t s = 1; s < v.size(); ++s) {
      EXPECT_LT(v[s] * v[s - 1], 0.0) << "a = " << a << ", step " << s;  // the sign alternates
      EXPECT_NEAR(std::abs(v[s] / v[s - 1]), a - 1.0, 0.05 * (a - 1.0)) << "a = " << a << ", step " << s;
    }
    if (a > 2.0) {
      EXPECT_GT(std::abs(v.back() / v.front()), 20.0);
    } else {
      EXPECT_LT(std::abs(v.back() / v.front()), 0.05);
    }
  }
}

// Scenario: the overlap watch reads the deepest particle-particle overlap of the last force
// evaluation relative to the smaller equal-volume radius: two steel spheres of 1 mm radius
// placed 0.1 mm into each other (and a third clear of both) give 0.1 to 1e-9 after one step of
// 1e-9 s (they move 1e-15 m), with the ids of the pair; apart, they give 0.
TEST(Limits, DeepestOverlapIsTheSphereOverlapOverTheRadius) {
  const double r = 1e-3;
  ParticleType t{Shape(ShapeParams{r, r, r, 2.0, 2.0})};
  t.name = "balls";
  for (double delta : {1e-4, -1e-4}) {
    Engine eng({light_material(7874.0)}, {t}, {},
               quiet_settings(1e-9, Vec3::Constant(-0.01), Vec3::Constant(0.01)));
    eng.add_particle(0, Vec3::Zero(), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), 300.0);
    eng.add_particle(0, Vec3(2 * r - delta, 0, 0), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), 300.0);
    eng.add_particle(0, Vec3(0, 5 * r, 0), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), 300.0);
    eng.step();
    const Engine::DeepestOverlap d = eng.deepest_overlap();
    if (delta > 0.0) {
      EXPECT_NEAR(d.ratio, delta / r, 1e-9);
      EXPECT_NEAR(d.overlap, delta, 1e-12);
      EXPECT_EQ(std::min(d.id_i, d.id_j), eng.particles().id[0]);
      EXPECT_EQ(std::max(d.id_i, d.id_j), eng.particles().id[1]);
    } else {
      EXPECT_EQ(d.ratio, 0.0);
    }
  }
}

// Scenario: the same particle with coupling.drag_scheme = "semi-implicit": the drag acts on the
// kicked velocity, so each half kick divides the slip by 1 + dt / (2 tau_p) and a step by its
// square (against exp(-dt / tau_p) exactly): at 2.2 and 10 tau_p, where the explicit scheme
// diverges, the slip decays without changing sign, each step's ratio 1 / (1 + a/2)^2 within
// 5 %; at 0.01 tau_p both schemes follow exp(-t / tau_p). Either way the
// particle's momentum change is what the exchange with the gas recorded, to 1e-12 of m max |v|
// (what the gas receives is its opposite: conservation across the coupling).
TEST(Limits, SemiImplicitDragIsStableWhereTheExplicitOneDiverges) {
  const double v0 = 1e-4;
  double beta = 0.0;
  relax(1e-6, v0, 1, &beta);
  const double tau = 100.0 * 4.0 / 3.0 * M_PI * std::pow(0.5e-4, 3) / beta;
  for (double a : {2.2, 10.0}) {
    double error = 1.0;
    const std::vector<double> v = relax(a * tau, v0, 20, nullptr, DragScheme::SemiImplicit, &error);
    for (std::size_t s = 1; s < v.size(); ++s) {
      EXPECT_GT(v[s], 0.0) << "a = " << a << ", step " << s;
      const double expected = 1.0 / ((1.0 + 0.5 * a) * (1.0 + 0.5 * a));
      EXPECT_NEAR(v[s] / v[s - 1], expected, 0.05 * expected) << "a = " << a << ", step " << s;
    }
    EXPECT_LT(error, 1e-12) << "a = " << a;
    double explicit_error = 1.0;
    relax(a * tau, v0, 5, nullptr, DragScheme::Explicit, &explicit_error);
    EXPECT_LT(explicit_error, 1e-12) << "a = " << a;
  }
  // Both first order in dt / tau_p: 200 steps of 0.01 tau_p end within 1.5e-3 v0 of exp(-2)
  // (semi-implicit 1.005^-400 = 0.1360, explicit 0.995^2 0.99^199 = 0.1340, exact 0.1353).
  const std::vector<double> semi = relax(0.01 * tau, v0, 200, nullptr, DragScheme::SemiImplicit);
  const std::vector<double> expl = relax(0.01 * tau, v0, 200);
  EXPECT_NEAR(semi.back(), v0 * std::exp(-2.0), 1.5e-3 * v0);
  EXPECT_NEAR(expl.back(), v0 * std::exp(-2.0), 1.5e-3 * v0);
}

/// A case of one particle type for the limits.
DemCase one_type_case(const ShapeParams& shape, double density, int subparticles, double dt) {
  DemCase c;
  c.materials = {light_material(density)};
  ParticleType t{Shape(shape)};
  t.name = "pins";
  t.subparticles = subparticles;
  c.types.push_back(t);
  c.settings = quiet_settings(dt, Vec3::Zero(), Vec3::Constant(0.012));
  c.coupling.dt_cfd = dt;
  return c;
}

const LimitReport* find(const std::vector<LimitReport>& limits, const std::string& starts) {
  for (const LimitReport& l : limits) {
    if (l.name.rfind(starts, 0) == 0) return &l;
  }
  return nullptr;
}

// Scenario: whatever the Reynolds number and voidage, the drag law gives beta >= 3 pi mu d
// (Holzer-Sommerfeld's C_d >= 24 / Re for a sphere, eps^(1 - gamma) >= 1 for eps <= 1), so the
// response time the check estimates is at most the Stokes time rho_p d^2 / (18 mu): a DEM step
// of 2.5 Stokes times is refused by the hard limit, and one of 1/1000 of it passes it.
TEST(Limits, CheckRefusesADemStepAboveTheExplicitDragLimit) {
  const double d = 1e-4, rho_p = 100.0;
  CouplingScene s;
  s.backend = "prescribed";
  s.velocity = 0.5;
  s.temperature = 300.0;
  const double mu = 7.21e-7 + 300.0 * (6.42e-8 + 300.0 * (-3.65e-11 + 300.0 * 1.61e-14));
  const double tau_stokes = rho_p * d * d / (18.0 * mu);
  for (double factor : {2.5, 1e-3}) {
    const DemCase c = one_type_case(ShapeParams{d / 2, d / 2, d / 2, 2.0, 2.0}, rho_p, 1,
                                    factor * tau_stokes);
    const std::vector<LimitReport> limits = coupling_limits(c, s);
    const LimitReport* l = find(limits, "dem.dt against the particle momentum response time");
    ASSERT_NE(l, nullptr);
    EXPECT_TRUE(l->hard);
    EXPECT_EQ(l->key, "dem.dt");
    EXPECT_LE(l->limit, 2.0 * tau_stokes);
    EXPECT_EQ(l->violated, factor > 1.0) << "dt = " << factor << " Stokes times";
    // With the semi-implicit drag the limit does not apply: no hard limit on it.
    DemCase semi = c;
    semi.settings.drag_scheme = DragScheme::SemiImplicit;
    EXPECT_EQ(find(coupling_limits(semi, s), "dem.dt against the particle momentum response time"),
              nullptr);
  }
}

/// A prolate spheroid (semi-axes a, a, c = 3a, 700 kg/m^3) set down on the floor z = 0 in
/// gravity, at rest, its axis at alpha from the vertical, friction 0 and e = 1 (no tangential
/// spring, no dashpot): it topples. 1000 DEM steps of dt; returns the largest speed, and in
/// `bound` the speed its fall could give it at most, sqrt(2 g (h - a)) (h: the centre's
/// starting height, a: lying flat).
double toppling_speed(double dt, double alpha, double* bound) {
  const double a = 1e-3, c = 3e-3;
  ParticleType t{Shape(ShapeParams{a, a, c, 2.0, 2.0})};
  t.name = "spheroids";
  DemSettings settings = quiet_settings(dt, Vec3(-0.01, -0.01, 0.0), Vec3(0.01, 0.01, 0.02));
  settings.gravity = Vec3(0, 0, -9.81);
  settings.particle_particle.restitution = 1.0;
  settings.particle_particle.friction = 0.0;
  settings.particle_particle.derive();
  settings.particle_wall = settings.particle_particle;
  Wall floor;
  floor.name = "floor";
  floor.kind = Wall::Kind::Plane;
  floor.point = Vec3::Zero();
  floor.direction = Vec3::UnitZ();
  Engine eng({light_material(700.0)}, {t}, {floor}, settings);
  // The lowest point's depth below the centre: the support value along -z.
  const double h = std::sqrt(c * c * std::cos(alpha) * std::cos(alpha) +
                             a * a * std::sin(alpha) * std::sin(alpha));
  const Quat q(Eigen::AngleAxisd(alpha, Vec3::UnitY()));
  eng.add_particle(0, Vec3(0, 0, h), q, Vec3::Zero(), Vec3::Zero(), 300.0);
  *bound = std::sqrt(2.0 * 9.81 * (h - a));
  double v_max = 0.0;
  for (int s = 0; s < 1000; ++s) {
    eng.step();
    v_max = std::max(v_max, eng.max_speed());
  }
  return v_max;
}

// Scenario: a contact at the end of an elongated particle turns it, and the point moves along
// the normal as if the mass were 1 / (1/m + (s x n)^T I^-1 (s x n)): for a prolate spheroid the
// largest lever |s x n| is c - a (the normal line's largest distance from the centre of an
// ellipse), and I = m (a^2 + c^2) / 5 about a crosswise axis, so the particle-wall mode's
// critical step is 2 / sqrt(k_n (1/m + (c - a)^2 / I)), 0.58 of the translational 2 sqrt(m / k_n)
// for c = 3a. The check reports it to 1e-6 (and twice the compliance between two particles);
// a sphere gets no such report (its normals pass through the centre). Past it the contact
// gains energy: the spheroid set down on the floor at the tilt of that lever (tan^2 alpha =
// c / a from the vertical), e = 1, friction 0, topples, and energy conservation bounds its
// speed by sqrt(2 g (h - a)) (0.12 m/s); in 1000 steps of 0.8 times the critical step it stays
// below that (measured 0.075 m/s), at 1.2 times (0.69 of the translational step, which the
// check passes) it exceeds twice that (0.30 m/s).
TEST(Limits, AContactTurningAnElongatedParticleHasTheStifferCriticalStep) {
  const double a = 1e-3, c = 3e-3, rho = 700.0, k_n = 1000.0;
  const double m = rho * 4.0 / 3.0 * M_PI * a * a * c, I = m * (a * a + c * c) / 5.0;
  const double w = 1.0 / m + (c - a) * (c - a) / I;
  const double wall_critical = 2.0 / std::sqrt(k_n * w);
  const double pair_critical = 2.0 / std::sqrt(2.0 * k_n * w);
  DemCase spheroid = one_type_case(ShapeParams{a, a, c, 2.0, 2.0}, rho, 1, 1e-5);
  spheroid.walls.push_back(Wall{});
  spheroid.walls.back().name = "floor";
  const std::vector<LimitReport> limits = dem_limits(spheroid);
  const LimitReport* pp =
      find(limits, "dem.dt against the critical step of a particle-particle contact turning");
  const LimitReport* pw =
      find(limits, "dem.dt against the critical step of a particle-wall contact turning");
  ASSERT_NE(pp, nullptr);
  ASSERT_NE(pw, nullptr);
  EXPECT_TRUE(pw->hard);
  EXPECT_NEAR(pw->limit, wall_critical, 1e-6 * wall_critical);
  EXPECT_NEAR(pp->limit, pair_critical, 1e-6 * pair_critical);
  const LimitReport* translational = find(limits, "dem.dt against the critical step (particle-wall");
  ASSERT_NE(translational, nullptr);
  EXPECT_NEAR(translational->limit, 2.0 * std::sqrt(m / k_n), 1e-9 * translational->limit);
  std::printf("  critical steps: translation %.4g s, turning at the lever arm %.4g s (%.3f of it)\n",
              translational->limit, pw->limit, pw->limit / translational->limit);

  DemCase sphere = one_type_case(ShapeParams{a, a, a, 2.0, 2.0}, rho, 1, 1e-5);
  EXPECT_EQ(find(dem_limits(sphere), "dem.dt against the critical step of a particle-particle contact turning"),
            nullptr);

  const double tilt = std::atan(std::sqrt(c / a));
  double bound = 0.0;
  const double stable = toppling_speed(0.8 * wall_critical, tilt, &bound);
  const double unstable = toppling_speed(1.2 * wall_critical, tilt, &bound);
  std::printf("  toppling from the largest lever's tilt, largest speed: %.3g m/s at 0.8 x the "
              "critical step, %.3g m/s at 1.2 x (the fall gives %.3g m/s at most)\n",
              stable, unstable, bound);
  EXPECT_LT(1.2 * wall_critical, translational->limit);
  EXPECT_LT(stable, bound);
  EXPECT_GT(unstable, 2.0 * bound);
}

/// The box grid [0, 12 mm]^3 of 3 x 3 x 3 cubes of 4 mm as the DEM sees it.
FluidMesh box_grid() {
  FluidMesh m;
  const int n = 3;
  const double h = 4e-3;
  m.cell_count = n * n * n;
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        m.centres.emplace_back((i + 0.5) * h, (j + 0.5) * h, (k + 0.5) * h);
        m.volumes.push_back(h * h * h);
        m.lattice_cell.push_back(i + n * (j + n * k));
      }
    }
  }
  m.bounds_hi = Vec3::Constant(n * h);
  m.lattice_spacing = Vec3::Constant(h);
  m.lattice_dims = {n, n, n};
  return m;
}

struct VoidageResult {
  std::vector<double> voidage;
  double min = 1.0;
  double solid = 0.0;  // m^3 deposited
};

/// 72 of the paper's cylinders (2 x 6 mm, s1 = 20) side by side along z on a 2 mm square
/// lattice, two layers (z in [0, 6] and [6, 12] mm), in the 4 mm cells: a packed bed whose
/// particles are longer than the cells. Voidage with `sub` sub-particles per particle.
VoidageResult packed_voidage(int sub) {
  ParticleType t{Shape(ShapeParams{1e-3, 1e-3, 3e-3, 20.0, 2.0})};
  t.name = "pins";
  t.subparticles = sub;
  Engine eng({light_material(700.0)}, {t}, {}, quiet_settings(1e-5, Vec3::Zero(), Vec3::Constant(0.012)));
  for (int layer = 0; layer < 2; ++layer) {
    for (int j = 0; j < 6; ++j) {
      for (int i = 0; i < 6; ++i) {
        eng.add_particle(0, Vec3((1 + 2 * i) * 1e-3, (1 + 2 * j) * 1e-3, (3 + 6 * layer) * 1e-3),
                         Quat::Identity(), Vec3::Zero(), Vec3::Zero(), 300.0);
      }
    }
  }
  Coupler coupler(box_grid(), eng);
  coupler.map(eng);
  ExchangeFields f;
  f.resize(coupler.mesh().cell_count);
  coupler.deposit_voidage(eng, f);
  VoidageResult r;
  r.voidage = f.voidage;
  r.min = f.min_voidage;
  for (std::size_t c = 0; c < f.voidage.size(); ++c) r.solid += (1.0 - f.voidage[c]) * 64e-9;
  return r;
}

// Scenario: whole-particle voidage (the centroid's cell takes all of it) breaks when particles
// are longer than the cells: a layer of 6 mm cylinders in 4 mm cells puts four whole particles
// (4 x 18.6 mm^3) into 64 mm^3 cells, voidage < 0 (what the run's voidage watch stops on);
// with 6 sub-particles (1 mm slabs, on the cell faces) every cell's voidage is valid and within
// 0.02 of the sharp cylinders' exact 1 - 4 pi (1 mm)^2 4 mm / 64 mm^3 = 0.2146 (the s1 = 20
// ends are a little rounded: more void near z = 0, 6, 12 mm), and both methods deposit the
// particles' whole volume (1e-12 relative). The check warns for both (V_sub / V_cell = 0.29
// and 0.05, above the flicker limit 0.02) and refuses a whole particle larger than the cell
// (2 mm cells: 18.6 > 8 mm^3) but not its 6 slabs (3.1 mm^3).
TEST(Limits, SubParticleVoidageStaysValidWhereWholeParticleVoidageBreaks) {
  const Shape pin(ShapeParams{1e-3, 1e-3, 3e-3, 20.0, 2.0});
  const VoidageResult whole = packed_voidage(1), slabs = packed_voidage(6);
  EXPECT_LT(whole.min, 0.0);
  EXPECT_NEAR(whole.solid, 72 * pin.volume(), 1e-12 * 72 * pin.volume());
  EXPECT_NEAR(slabs.solid, 72 * pin.volume(), 1e-12 * 72 * pin.volume());
  const double exact = 1.0 - 4.0 * M_PI * 1e-6 * 4e-3 / 64e-9;
  for (std::size_t c = 0; c < slabs.voidage.size(); ++c) {
    EXPECT_GT(slabs.voidage[c], 0.0) << "cell " << c;
    EXPECT_LE(slabs.voidage[c], 1.0) << "cell " << c;
    EXPECT_NEAR(slabs.voidage[c], exact, 0.02) << "cell " << c;
  }
  CouplingScene s;
  s.backend = "builtin";
  s.velocity = 1.0;
  s.temperature = 300.0;
  s.min_cell_volume = 64e-9;
  s.mesh_source = "the test's box grid";
  for (double cell : {4e-3, 2e-3}) {
    s.min_cell_volume = cell * cell * cell;
    for (int sub : {1, 6}) {
      const std::vector<LimitReport> limits =
          coupling_limits(one_type_case(pin.params(), 700.0, sub, 1e-5), s);
      const LimitReport* hard = find(limits, "largest sub-particle of 'pins'");
      ASSERT_NE(hard, nullptr);
      EXPECT_EQ(hard->key, "particles.pins.subparticles");
      EXPECT_TRUE(hard->hard);
      EXPECT_EQ(hard->violated, sub == 1 && cell < 3e-3) << sub << " sub-particles, cell " << cell;
      const LimitReport* noise = find(limits, "voidage step of one sub-particle");
      ASSERT_NE(noise, nullptr);
      EXPECT_TRUE(noise->violated);
      // The largest slab: the whole particle, or a middle slab, where the s1 = 20 cylinder is
      // the sharp one to (1/3)^20.
      const double largest = sub == 1 ? pin.volume() : M_PI * 1e-6 * 1e-3;
      EXPECT_NEAR(noise->value, largest / s.min_cell_volume, 1e-6 * noise->value);
    }
  }
}

// Scenario: a cell face through voxel centres (the fluidized bed's O-grid core: 6.67 mm cells,
// 1.9 mm voxels, 3.5 voxels a cell). Two 7 x 4 x 4 mm cells side by side in x on a lattice of
// 2 mm voxels: the voxel centred on the face at x = 7 mm goes whole to the first cell (the tie
// of OpenFOAM's findCell), which therefore places the sub-particles of x in [0, 8] mm, the
// second those of [8, 14] mm. A uniform bed of 0.4 mm spheres (two columns per voxel, solid
// fraction phi = v / 1 mm^3 = 0.268 everywhere) must show its solid fraction in both cells
// (to 1e-12). Divided by the cells' own 112 mm^3, the first would read 8/7 phi and the second
// 6/7 phi: what put voidages of 0.003 into the fluidized bed's core cells and blew up the gas.
// On a box grid whose voxels tile the cells the voidage volumes are the cells' volumes, bit for
// bit. (Then the same with the cells' faces: exact and conservative.)
TEST(Limits, VoidageIsTheSolidFractionWhereTheLatticeVoxelsDoNotTileTheCells) {
  FluidMesh m;
  m.cell_count = 2;
  m.volumes = {112e-9, 112e-9};
  m.centres = {Vec3(3.5e-3, 2e-3, 2e-3), Vec3(10.5e-3, 2e-3, 2e-3)};
  m.bounds_hi = Vec3(14e-3, 4e-3, 4e-3);
  m.lattice_spacing = Vec3::Constant(2e-3);
  m.lattice_dims = {7, 2, 2};
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < 2; ++j) {
      for (int i = 0; i < 7; ++i) m.lattice_cell.push_back(i <= 3 ? 0 : 1);
    }
  }
  const std::vector<double> sampled = m.voidage_volumes();
  EXPECT_NEAR(sampled[0], 128e-9, 1e-21);
  EXPECT_NEAR(sampled[1], 96e-9, 1e-21);

  const double r = 0.4e-3;
  ParticleType t{Shape(ShapeParams{r, r, r, 2.0, 2.0})};
  t.name = "beads";
  Engine eng({light_material(700.0)}, {t}, {},
             quiet_settings(1e-5, Vec3::Zero(), Vec3(14e-3, 4e-3, 4e-3)));
  for (int k = 0; k < 4; ++k) {
    for (int j = 0; j < 4; ++j) {
      for (int i = 0; i < 14; ++i) {
        eng.add_particle(0, Vec3((i + 0.5) * 1e-3, (j + 0.5) * 1e-3, (k + 0.5) * 1e-3),
                         Quat::Identity(), Vec3::Zero(), Vec3::Zero(), 300.0);
      }
    }
  }
  const double phi = t.shape.volume() / 1e-9;
  Coupler coupler(m, eng);
  coupler.map(eng);
  ExchangeFields f;
  f.resize(2);
  coupler.deposit_voidage(eng, f);
  EXPECT_NEAR(f.voidage[0], 1.0 - phi, 1e-12);
  EXPECT_NEAR(f.voidage[1], 1.0 - phi, 1e-12);

  const FluidMesh box = box_grid();
  const std::vector<double> tiled = box.voidage_volumes();
  for (std::size_t c = 0; c < box.cell_count; ++c) EXPECT_EQ(tiled[c], box.volumes[c]) << c;

  // With the cells' faces (what bedsimFoam sends) the same lattice only starts the search:
  // a point is walked across the face it lies beyond, into its own cell. Each cell then holds
  // exactly the beads of its 7 mm (both at the bed's solid fraction, to 1e-12), and the solid
  // the gas sees, sum (1 - eps) V, is the beads' volume (1e-12): unbiased and conservative.
  FluidMesh exact = m;
  auto face = [&exact](double nx, double ny, double nz, double d, std::int32_t across) {
    exact.face_plane.insert(exact.face_plane.end(), {nx, ny, nz, d});
    exact.face_neighbour.push_back(across);
  };
  exact.face_offset = {0};
  for (int c = 0; c < 2; ++c) {
    face(1, 0, 0, (7 + 7 * c) * 1e-3, c == 0 ? 1 : -1);
    face(-1, 0, 0, -7 * c * 1e-3, c == 0 ? -1 : 0);
    face(0, 1, 0, 4e-3, -1);
    face(0, -1, 0, 0.0, -1);
    face(0, 0, 1, 4e-3, -1);
    face(0, 0, -1, 0.0, -1);
    exact.face_offset.push_back(exact.face_neighbour.size());
  }
  ASSERT_EQ(exact.validate(), "");
  EXPECT_EQ(exact.lattice_cell_of(Vec3(7.5e-3, 1e-3, 1e-3)), 0);  // the voxel on the face
  EXPECT_EQ(exact.cell_of(Vec3(7.5e-3, 1e-3, 1e-3)), 1);
  EXPECT_EQ(exact.cell_of(Vec3(6.5e-3, 1e-3, 1e-3)), 0);
  EXPECT_EQ(exact.cell_of(Vec3(14.5e-3, 1e-3, 1e-3)), -1);  // beyond the lattice and the mesh
  EXPECT_EQ(exact.voidage_volumes(), exact.volumes);
  Coupler walked(exact, eng);
  walked.map(eng);
  walked.deposit_voidage(eng, f);
  EXPECT_NEAR(f.voidage[0], 1.0 - phi, 1e-12);
  EXPECT_NEAR(f.voidage[1], 1.0 - phi, 1e-12);
  const double solid = (1.0 - f.voidage[0]) * 112e-9 + (1.0 - f.voidage[1]) * 112e-9;
  EXPECT_NEAR(solid, 224 * t.shape.volume(), 1e-12 * solid);
  // A broken face list is refused with what is wrong.
  FluidMesh broken = exact;
  broken.face_neighbour[0] = 7;
  EXPECT_NE(broken.validate().find("face 0 names neighbour cell 7 of 2"), std::string::npos)
      << broken.validate();
}

// Scenario: the gas lift the check estimates for a packed bed (the model's drag at voidage 0.4
// over the weight less buoyancy) against the minimum fluidization velocity of Wen & Yu (Chem.
// Eng. Prog. Symp. Ser. 62 (1966) 100: Re_mf = sqrt(33.7^2 + 0.0408 Ar) - 33.7, a correlation
// of measured beds), for glass spheres (2500 kg/m^3) of 0.5 to 6 mm in air at 300 K (Re_mf 6
// to 900). The check says "stays fixed" below a lift of 1 and "fluidizes" above: asserted is
// that this is right outside a factor 2 of the correlation's U_mf (lift < 1 at U_mf / 2, > 1 at
// 2 U_mf, rising with U) and that the lift at U_mf is within a factor 2 of 1. Measured there:
// 0.66 to 0.94, below 1 because the drag law of MODEL.md 5 falls below Ergun's in a packed bed
// at moderate Re. At Re -> 0 and eps = 0.4 it is within 5 % of
// Ergun (3 pi eps^-(gamma + 1) mu U d = 700 mu U d per particle with gamma = 3.7, against
// 25 pi (1 - eps) / eps^3 = 736), but Di Felice's exponent (fitted to suspensions) drops to 3.05
// near Re = 30, where Ergun's inertial term adds: measured 0.66 at Re_mf 7, 0.94 at 900 (issue
// 6 found the same 20 % below Ergun at Re 280).
TEST(Limits, PackedBedLiftIsAboutOneAtTheWenYuMinimumFluidization) {
  CouplingScene s;
  s.backend = "builtin";
  s.temperature = 300.0;
  const double rho = 101325.0 * 0.0289647 / (8.314462618 * 300.0);
  const double mu = 7.21e-7 + 300.0 * (6.42e-8 + 300.0 * (-3.65e-11 + 300.0 * 1.61e-14));
  for (double d : {0.5e-3, 1e-3, 3e-3, 6e-3}) {
    DemCase c = one_type_case(ShapeParams{d / 2, d / 2, d / 2, 2.0, 2.0}, 2500.0, 1, 1e-5);
    c.settings.gravity = Vec3(0, 0, -9.81);
    const double Ar = d * d * d * rho * (2500.0 - rho) * 9.81 / (mu * mu);
    const double U_mf = (std::sqrt(33.7 * 33.7 + 0.0408 * Ar) - 33.7) * mu / (rho * d);
    s.velocity = U_mf;
    const double at_mf = packed_lift_ratio(c, c.types[0], s);
    std::printf("d = %.1f mm: U_mf = %.3f m/s (Re_mf %.0f), lift at U_mf %.3f\n", 1e3 * d, U_mf,
                rho * U_mf * d / mu, at_mf);
    EXPECT_GT(at_mf, 0.5) << "d = " << d;
    EXPECT_LT(at_mf, 2.0) << "d = " << d;
    s.velocity = 0.5 * U_mf;
    const double half = packed_lift_ratio(c, c.types[0], s);
    EXPECT_LT(half, 1.0) << "d = " << d;
    EXPECT_LT(half, at_mf) << "d = " << d;
    s.velocity = 2.0 * U_mf;
    EXPECT_GT(packed_lift_ratio(c, c.types[0], s), 1.0) << "d = " << d;
  }
}

}  // namespace
}  // namespace bedsim::dem

namespace bedsim::dem {
namespace {

// Scenario: a particle none of whose sub-particles lies in a fluid cell (the coupler then
// leaves its gas state all zero: no density, viscosity, voidage) feels no gas: drag,
// buoyancy and convection are zero and it keeps its velocity and temperature, finite. Before
// the fix its Reynolds number was 0/0: a full-size fluidized bed stopped at its first coupled
// step with a non-finite position (a pellet in the sliver between the O-grid's facets and the
// column wall), while a particle in the gas next to it is dragged as before.
TEST(Limits, AParticleOutsideTheFluidMeshFeelsNoGasAndStaysFinite) {
  const double r = 1e-3;
  ParticleType t{Shape(ShapeParams{r, r, 3 * r, 20.0, 2.0})};
  t.name = "pellet";
  DemSettings settings = quiet_settings(4e-5, Vec3::Constant(-0.05), Vec3::Constant(0.05));
  settings.heat.enabled = true;
  settings.heat.convection = true;
  Engine eng({light_material(700.0)}, {t}, {}, settings);
  eng.add_particle(0, Vec3(-0.02, 0, 0), Quat::Identity(), Vec3(0.1, 0, 0), Vec3::Zero(), 300.0);
  eng.add_particle(0, Vec3(0.02, 0, 0), Quat::Identity(), Vec3(0.1, 0, 0), Vec3::Zero(), 300.0);
  FluidForcing& f = eng.fluid();
  f.active = true;
  f.resize(2);  // particle 0: all zero, as Coupler::gas_to_particles leaves a particle outside
  set_gas_at(f, 1, GasState{Vec3(0, 0, 1.2), 423.15, 0.83, 2.4e-5, 0.035, 1015.0, 0.5});
  for (int s = 0; s < 5; ++s) eng.step();
  const ParticleArrays& p = eng.particles();
  EXPECT_TRUE(p.x[0].allFinite());
  EXPECT_EQ(p.v[0], Vec3(0.1, 0, 0));
  EXPECT_EQ(p.temperature[0], 300.0);
  EXPECT_EQ(p.beta[0], 0.0);
  EXPECT_EQ(p.hA[0], 0.0);
  EXPECT_GT(p.beta[1], 0.0);
  EXPECT_GT(p.hA[1], 0.0);
  EXPECT_GT(p.v[1].z(), 0.0);
  EXPECT_GT(p.temperature[1], 300.0);
}

}  // namespace
}  // namespace bedsim::dem
