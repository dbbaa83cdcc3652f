#include "engine/engine.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "contact/obb.hpp"
#include "contact/wall_contact.hpp"
#include "engine/rigid_body.hpp"
#include "heat/conduction.hpp"

namespace bedsim::dem {

void FluidForcing::resize(std::size_t n) {
  velocity.resize(n, Vec3::Zero());
  temperature.resize(n, 0.0);
  density.resize(n, 0.0);
  viscosity.resize(n, 0.0);
  conductivity.resize(n, 0.0);
  heat_capacity.resize(n, 0.0);
  voidage.resize(n, 1.0);
}

void ExchangeIntegrals::reset(std::size_t n) {
  elapsed = 0.0;
  beta.assign(n, 0.0);
  beta_v.assign(n, Vec3::Zero());
  buoyancy.assign(n, Vec3::Zero());
  hA.assign(n, 0.0);
  hA_Tp.assign(n, 0.0);
}

Engine::Engine(std::vector<Material> materials, std::vector<ParticleType> types,
               std::vector<Wall> walls, DemSettings settings)
    : materials_(std::move(materials)),
      types_(std::move(types)),
      walls_(std::move(walls)),
      settings_(std::move(settings)) {
  if (types_.empty()) throw std::invalid_argument("Engine: no particle types");
  double r_min = 1e300;
  for (ParticleType& t : types_) {
    if (t.material >= materials_.size()) {
      throw std::invalid_argument("Engine: particle type '" + t.name + "' names material " +
                                  std::to_string(t.material) + " of " +
                                  std::to_string(materials_.size()));
    }
    const double rho = materials_[t.material].density;
    t.mass = rho * t.shape.volume();
    t.inv_mass = 1.0 / t.mass;
    t.inertia = rho * t.shape.inertia_per_density();
    t.inv_inertia = t.inertia.cwiseInverse();
    t.isotropic = t.inertia.maxCoeff() - t.inertia.minCoeff() <= 1e-12 * t.inertia.maxCoeff();
    t.equivalent_radius = 0.5 * t.shape.equivalent_diameter();
    t.drag = DragShape(t.shape.sphericity());
    if (t.clump.active()) {
      t.bounding_radius = t.clump.bounding_radius();
      t.half_extents = t.clump.half_extents();
      t.sphere = false;
      r_min = std::min(r_min, t.clump.radius);
      clumps_ = true;
      clump_max_ = std::max(clump_max_, t.clump.count);
    } else {
      t.bounding_radius = t.shape.bounding_radius();
      t.half_extents = t.shape.half_extents();
      t.sphere = t.shape.is_sphere();
      r_min = std::min(r_min, std::min({t.shape.params().a, t.shape.params().b,
                                        t.shape.params().c}));
    }
  }
  for (const ParticleType& t : types_) {
    if (clumps_ && !t.clump.active()) {
      throw std::invalid_argument(
          "Engine: particle type '" + t.name + "' is a super-ellipsoid in a scene with "
          "multi-sphere types: contacts between the two models are not modelled; give every "
          "type the same contact model");
    }
  }
  for (const Wall& w : walls_) check_wall(w);
  if (settings_.skin <= 0.0) settings_.skin = 0.1 * r_min;
  max_skin_ = r_min;
  settings_.particle_particle.derive();
  settings_.particle_wall.derive();
  thread_stats_.resize(static_cast<std::size_t>(omp_get_max_threads()));
  build_shell_geometry();
}

void Engine::check_wall(const Wall& w) const {
  if (w.material >= materials_.size()) {
    throw std::invalid_argument("Engine: wall '" + w.name + "' names material " +
                                std::to_string(w.material) + " of " +
                                std::to_string(materials_.size()));
  }
}

void Engine::set_wall(std::size_t i, Wall w) {
  if (i >= walls_.size()) {
    throw std::out_of_range("Engine::set_wall: wall " + std::to_string(i) + " of " +
                            std::to_string(walls_.size()));
  }
  check_wall(w);
  walls_[i] = std::move(w);
  // The clearances were measured to the old wall: each particle tests the walls again at its
  // next step and measures them anew.
  std::fill(wall_clear_.begin(), wall_clear_.end(), 0.0);
}

void Engine::build_shell_geometry() {
  const int N = settings_.heat.shells;
  if (N < 2 || N > kMaxShells) {
    throw std::invalid_argument("Engine: heat.shells = " + std::to_string(N) + ", expected 2 to " +
                                std::to_string(kMaxShells));
  }
  shells_on_.assign(materials_.size(),
                    settings_.heat.intra_particle == IntraParticle::Shells ? 1 : 0);
  shell_volume_fraction_.assign(types_.size(), {});
  shell_face_factor_.assign(types_.size(), {});
  for (std::size_t t = 0; t < types_.size(); ++t) {
    // Nodes at r_k = k dr, k = 0 .. N (dr = R / N, R the equal-volume radius); node k owns
    // [(k - 1/2) dr, (k + 1/2) dr] clipped to [0, R]; faces at (k + 1/2) dr.
    const double R = types_[t].equivalent_radius, dr = R / N;
    for (int k = 0; k <= N; ++k) {
      const double lo = std::max(0.0, (k - 0.5) * dr), hi = std::min(R, (k + 0.5) * dr);
      shell_volume_fraction_[t][static_cast<std::size_t>(k)] = (hi * hi * hi - lo * lo * lo) / (R * R * R);
      if (k < N) {
        const double r_f = (k + 0.5) * dr;
        shell_face_factor_[t][static_cast<std::size_t>(k)] = 4.0 * M_PI * r_f * r_f / dr;
      }
    }
  }
}

void Engine::enable_shells(std::size_t material) {
  if (material >= materials_.size()) throw std::out_of_range("Engine::enable_shells: no such material");
  if (shells_on_[material]) return;
  shells_on_[material] = 1;
  for (std::size_t i = 0; i < size(); ++i) {
    if (types_[p_.type[i]].material == material) p_.shell[i].T.fill(p_.temperature[i]);
  }
}

double Engine::mean_temperature(std::size_t i) const {
  const ParticleType& t = types_[p_.type[i]];
  if (!shells_on_[t.material]) return p_.temperature[i];
  const auto& vf = shell_volume_fraction_[p_.type[i]];
  double T = 0.0;
  for (int k = 0; k <= settings_.heat.shells; ++k) {
    T += vf[static_cast<std::size_t>(k)] * p_.shell[i].T[static_cast<std::size_t>(k)];
  }
  return T;
}

double Engine::surface_capacity(std::size_t i) const {
  const ParticleType& t = types_[p_.type[i]];
  const double mc = t.mass * materials_[t.material].heat_capacity;
  if (!shells_on_[t.material]) return mc;
  return mc * shell_volume_fraction_[p_.type[i]][static_cast<std::size_t>(settings_.heat.shells)];
}

void Engine::advance_heat(std::size_t i, double dt, bool exchange) {
  if (exchange) {
    exchange_.hA[i] += dt * p_.hA[i];
    exchange_.hA_Tp[i] += dt * p_.hA[i] * p_.temperature[i];
  }
  p_.e_wall[i] += dt * p_.q_wall[i];
  p_.e_conv[i] += dt * p_.q_conv[i];
  p_.e_pp[i] += dt * p_.q_pp[i];
  update_temperature(i, dt);
}

void Engine::update_temperature(std::size_t i, double dt) {
  const ParticleType& t = types_[p_.type[i]];
  const Material& m = materials_[t.material];
  const double mc = t.mass * m.heat_capacity;
  if (!shells_on_[t.material]) {
    p_.temperature[i] += dt * p_.q_total[i] / mc;
    return;
  }
  // Implicit Euler inside, the boundary heat explicit (of the step's start, as every rate):
  //   C_k (T'_k - T_k) / dt = G_{k-1} (T'_{k-1} - T'_k) + G_k (T'_{k+1} - T'_k) + [k = N] Q,
  // tridiagonal, solved by the Thomas algorithm; the internal fluxes cancel in the sum, so the
  // particle gains exactly Q dt.
  const std::size_t N = static_cast<std::size_t>(settings_.heat.shells);
  const auto& vf = shell_volume_fraction_[p_.type[i]];
  const auto& ff = shell_face_factor_[p_.type[i]];
  std::array<double, kMaxShells + 1>& T = p_.shell[i].T;
  std::array<double, kMaxShells + 1> c_mod{}, d_mod{};
  for (std::size_t k = 0; k <= N; ++k) {
    const double C = mc * vf[k] / dt;
    const double g_left = k > 0 ? m.conductivity * ff[k - 1] : 0.0;
    const double g_right = k < N ? m.conductivity * ff[k] : 0.0;
    const double a = -g_left, b = C + g_left + g_right, c = -g_right;
    const double d = C * T[k] + (k == N ? p_.q_total[i] : 0.0);
    const double denom = k > 0 ? b - a * c_mod[k - 1] : b;
    c_mod[k] = c / denom;
    d_mod[k] = (k > 0 ? d - a * d_mod[k - 1] : d) / denom;
  }
  T[N] = d_mod[N];
  for (std::size_t k = N; k-- > 0;) T[k] = d_mod[k] - c_mod[k] * T[k + 1];
  p_.temperature[i] = T[N];
}

Engine::DeepestOverlap Engine::deepest_overlap() const {
  DeepestOverlap d;
  if (pair_touching_.size() != list_.pair_count()) return d;
  const auto& second = list_.second();
  for (std::size_t i = 0; i < size(); ++i) {
    for (std::uint32_t p = list_.begin(i); p < list_.end(i); ++p) {
      if (!pair_touching_[p]) continue;
      const std::uint32_t j = second[p];
      const double r = std::min(types_[p_.type[i]].equivalent_radius, types_[p_.type[j]].equivalent_radius);
      const double ratio = pair_result_[p].overlap / r;
      if (ratio > d.ratio) {
        d.ratio = ratio;
        d.overlap = pair_result_[p].overlap;
        d.id_i = p_.id[i];
        d.id_j = p_.id[j];
        d.point = pair_result_[p].point;
      }
    }
  }
  return d;
}

std::vector<double> Engine::biot_by_material() const {
  std::vector<double> bi(materials_.size(), 0.0);
  for (std::size_t i = 0; i < size(); ++i) {
    const ParticleType& t = types_[p_.type[i]];
    const double h = p_.hA[i] / t.shape.surface_area();
    bi[t.material] = std::max(bi[t.material], h * t.shape.equivalent_diameter() /
                                                  materials_[t.material].conductivity);
  }
  return bi;
}

std::size_t Engine::add_particle(std::uint16_t type, const Vec3& x, const Quat& q, const Vec3& v,
                                 const Vec3& omega, double temperature) {
  if (type >= types_.size()) throw std::out_of_range("Engine::add_particle: unknown type");
  if (frozen_) throw std::logic_error("Engine::add_particle: the bed is frozen (thaw() first)");
  const std::size_t i = p_.size();
  p_.visit([&](auto& a) { a.resize(i + 1); });
  const ParticleType& t = types_[type];
  p_.id[i] = next_id_++;
  p_.type[i] = type;
  p_.x[i] = x;
  p_.v[i] = v;
  p_.q[i] = q.normalized();
  p_.R[i] = p_.q[i].toRotationMatrix();
  // L = R I_b R^T omega
  p_.L[i] = p_.R[i] * t.inertia.cwiseProduct(p_.R[i].transpose() * omega);
  p_.omega[i] = omega;
  p_.F[i].setZero();
  p_.T[i].setZero();
  p_.temperature[i] = temperature;
  p_.shell[i].T.fill(temperature);
  p_.beta_v[i].setZero();
  p_.buoyancy[i].setZero();
  radius_.push_back(t.bounding_radius);
  sweep_.push_back(0.0);
  wall_clear_.push_back(0.0);
  fluid_.resize(i + 1);
  exchange_.reset(i + 1);
  wall_state_.resize((i + 1) * walls_.size());
  if (clumps_) {
    wall_sub_xi_.resize((i + 1) * walls_.size() * static_cast<std::size_t>(clump_max_),
                        Vec3::Zero());
  }
  forces_ready_ = false;
  return i;
}

namespace {
// Below this many particles the loops run on one thread: a parallel region costs more than
// the work (and much more on a loaded machine, where spinning threads lose their cores).
constexpr std::size_t kParallelParticles = 512;
// The share of a measured gap a pair's clearance keeps (the rest absorbs round-off in the gap
// and in the sweeps).
constexpr double kGapShare = 0.999;
// The pair pass asks for the records of the pair this many places ahead (prefetch_record):
// in a bed whose pair records outgrow the caches (108,000 particles: 450 MB) the pass waited
// on them, and the writes of its results on a read of their lines first (docs/performance.md,
// "Pair records fetched ahead"). 4 to 16 time alike. Where every pair is two spheres (a few
// nanoseconds each) and the records and results of all pairs take less than kFetchAheadBytes,
// the hints' instructions only cost where the records stay in the caches (4-8 % of the peer
// benchmark's step, 3000 spheres, 1 thread). Pairs that go to the narrow phase take them
// always: what stays in the caches is the machine's, not the bed's (the 3000-cylinder fixed
// bed's 16 MB gained nothing on one VM and 1.07-1.09x on 2 threads, 1.31x on 1, on another,
// where the pass waited on each pair's clearance: "Pair records fetched ahead wherever pairs
// are solved").
constexpr std::uint32_t kFetchAhead = 8;
constexpr std::size_t kFetchAheadBytes = std::size_t{32} << 20;
// A hint to bring every cache line of `record` into the cache for writing (no effect on any
// result).
template <class T>
inline void prefetch_record(const T& record) {
  constexpr std::size_t kCacheLine = 64;
  const char* at = reinterpret_cast<const char*>(&record);
  for (std::size_t b = 0; b < sizeof(T); b += kCacheLine) __builtin_prefetch(at + b, 1);
  __builtin_prefetch(at + sizeof(T) - 1, 1);  // the last line, where the record straddles one
}

// A particle's force, torque and heat summed over its touching pairs, component by component,
// with the products and differences of Eigen's `cross`, `-=` and `+=` in their order (the same
// bits): written on 3-vectors, the compiler stored two components of each sum and loaded them
// back as one packed pair, a load the store buffer cannot forward (38 % of the particle pass's
// own samples on the settled fixed bed). The pair pass adds the pairs that list the particle
// first as it finishes each, while their results are in the cache (read back by the particle
// pass they were half of that pass's time in the fluidizing bed), the particle pass the pairs
// that list it second: the order of the sums as before (docs/performance.md, "Pair records
// fetched ahead wherever pairs are solved").
struct PairSums {
  double f0, f1, f2, t0, t1, t2, q;
  PairSums(const Vec3& F, const Vec3& T, double q_pp)
      : f0(F[0]), f1(F[1]), f2(F[2]), t0(T[0]), t1(T[1]), t2(T[2]), q(q_pp) {}
  // s = -1 on the pair's first member, +1 on its second (-1 * y is exactly -y, and x + -y is
  // x - y); x: the member's centre; couple: the clumps' couples are in the results. (A
  // template: the engine's PairResult is private to it.)
  template <class Result>
  void add(const Result& pr, const Vec3& x, double s, bool couple) {
    const Vec3& f = pr.force;
    const double r0 = pr.point[0] - x[0], r1 = pr.point[1] - x[1], r2 = pr.point[2] - x[2];
    f0 += s * f[0];
    f1 += s * f[1];
    f2 += s * f[2];
    t0 += s * (r1 * f[2] - r2 * f[1]);
    t1 += s * (r2 * f[0] - r0 * f[2]);
    t2 += s * (r0 * f[1] - r1 * f[0]);
    if (couple) {
      t0 += s * pr.couple[0];
      t1 += s * pr.couple[1];
      t2 += s * pr.couple[2];
    }
    q -= s * pr.heat;
  }
  Vec3 force() const { return Vec3(f0, f1, f2); }
  Vec3 torque() const { return Vec3(t0, t1, t2); }
};
}  // namespace

void Engine::step() {
  if (frozen_) throw std::logic_error("Engine::step: the bed is frozen (frozen_step() or thaw())");
  const double dt = settings_.dt;
  const double hdt = 0.5 * dt;
  const std::size_t n = size();
  const bool parallel = n >= kParallelParticles;
  if (!forces_ready_) compute_forces(true);
  const double t0 = omp_get_wtime();

  // 1. Half kick and drift (velocity Verlet); note whether the Verlet list is still valid.
  const bool exchange = fluid_.active;
  const bool implicit_drag = exchange && settings_.drag_scheme == DragScheme::SemiImplicit;
  const bool list_valid = list_.built_for(n);
  int moved = list_valid ? 0 : 1;
#pragma omp parallel for schedule(static) reduction(| : moved) if (parallel)
  for (std::size_t i = 0; i < n; ++i) {
    const ParticleType& t = types_[p_.type[i]];
    kick(i, t.inv_mass, hdt, exchange, implicit_drag);
    const Quat q_start = p_.q[i];
    p_.omega[i] = t.isotropic
                      ? drift_isotropic(p_.x[i], p_.q[i], p_.R[i], p_.v[i], p_.L[i], t.inv_inertia[0], dt)
                      : drift(p_.x[i], p_.q[i], p_.R[i], p_.v[i], p_.L[i], t.inv_inertia, dt);
    // A point at distance <= r from the centre moves at most |dx| + 2 r sin(theta / 2) in a
    // step that rotates by theta, and cos(theta / 2) = |q_start . q| for unit quaternions.
    const double c = std::min(1.0, std::abs(q_start.dot(p_.q[i])));
    sweep_[i] = dt * p_.v[i].norm() + 2.0 * radius_[i] * std::sqrt(1.0 - c * c);
    if (list_valid && list_.moved_too_far(i, p_.x[i])) moved = 1;
  }
  ++clock_steps_;
  ++steps_;
  counters_.seconds_integration += omp_get_wtime() - t0;

  // 2-4. Forces at the new positions (half-step velocities).
  compute_forces(moved != 0);
  const double t1 = omp_get_wtime();

  // 5. Second half kick; angular velocity from the kicked angular momentum; temperatures by
  // explicit Euler with the heat rates of the step's start temperatures (Eq. 4).
  const bool heat = settings_.heat.enabled;
#pragma omp parallel for schedule(static) if (parallel)
  for (std::size_t i = 0; i < n; ++i) {
    const ParticleType& t = types_[p_.type[i]];
    kick(i, t.inv_mass, hdt, exchange, implicit_drag);
    p_.omega[i] = t.isotropic ? Vec3(t.inv_inertia[0] * p_.L[i])
                              : Vec3(p_.R[i] * t.inv_inertia.cwiseProduct(p_.R[i].transpose() * p_.L[i]));
    if (heat) advance_heat(i, dt, exchange);
  }
  if (exchange) exchange_.elapsed += dt;
  counters_.seconds_integration += omp_get_wtime() - t1;
}

void Engine::kick(std::size_t i, double inv_mass, double hdt, bool exchange, bool implicit_drag) {
  if (implicit_drag) {
    // F holds beta (u - v_e) with v_e the velocity of the force evaluation, and beta_v =
    // beta v_e: the drag on the kicked velocity instead, beta (u - v'), gives
    // v' = (v + h/m (F + beta v_e)) / (1 + h beta / m); the gas is owed h beta v'.
    const double beta = p_.beta[i];
    p_.v[i] = (p_.v[i] + (hdt * inv_mass) * (p_.F[i] + p_.beta_v[i])) / (1.0 + hdt * inv_mass * beta);
    p_.L[i] += hdt * p_.T[i];
    exchange_.beta[i] += hdt * beta;
    exchange_.beta_v[i] += (hdt * beta) * p_.v[i];
    exchange_.buoyancy[i] += hdt * p_.buoyancy[i];
    return;
  }
  half_kick(p_.v[i], p_.L[i], p_.F[i], p_.T[i], inv_mass, hdt);
  if (exchange) {
    exchange_.beta[i] += hdt * p_.beta[i];
    exchange_.beta_v[i] += hdt * p_.beta_v[i];
    exchange_.buoyancy[i] += hdt * p_.buoyancy[i];
  }
}

void Engine::refresh_dashpots() {
  const std::size_t nt = types_.size();
  dashpots_.resize(nt * nt + nt);
  for (std::size_t a = 0; a < nt; ++a) {
    for (std::size_t b = 0; b < nt; ++b) {
      const double ma = types_[a].mass, mb = types_[b].mass;
      dashpots_[a * nt + b] = dashpot(settings_.particle_particle, ma * mb / (ma + mb));
    }
    dashpots_[nt * nt + a] = dashpot(settings_.particle_wall, types_[a].mass);
  }
}

void Engine::compute_forces(bool rebuild) {
  const double t0 = omp_get_wtime();
  refresh_dashpots();
  if (rebuild || !list_.built_for(size())) rebuild_list();
  const double t1 = omp_get_wtime();
  pair_pass();
  const double t2 = omp_get_wtime();
  particle_pass();
  counters_.seconds_list += t1 - t0;
  counters_.seconds_pairs += t2 - t1;
  counters_.seconds_particles += omp_get_wtime() - t2;
  forces_ready_ = true;
}

std::string describe_times(const EngineCounters& k) {
  const double total = k.seconds_pairs + k.seconds_particles + k.seconds_list + k.seconds_integration;
  const auto share = [total](double x) { return total > 0.0 ? 100.0 * x / total : 0.0; };
  return fmt::format(
      "DEM steps {:.1f} s: pairs (box tests, contact solver, forces, gravity and fluid "
      "forcing) {:.1f} %, particle pass (second-listed pairs' sums, walls) {:.1f} %, list "
      "rebuilds {:.1f} % ({} builds), integration "
      "{:.1f} %",
      total, share(k.seconds_pairs), share(k.seconds_particles), share(k.seconds_list),
      k.list_builds, share(k.seconds_integration));
}

void Engine::rebuild_list() {
  std::swap(list_, old_list_);
  std::swap(pair_state_, old_pair_state_);
  // The skin grows with the fastest particle so that a pouring bed is not rebuilt every other
  // step: at least settings().skin, enough for about 10 steps of the fastest particle, at most
  // the smallest semi-axis (beyond that the list would hold too many pairs).
  double v2 = 0.0;
  for (const Vec3& v : p_.v) v2 = std::max(v2, v.squaredNorm());
  const double skin = std::clamp(20.0 * std::sqrt(v2) * settings_.dt, settings_.skin,
                                 std::max(settings_.skin, max_skin_));
  list_.build(p_.x, radius_, skin, settings_.domain_lo, settings_.domain_hi);
  NeighborList::transfer(old_list_, old_pair_state_, list_, pair_state_, PairState{});
  if (clumps_) {
    std::swap(sub_springs_, old_sub_springs_);
    NeighborList::transfer(old_list_, old_sub_springs_, list_, sub_springs_,
                           std::vector<SubSpring>{});
  }
  reserve_with_spare(pair_result_, list_.pair_count());
  reserve_with_spare(pair_touching_, list_.pair_count());
  // The results are read only where pair_touching_ is set, which the pair pass sets for the
  // pairs it writes: the entries of another list's pairs may stay (filling them cost a
  // serial pass over 30-50 MB at every rebuild of the fluidized bed).
  pair_result_.resize(list_.pair_count());
  pair_touching_.assign(list_.pair_count(), 0);
  ++counters_.list_builds;
}

void Engine::pair_pass() {
  const std::size_t n = size();
  const double dt = settings_.dt;
  const ContactLaw& law = settings_.particle_particle;
  const NarrowPhaseOptions& opt = settings_.narrow_phase;
  const HeatSettings& heat = settings_.heat;
  const bool conduct = heat.enabled && heat.particle_particle;
  const Vec3 g = settings_.gravity;
  const bool held = forcing_held();
  const auto& second = list_.second();
  const std::size_t pairs = list_.pair_count();
  bool solved = clumps_;  // some pairs go to the narrow phase (or the clumps' sphere pairs)
  for (const ParticleType& t : types_) solved = solved || !t.sphere;
  const bool fetch_ahead =
      solved || pairs * (sizeof(PairState) + sizeof(PairResult)) > kFetchAheadBytes;
  std::uint64_t box_tests = 0, narrow_calls = 0, contacts = 0;
  const std::size_t threads = static_cast<std::size_t>(omp_get_max_threads());
  if (thread_stats_.size() < threads) thread_stats_.resize(threads);
  if (clumps_ && sub_scratch_.size() < threads) sub_scratch_.resize(threads);
  if (clumps_ && sub_springs_.size() != pairs) sub_springs_.resize(pairs);

  // Each thread takes one contiguous share of the particles, the same from step to step: in a
  // bed sorted in space (sort_spatially) that is one region, whose particles and pairs stay in
  // that thread's core's caches (dynamic chunks would move them between the cores each step).
  const std::size_t team = n >= kParallelParticles ? threads : 1;
  if (split_.size() != team + 1 || split_.back() != n) {
    split_.resize(team + 1);
    for (std::size_t t = 0; t <= team; ++t) split_[t] = n * t / team;
  }
  split_busy_.assign(team, 0.0);
#pragma omp parallel reduction(+ : box_tests, narrow_calls, contacts) if (n >= kParallelParticles)
  {
    // Counted on the thread's stack and added once: the per-thread totals lie side by side.
    NarrowPhaseStats stats;
    const std::size_t t = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t T = static_cast<std::size_t>(omp_get_num_threads());
    // Fewer threads than planned where the engine is stepped from inside the caller's own
    // parallel region (engines run side by side; nesting off): equal shares of the team it
    // got, no timing (SortedRunsAreBitIdenticalAcrossThreadCountsAndResumes).
    const bool planned = T == team;
    const std::size_t lo = planned ? split_[t] : n * t / T, hi = planned ? split_[t + 1] : n * (t + 1) / T;
    const double start = omp_get_wtime();
    for (std::size_t i = lo; i < hi; ++i) {
      const ParticleType& ti = types_[p_.type[i]];
      const Pose pose_i{p_.x[i], p_.R[i]};
      // The particle's own forces and its first-listed pairs' (PairSums); the particle pass
      // adds the rest.
      Vec3 F_own = ti.mass * g;
      double q_conv = 0.0;
      if (fluid_.active) fluid_forcing(i, held, F_own, q_conv);
      PairSums sums(F_own, Vec3::Zero(), 0.0);
      for (std::uint32_t p = list_.begin(i); p < list_.end(i); ++p) {
        const std::uint32_t j = second[p];
        if (fetch_ahead && p + kFetchAhead < pairs) {
          prefetch_record(pair_state_[p + kFetchAhead]);
          prefetch_record(pair_result_[p + kFetchAhead]);
        }
        const ParticleType& tj = types_[p_.type[j]];
        PairState& ps = pair_state_[p];
        PairResult& pr = pair_result_[p];
        // Clear by more than the two particles have moved since the gap was measured: they
        // cannot touch (no force, no heat, the state as it was). A gap is a lower bound on the
        // distance (bounding spheres, a box-separating axis, or the slab between two support
        // planes); kGapShare of it is kept against round-off.
        if (ps.clear > 0.0) {
          ps.clear -= sweep_[i] + sweep_[j];
          if (ps.clear > 0.0) continue;
          ps.clear = 0.0;
        }
        ContactPoint cp;
        bool touching = false;
        const Vec3 d = p_.x[j] - p_.x[i];
        const double dist2 = d.squaredNorm();
        if (clumps_) {
          const double reach = ti.bounding_radius + tj.bounding_radius;
          double gap = 0.0;
          if (dist2 < reach * reach) {
            ++narrow_calls;
            std::uint64_t tests = 0;
            touching = clump_pair(i, j, p, dt, pr, sub_scratch_[static_cast<std::size_t>(
                                                      omp_get_thread_num())],
                                  gap, tests);
            box_tests += tests;
          } else {
            gap = std::sqrt(dist2) - reach;
          }
          ps.clear = !touching && gap > 0.0 ? kGapShare * gap : 0.0;
          if (!touching) {
            ps.touching = 0;
            pair_touching_[p] = 0;
            pr = PairResult{};
            continue;
          }
          ++contacts;
          if (conduct) {
            const Material& mi = materials_[ti.material];
            const Material& mj = materials_[tj.material];
            const double R_c = contact_radius(heat.contact_radius, ti.equivalent_radius,
                                              tj.equivalent_radius,
                                              mi.compliance() + mj.compliance(), pr.normal_force,
                                              pr.overlap);
            pr.conductance = conduction_factor(mi.conductivity, mj.conductivity) * R_c;
            pr.heat = pr.conductance * (p_.temperature[j] - p_.temperature[i]);
          }
          ps.touching = 1;
          pair_touching_[p] = 1;
          sums.add(pr, p_.x[i], -1.0, true);
          continue;
        }
        if (ti.sphere && tj.sphere) {
          // Analytic sphere-sphere contact.
          const double ri = ti.shape.params().a, rj = tj.shape.params().a;
          const double rsum = ri + rj;
          if (dist2 < rsum * rsum) {
            const double dist = std::sqrt(dist2);
            cp.normal = d / dist;
            cp.overlap = rsum - dist;
            cp.point = p_.x[i] + (ri - 0.5 * cp.overlap) * cp.normal;
            touching = true;
          } else {
            ps.clear = kGapShare * (std::sqrt(dist2) - rsum);
          }
        } else {
          const double reach = ti.bounding_radius + tj.bounding_radius;
          double gap = 0.0;
          if (dist2 < reach * reach) {
            const Pose pose_j{p_.x[j], p_.R[j]};
            // A pair that touched at the last step goes straight to the narrow phase, which
            // decides (the box test would almost always pass: 4 % of the fixed bed's step).
            const bool box_test = ps.touching == 0;
            box_tests += box_test ? 1 : 0;
            if (!box_test || obb_overlap(ti.shape.half_extents(), pose_i, tj.shape.half_extents(),
                                         pose_j, ps.box_axis, 0.0, &gap)) {
              ++narrow_calls;
              touching = particle_particle(ti.shape, pose_i, tj.shape, pose_j, ps.warm, cp,
                                           stats, opt) == ContactStatus::Touching;
              if (!touching) gap = -cp.overlap;  // the slab between the support planes
            }
          } else {
            gap = std::sqrt(dist2) - reach;
          }
          ps.clear = gap > 0.0 ? kGapShare * gap : 0.0;
        }
        if (!touching) {
          ps.touching = 0;
          pair_touching_[p] = 0;
          ps.xi.setZero();
          pr = PairResult{};
          continue;
        }
        ++contacts;
        const Vec3 v_rel = (p_.v[j] + p_.omega[j].cross(cp.point - p_.x[j])) -
                           (p_.v[i] + p_.omega[i].cross(cp.point - p_.x[i]));
        double f_n = 0.0;
        pr.force = spring_dashpot(law, pair_dashpot(p_.type[i], p_.type[j]), cp.normal, cp.overlap,
                                  v_rel, dt, ps.xi, f_n);
        pr.point = cp.point;
        pr.normal_force = f_n;
        pr.overlap = cp.overlap;
        pr.heat = 0.0;
        pr.conductance = 0.0;
        if (conduct) {
          const Material& mi = materials_[ti.material];
          const Material& mj = materials_[tj.material];
          const double R_c =
              contact_radius(heat.contact_radius, ti.equivalent_radius, tj.equivalent_radius,
                             mi.compliance() + mj.compliance(), f_n, cp.overlap);
          pr.conductance = conduction_factor(mi.conductivity, mj.conductivity) * R_c;
          pr.heat = pr.conductance * (p_.temperature[j] - p_.temperature[i]);
        }
        ps.touching = 1;
        pair_touching_[p] = 1;
        sums.add(pr, p_.x[i], -1.0, false);
      }
      p_.F[i] = sums.force();
      p_.T[i] = sums.torque();
      p_.q_pp[i] = sums.q;
      p_.q_conv[i] = q_conv;
    }
    if (planned) split_busy_[t] = omp_get_wtime() - start;
    thread_stats_[t].add(stats);
  }
  if (team > 1) balance_split(n);
  counters_.pairs = pairs;
  counters_.box_tests = box_tests;
  counters_.narrow_calls = narrow_calls;
  counters_.contacts = contacts;
  counters_.narrow = NarrowPhaseStats{};
  for (const NarrowPhaseStats& s : thread_stats_) counters_.narrow.add(s);
}

void Engine::balance_split(std::size_t n) {
  // The cost per particle taken as uniform within each thread's share (its busy time over its
  // count): the new boundaries cut the total into equal parts, moved half way there (the
  // times are noisy). Only the assignment of work changes, never a result.
  const std::size_t T = split_busy_.size();
  double total = 0.0;
  for (double b : split_busy_) total += b;
  if (!(total > 0.0)) return;
  std::vector<std::size_t>& next = split_next_;  // kept: no allocation per step
  next = split_;
  std::size_t k = 0;        // the share the cut falls in
  double below = 0.0;       // the cost of the shares before it
  for (std::size_t c = 1; c < T; ++c) {
    const double target = total * static_cast<double>(c) / static_cast<double>(T);
    while (k + 1 < T && below + split_busy_[k] < target) below += split_busy_[k++];
    const double width = static_cast<double>(split_[k + 1] - split_[k]);
    const double share = split_busy_[k] > 0.0 ? std::min(1.0, (target - below) / split_busy_[k]) : 0.5;
    const double cut = static_cast<double>(split_[k]) + share * width;
    next[c] = static_cast<std::size_t>(0.5 * (static_cast<double>(split_[c]) + cut) + 0.5);
  }
  for (std::size_t c = 1; c < T; ++c) next[c] = std::clamp(next[c], next[c - 1], n);
  split_.swap(next);
}


bool Engine::sort_if_due(std::uint64_t steps) {
  const std::uint64_t every = settings_.sort_interval;
  if (every == 0 || steps == 0 || size() < settings_.sort_min_particles) return false;
  const std::uint64_t before = steps_ >= steps ? steps_ - steps : 0;
  if (steps_ / every == before / every) return false;
  return sort_spatially();
}

bool Engine::sort_spatially() {
  const std::size_t n = size();
  if (frozen_ || clumps_ || n < 2) return false;
  const double skin = list_.built_for(n) ? list_.skin() : settings_.skin;
  const std::vector<std::uint32_t> order =
      NeighborList::spatial_order(p_.x, radius_, skin, settings_.domain_lo, settings_.domain_hi);
  bool same = true;
  for (std::size_t k = 0; k < n && same; ++k) same = order[k] == k;
  if (same) return false;
  // Every array of n rows of `width` entries (those not in use are empty and stay so).
  const auto permute = [&](auto& a, std::size_t width) {
    if (a.size() != n * width || width == 0) return;
    const auto old = a;
    for (std::size_t k = 0; k < n; ++k) {
      for (std::size_t w = 0; w < width; ++w) a[k * width + w] = old[order[k] * width + w];
    }
  };
  p_.visit([&](auto& a) { permute(a, 1); });
  permute(radius_, 1);
  permute(sweep_, 1);
  permute(wall_clear_, 1);
  permute(wall_state_, walls_.size());
  fluid_.visit([&](auto& a) { permute(a, 1); });
  exchange_.visit([&](auto& a) { permute(a, 1); });
  if (list_.built_for(n)) {
    const std::size_t old_pairs = list_.pair_count();
    std::vector<std::uint32_t> from;
    std::vector<std::uint8_t> swapped;
    list_.permute(order, from, swapped);
    const bool results = pair_result_.size() == old_pairs && pair_touching_.size() == old_pairs;
    std::vector<PairState> state(old_pairs);
    std::vector<PairResult> result(results ? old_pairs : 0);
    std::vector<std::uint8_t> touching(results ? old_pairs : 0);
    const auto& first = list_.first();
    const auto& second = list_.second();
    for (std::size_t q = 0; q < old_pairs; ++q) {
      if (pair_state_.size() == old_pairs) state[q] = pair_state_[from[q]];
      if (results) {
        result[q] = pair_result_[from[q]];
        touching[q] = pair_touching_[from[q]];
      }
      if (!swapped[q]) continue;
      // The spring and the force are the second member's: seen from the other side, opposite.
      PairState& ps = state[q];
      ps.xi = -ps.xi;
      ps.box_axis = 0;  // (a hint: the axis tested first)
      see_from_the_other_side(ps.warm, p_.R[first[q]], p_.R[second[q]]);
      if (results) {
        result[q].force = -result[q].force;
        result[q].heat = -result[q].heat;
        result[q].couple = -result[q].couple;
      }
    }
    pair_state_.swap(state);
    if (results) {
      pair_result_.swap(result);
      pair_touching_.swap(touching);
    }
  }
  split_.clear();  // the costs moved with the particles
  return true;
}

void Engine::particle_pass() {
  const std::size_t n = size();
  const std::size_t n_walls = walls_.size();
  const auto& rev = list_.reverse_pairs();
  std::uint64_t wall_contacts = 0;
#pragma omp parallel for schedule(static) reduction(+ : wall_contacts) if (n >= kParallelParticles)
  for (std::size_t i = 0; i < n; ++i) {
    // The pair pass left the particle's own forces and its first-listed pairs' sums.
    PairSums sums(p_.F[i], p_.T[i], p_.q_pp[i]);
    for (std::uint32_t k = list_.rbegin(i); k < list_.rend(i); ++k) {
      const std::uint32_t p = rev[k];
      if (pair_touching_[p]) sums.add(pair_result_[p], p_.x[i], 1.0, clumps_);
    }
    Vec3 F = sums.force();
    Vec3 T = sums.torque();
    const double q_pp = sums.q;
    double q_wall = 0.0;
    // Walls: skipped while the particle's wall clearance (the least gap to any wall when it
    // was measured, less its sweeps since) is positive, as the pairs' (nothing touches: no
    // force, no heat, no state to change).
    double& clear = wall_clear_[i];
    if (clear > 0.0) clear -= sweep_[i];
    if (n_walls > 0 && !(clear > 0.0)) {
      double least = std::numeric_limits<double>::infinity();
      for (std::size_t w = 0; w < n_walls; ++w) {
        double gap = 0.0;
        wall_contact(i, w, F, T, q_wall, gap);
        wall_contacts += wall_state_[i * n_walls + w].touching;
        least = std::min(least, gap);
      }
      clear = least > 0.0 ? kGapShare * least : 0.0;
    }
    p_.F[i] = F;
    p_.T[i] = T;
    p_.q_pp[i] = q_pp;
    p_.q_wall[i] = q_wall;
    p_.q_total[i] = q_pp + q_wall + p_.q_conv[i];  // (q_conv: the pair pass's)
  }
  counters_.wall_contacts = wall_contacts;
}

namespace {
// A sphere of radius r centred at `centre` against a wall: the contact (normal into the wall)
// when they overlap.
bool sphere_wall_contact(const Wall& wall, const Vec3& centre, double r, ContactPoint& cp) {
  if (wall.kind == Wall::Kind::Plane) {
    const double dist = (centre - wall.point).dot(wall.direction);
    if (!(dist < r)) return false;
    cp.normal = -wall.direction;
    cp.overlap = r - dist;
    cp.point = centre - (r - 0.5 * cp.overlap) * wall.direction;
    return true;
  }
  const Vec3 rel = centre - wall.point;
  const Vec3 radial = rel - rel.dot(wall.direction) * wall.direction;
  const double r_axis = radial.norm();
  if (!(r_axis + r > wall.radius && r_axis > 0.0)) return false;
  cp.normal = radial / r_axis;
  cp.overlap = r_axis + r - wall.radius;
  cp.point = centre + (r - 0.5 * cp.overlap) * cp.normal;
  return true;
}
}  // namespace

void Engine::wall_contact(std::size_t i, std::size_t w, Vec3& F, Vec3& T, double& q_wall,
                          double& gap) {
  const Wall& wall = walls_[w];
  WallState& ws = wall_state_[i * walls_.size() + w];
  const ParticleType& t = types_[p_.type[i]];
  const Vec3& x = p_.x[i];
  // The bounding sphere's distance to the wall: a lower bound on the particle's.
  const Vec3 rel = x - wall.point;
  double r_axis = 0.0;
  Vec3 radial = Vec3::Zero();
  if (wall.kind == Wall::Kind::Plane) {
    gap = rel.dot(wall.direction) - t.bounding_radius;
  } else {
    radial = rel - rel.dot(wall.direction) * wall.direction;
    r_axis = radial.norm();
    gap = wall.radius - r_axis - t.bounding_radius;
  }
  // Conduction through the wall contact: the particle's equal-volume sphere on the wall under
  // the contact's normal force (summed over a clump's spheres).
  const auto conduct = [&](double f_n, double overlap) {
    const HeatSettings& heat = settings_.heat;
    if (!(heat.enabled && heat.particle_wall && wall.thermal == WallThermal::Isothermal)) return;
    const Material& mp = materials_[t.material];
    const Material& mw = materials_[wall.material];
    const double R_c = contact_radius(heat.contact_radius, t.equivalent_radius, 0.0,
                                      mp.compliance() + mw.compliance(), f_n, overlap);
    const double conductance = conduction_factor(mp.conductivity, mw.conductivity) * R_c;
    q_wall += conductance * (wall.temperature - p_.temperature[i]);
    if (capture_wall_conductance_) frozen_wall_conductance_[i * walls_.size() + w] = conductance;
  };
  if (t.clump.active()) {
    double f_n = 0.0, overlap = 0.0;
    ws.touching = clump_wall_contact(i, w, F, T, f_n, overlap) ? 1 : 0;
    if (ws.touching) conduct(f_n, overlap);
    return;
  }
  ContactPoint cp;
  WallPatch patch;  // a flat's foundation (wall_contact.hpp); nothing for spheres
  bool touching = false;
  if (wall.kind == Wall::Kind::Plane) {
    if (gap < 0.0) {
      if (t.sphere) {
        touching = sphere_wall_contact(wall, x, t.shape.params().a, cp);
      } else {
        touching = plane_contact(t.shape, Pose{x, p_.R[i]}, wall.point, wall.direction, cp,
                                 &patch) == ContactStatus::Touching;
      }
    }
  } else {
    if (r_axis + t.bounding_radius > wall.radius) {
      if (t.sphere) {
        touching = sphere_wall_contact(wall, x, t.shape.params().a, cp);
      } else {
        touching = cylinder_inside_contact(t.shape, Pose{x, p_.R[i]}, wall.point, wall.direction,
                                           wall.radius, cp, &patch) == ContactStatus::Touching;
      }
    }
  }
  if (!touching) {
    if (ws.touching) {  // (a wall not touched holds no spring: nothing to write)
      ws.touching = 0;
      ws.xi.setZero();
    }
    return;
  }
  ws.touching = 1;
  // The wall is body B at rest: v_rel = 0 - v_particle(point).
  const Vec3 v_rel = -(p_.v[i] + p_.omega[i].cross(cp.point - x));
  double f_n = 0.0;
  const Dashpot& dashpot = wall_dashpot(p_.type[i]);
  const Vec3 f_wall = spring_dashpot(settings_.particle_wall, dashpot, cp.normal, cp.overlap, v_rel,
                                     settings_.dt, ws.xi, f_n);
  F -= f_wall;
  T -= (cp.point - x).cross(f_wall);
  // The dashpots spread over a flat's wet area: the normal one damps its rocking, the tangential
  // one its spin about the normal (both zero for a curved contact).
  if (!t.sphere) {
    T -= dashpot.c_n * (patch.rocking * p_.omega[i]) +
         (dashpot.c_t * patch.twist * p_.omega[i].dot(cp.normal)) * cp.normal;
  }
  conduct(f_n, cp.overlap);
}

bool Engine::clump_wall_contact(std::size_t i, std::size_t w, Vec3& F, Vec3& T, double& f_n_sum,
                                double& overlap_max) {
  const Wall& wall = walls_[w];
  const ParticleType& t = types_[p_.type[i]];
  const MultiSphere& c = t.clump;
  const Vec3& x = p_.x[i];
  const Vec3 axis = p_.R[i].col(2);
  Vec3* xi = &wall_sub_xi_[(i * walls_.size() + w) * static_cast<std::size_t>(clump_max_)];
  const double r = c.radius;
  if (!wall_state_[i * walls_.size() + w].touching) {
    // Out of the wall's reach altogether (the springs are all zero after a step apart).
    if (wall.kind == Wall::Kind::Plane) {
      if ((x - wall.point).dot(wall.direction) >= t.bounding_radius) return false;
    } else {
      const Vec3 rel = x - wall.point;
      if ((rel - rel.dot(wall.direction) * wall.direction).norm() + t.bounding_radius <= wall.radius) {
        return false;
      }
    }
  }
  bool any = false;
  for (int k = 0; k < c.count; ++k) {
    ContactPoint cp;
    if (!sphere_wall_contact(wall, x + c.z(k) * axis, r, cp)) {
      xi[k].setZero();
      continue;
    }
    any = true;
    const Vec3 v_rel = -(p_.v[i] + p_.omega[i].cross(cp.point - x));
    double f_n = 0.0;
    const Vec3 f_wall = spring_dashpot(settings_.particle_wall, wall_dashpot(p_.type[i]),
                                       cp.normal, cp.overlap, v_rel, settings_.dt, xi[k], f_n);
    F -= f_wall;
    T -= (cp.point - x).cross(f_wall);
    f_n_sum += f_n;
    overlap_max = std::max(overlap_max, cp.overlap);
  }
  return any;
}

bool Engine::clump_pair(std::size_t i, std::size_t j, std::size_t p, double dt, PairResult& pr,
                        std::vector<SubSpring>& scratch, double& gap, std::uint64_t& tests) {
  const ParticleType& ti = types_[p_.type[i]];
  const ParticleType& tj = types_[p_.type[j]];
  const MultiSphere& A = ti.clump;
  const MultiSphere& B = tj.clump;
  const Vec3 &xa = p_.x[i], &xb = p_.x[j];
  const Vec3 ea = p_.R[i].col(2), eb = p_.R[j].col(2);
  // The centres lie on the two axis segments: farther apart than the two radii, no sphere
  // pair can touch, and the excess is a clearance.
  const double rsum = A.radius + B.radius;
  const double seg2 = segment_distance2(xa + A.z(0) * ea, xa + A.z(A.count - 1) * ea,
                                        xb + B.z(0) * eb, xb + B.z(B.count - 1) * eb);
  std::vector<SubSpring>& springs = sub_springs_[p];
  if (seg2 >= rsum * rsum) {
    gap = std::sqrt(seg2) - rsum;
    springs.clear();
    return false;
  }
  gap = 0.0;
  const ContactLaw& law = settings_.particle_particle;
  const Dashpot& damping = pair_dashpot(p_.type[i], p_.type[j]);
  scratch.clear();
  std::size_t old = 0;  // the springs of the last step, in (ia, ib) order: merged
  Vec3 force = Vec3::Zero(), moment_i = Vec3::Zero();
  Vec3 point_sum = Vec3::Zero();
  double f_n_sum = 0.0, overlap_max = 0.0;
  tests += for_each_sphere_contact(
      A, xa, ea, B, xb, eb, [&](int ia, int ib, const Vec3& ca, const Vec3& cb) {
        const Vec3 d = cb - ca;
        const double dist = d.norm();
        if (!(dist > 0.0)) return;  // coincident centres: no direction (not reached in practice)
        SubSpring s;
        s.ia = static_cast<std::uint16_t>(ia);
        s.ib = static_cast<std::uint16_t>(ib);
        const std::uint32_t key = (static_cast<std::uint32_t>(ia) << 16) | s.ib;
        while (old < springs.size() &&
               ((static_cast<std::uint32_t>(springs[old].ia) << 16) | springs[old].ib) < key) {
          ++old;
        }
        if (old < springs.size() && springs[old].ia == s.ia && springs[old].ib == s.ib) {
          s.xi = springs[old].xi;
        }
        const Vec3 n = d / dist;
        s.overlap = rsum - dist;
        const Vec3 point = ca + (A.radius - 0.5 * s.overlap) * n;
        const Vec3 v_rel = (p_.v[j] + p_.omega[j].cross(point - xb)) -
                           (p_.v[i] + p_.omega[i].cross(point - xa));
        double f_n = 0.0;
        const Vec3 f = spring_dashpot(law, damping, n, s.overlap, v_rel, dt, s.xi, f_n);
        force += f;
        moment_i += (point - xa).cross(f);
        point_sum += point;
        f_n_sum += f_n;
        overlap_max = std::max(overlap_max, s.overlap);
        scratch.push_back(s);
      });
  // The new springs become the pair's; the old ones' storage is the next pair's scratch (no
  // copy, no allocation once the capacities have grown).
  springs.swap(scratch);
  if (springs.empty()) return false;  // within reach of the segments, but no sphere pair overlaps
  // One force at the mean contact point plus the couple that makes the moments exact:
  // sum (p_k - x) x f_k = (P - x) x F + C for every x, C = sum (p_k - P) x f_k.
  const Vec3 P = point_sum / static_cast<double>(springs.size());
  pr.force = force;
  pr.point = P;
  pr.couple = moment_i - (P - xa).cross(force);
  pr.normal_force = f_n_sum;
  pr.overlap = overlap_max;
  pr.heat = 0.0;
  pr.conductance = 0.0;
  return true;
}

void Engine::fluid_forcing(std::size_t i, bool held, Vec3& F, double& q_conv) {
  if (!(fluid_.density[i] > 0.0)) {
    // No gas at the particle: none of its sub-particles lies in a fluid cell (the sliver
    // between a faceted mesh and a curved wall, say; the coupler counts them,
    // particles_outside_fluid). It feels no drag, buoyancy or convection: the gas is not there.
    p_.beta[i] = 0.0;
    p_.beta_v[i] = Vec3::Zero();
    p_.buoyancy[i] = Vec3::Zero();
    p_.hA[i] = 0.0;
    return;
  }
  const bool convection = settings_.heat.enabled && settings_.heat.convection;
  if (held) {
    // Past the coupling step's first DEM step: its beta, buoyancy and h A (forcing_held()).
    const double beta = p_.beta[i];
    F += beta * (fluid_.velocity[i] - p_.v[i]) + p_.buoyancy[i];
    p_.beta_v[i] = beta * p_.v[i];
    if (convection) q_conv = p_.hA[i] * (fluid_.temperature[i] - p_.temperature[i]);
    return;
  }
  const ParticleType& t = types_[p_.type[i]];
  const Shape& shape = t.shape;
  const double rho = fluid_.density[i];
  const double mu = fluid_.viscosity[i];
  const double eps = fluid_.voidage[i];
  const double d_p = 2.0 * t.equivalent_radius;
  const Vec3 slip_vec = fluid_.velocity[i] - p_.v[i];
  const double slip = slip_vec.norm();
  // Orientation enters through the direction of the slip in the body frame; at zero slip the
  // direction is immaterial for the force but not for the coefficient sent to the gas: take
  // the gas velocity's direction then, or the axis across gravity.
  Vec3 dir = slip_vec;
  if (!(slip > 0.0)) dir = fluid_.velocity[i].squaredNorm() > 0.0 ? fluid_.velocity[i] : Vec3(0, 0, 1);
  const Vec3 n_body = (p_.R[i].transpose() * dir).normalized();
  const double phi = shape.sphericity();
  // One table lookup for both uses of the shadow.
  const double area = shape.projected_area(n_body);
  const double phi_perp = shape.crosswise_sphericity_of_area(area);
  double beta = 0.0;
  if (fluid_.drag) {
    const double A_ref = fluid_.drag_area == DragReferenceArea::Projected
                             ? area
                             : 0.25 * M_PI * d_p * d_p;
    beta = drag_beta(rho, mu, eps, slip, d_p, t.drag, phi_perp, A_ref);
  }
  const Vec3 F_b = fluid_.buoyancy ? Vec3(-shape.volume() * rho * settings_.gravity)
                                   : Vec3(Vec3::Zero());
  F += beta * slip_vec + F_b;
  p_.beta[i] = beta;
  p_.beta_v[i] = beta * p_.v[i];
  p_.buoyancy[i] = F_b;
  p_.hA[i] = 0.0;
  if (convection) {
    const double k_f = fluid_.conductivity[i];
    const double Re = rho * d_p * eps * slip / mu;
    const double Pr = mu * fluid_.heat_capacity[i] / k_f;
    const double Nu = nusselt(fluid_.nusselt, Re, Pr, phi, phi_perp, eps);
    const double hA = Nu * k_f / d_p * shape.surface_area();
    p_.hA[i] = hA;
    q_conv = hA * (fluid_.temperature[i] - p_.temperature[i]);
  }
}

HeatTotals Engine::heat_totals() const {
  HeatTotals h;
  for (std::size_t i = 0; i < size(); ++i) {
    h.wall += p_.q_wall[i];
    h.convection += p_.q_conv[i];
    h.pp_sum += p_.q_pp[i];
    h.pp_abs += std::abs(p_.q_pp[i]);
    h.wall_energy += p_.e_wall[i];
    h.convection_energy += p_.e_conv[i];
    h.pp_energy += p_.e_pp[i];
  }
  return h;
}

void Engine::reset_heat_integrals() {
  std::fill(p_.e_wall.begin(), p_.e_wall.end(), 0.0);
  std::fill(p_.e_conv.begin(), p_.e_conv.end(), 0.0);
  std::fill(p_.e_pp.begin(), p_.e_pp.end(), 0.0);
}

double Engine::kinetic_energy() const {
  double e = 0.0;
  for (std::size_t i = 0; i < size(); ++i) {
    const ParticleType& t = types_[p_.type[i]];
    e += 0.5 * t.mass * p_.v[i].squaredNorm() + 0.5 * p_.omega[i].dot(p_.L[i]);
  }
  return e;
}

double Engine::gravitational_energy() const {
  double e = 0.0;
  for (std::size_t i = 0; i < size(); ++i) {
    e -= types_[p_.type[i]].mass * settings_.gravity.dot(p_.x[i]);
  }
  return e;
}

double Engine::spring_energy() const {
  double e = 0.0;
  const ContactLaw& pp = settings_.particle_particle;
  // The results are those of the pairs whose touching flag the last pair pass set (the
  // others may hold another list's entries).
  for (std::size_t p = 0; p < pair_result_.size() && p < pair_touching_.size(); ++p) {
    if (!pair_touching_[p]) continue;
    if (clumps_) {
      for (const SubSpring& s : sub_springs_[p]) {
        e += 0.5 * pp.k_n * s.overlap * s.overlap + 0.5 * pp.k_t * s.xi.squaredNorm();
      }
      continue;
    }
    const double d = pair_result_[p].overlap;
    e += 0.5 * pp.k_n * d * d + 0.5 * pp.k_t * pair_state_[p].xi.squaredNorm();
  }
  // Wall springs: the overlap is not stored; recompute cheaply from the wall geometry.
  const ContactLaw& pw = settings_.particle_wall;
  for (std::size_t i = 0; i < size(); ++i) {
    const ParticleType& t = types_[p_.type[i]];
    for (std::size_t w = 0; w < walls_.size(); ++w) {
      if (!wall_state_[i * walls_.size() + w].touching) continue;
      const Wall& wall = walls_[w];
      if (t.clump.active()) {
        const Vec3 axis = p_.R[i].col(2);
        const Vec3* xi = &wall_sub_xi_[(i * walls_.size() + w) * static_cast<std::size_t>(clump_max_)];
        for (int k = 0; k < t.clump.count; ++k) {
          const Vec3 rel = p_.x[i] + t.clump.z(k) * axis - wall.point;
          const double d = wall.kind == Wall::Kind::Plane
                               ? t.clump.radius - rel.dot(wall.direction)
                               : (rel - rel.dot(wall.direction) * wall.direction).norm() +
                                     t.clump.radius - wall.radius;
          if (d > 0.0) e += 0.5 * pw.k_n * d * d + 0.5 * pw.k_t * xi[k].squaredNorm();
        }
        continue;
      }
      ContactPoint cp;
      WallPatch patch;
      const Pose pose{p_.x[i], p_.R[i]};
      const ContactStatus st =
          wall.kind == Wall::Kind::Plane
              ? plane_contact(t.shape, pose, wall.point, wall.direction, cp, &patch)
              : cylinder_inside_contact(t.shape, pose, wall.point, wall.direction, wall.radius,
                                        cp, &patch);
      if (st == ContactStatus::Touching) {
        e += 0.5 * pw.k_n * patch.mean_square_depth +
             0.5 * pw.k_t * wall_state_[i * walls_.size() + w].xi.squaredNorm();
      }
    }
  }
  return e;
}

double Engine::max_speed() const {
  double v2 = 0.0;
  for (const Vec3& v : p_.v) v2 = std::max(v2, v.squaredNorm());
  return std::sqrt(v2);
}

std::size_t Engine::escaped() const {
  std::size_t count = 0;
  const Vec3& lo = settings_.domain_lo;
  const Vec3& hi = settings_.domain_hi;
  for (const Vec3& x : p_.x) {
    if (!((x.array() >= lo.array()).all() && (x.array() <= hi.array()).all())) ++count;
  }
  return count;
}

double Engine::thermal_energy() const {
  double e = 0.0;
  for (std::size_t i = 0; i < size(); ++i) {
    const ParticleType& t = types_[p_.type[i]];
    e += t.mass * materials_[t.material].heat_capacity * mean_temperature(i);
  }
  return e;
}

void Engine::save_state(State& s) const {
  s.clock_steps = clock_steps_;
  s.steps = steps_;
  s.next_id = next_id_;
  s.forces_ready = forces_ready_;
  s.particles = p_;
  s.list_offset = list_.offsets();
  s.list_second = list_.second();
  s.list_reference = list_.reference_positions();
  s.list_skin = list_.skin();
  s.list_builds = list_.builds();
  s.pair_state = pair_state_;
  s.wall_state = wall_state_;
  s.fluid = fluid_;
  s.exchange = exchange_;
  s.shells_on = shells_on_;
  s.frozen = frozen_;
  s.pair_touching = frozen_ ? pair_touching_ : std::vector<std::uint8_t>();
  s.frozen_pair_conductance = frozen_pair_conductance_;
  s.frozen_wall_conductance = frozen_wall_conductance_;
  s.sub_offset.clear();
  s.sub_spring.clear();
  if (clumps_) {
    s.sub_offset.reserve(sub_springs_.size() + 1);
    s.sub_offset.push_back(0);
    for (const auto& v : sub_springs_) {
      s.sub_spring.insert(s.sub_spring.end(), v.begin(), v.end());
      s.sub_offset.push_back(s.sub_spring.size());
    }
  }
  s.wall_sub_xi = wall_sub_xi_;
}

void Engine::load_state(const State& s) {
  const std::size_t n = s.particles.size();
  if (s.wall_state.size() != n * walls_.size()) {
    throw std::invalid_argument("Engine::load_state: wall state of " +
                                std::to_string(s.wall_state.size()) + " entries, expected " +
                                std::to_string(n * walls_.size()));
  }
  for (std::uint16_t type : s.particles.type) {
    if (type >= types_.size()) throw std::invalid_argument("Engine::load_state: unknown type");
  }
  clock_steps_ = s.clock_steps;
  forces_ready_ = s.forces_ready;
  // The pairs' clearances were measured at these positions: nothing has moved since.
  adopt_particles(s);
  list_.restore(s.list_offset, s.list_second, s.list_reference, s.list_skin, s.list_builds);
  pair_state_ = s.pair_state;
  sub_springs_.clear();
  wall_sub_xi_.clear();
  if (clumps_) {
    const std::size_t pairs = list_.pair_count();
    const std::size_t walls_sub = n * walls_.size() * static_cast<std::size_t>(clump_max_);
    if (s.sub_offset.size() != pairs + 1 || s.sub_offset.back() != s.sub_spring.size() ||
        s.wall_sub_xi.size() != walls_sub) {
      throw std::invalid_argument("Engine::load_state: the multi-sphere contact springs do not "
                                  "match the pair list (a state of another contact model?)");
    }
    sub_springs_.resize(pairs);
    for (std::size_t p = 0; p < pairs; ++p) {
      if (s.sub_offset[p] > s.sub_offset[p + 1]) {
        throw std::invalid_argument("Engine::load_state: multi-sphere spring offsets decrease");
      }
      sub_springs_[p].assign(s.sub_spring.begin() + static_cast<std::ptrdiff_t>(s.sub_offset[p]),
                             s.sub_spring.begin() + static_cast<std::ptrdiff_t>(s.sub_offset[p + 1]));
    }
    wall_sub_xi_ = s.wall_sub_xi;
  } else if (!s.sub_offset.empty() || !s.sub_spring.empty() || !s.wall_sub_xi.empty()) {
    throw std::invalid_argument("Engine::load_state: the state holds multi-sphere contact "
                                "springs but this scene has no multi-sphere types");
  }
  // Pair results are recomputed by the next force evaluation; the stored forces F, T and heat
  // rates of the particles carry the last evaluation, which is all the next half kick needs.
  pair_result_.assign(list_.pair_count(), PairResult{});
  pair_touching_.assign(list_.pair_count(), 0);
  wall_state_ = s.wall_state;
  fluid_ = s.fluid;
  exchange_ = s.exchange;
  if (s.shells_on.size() != materials_.size()) {
    throw std::invalid_argument("Engine::load_state: shell flags for " +
                                std::to_string(s.shells_on.size()) + " materials, expected " +
                                std::to_string(materials_.size()));
  }
  shells_on_ = s.shells_on;
  frozen_ = s.frozen;
  frozen_pair_conductance_ = s.frozen_pair_conductance;
  frozen_wall_conductance_ = s.frozen_wall_conductance;
  thermal_rate_max_ = 0.0;
  if (frozen_) {
    if (s.pair_touching.size() != list_.pair_count() ||
        frozen_pair_conductance_.size() != list_.pair_count() ||
        frozen_wall_conductance_.size() != wall_state_.size()) {
      throw std::invalid_argument("Engine::load_state: the frozen network does not match the "
                                  "pair list");
    }
    pair_touching_ = s.pair_touching;
    frozen_rates();  // the heat rates of the stored temperatures: what frozen_step() starts from
  }
}

void Engine::adopt_particles(const State& s) {
  const std::size_t n = s.particles.size();
  steps_ = s.steps;
  next_id_ = s.next_id;
  p_ = s.particles;
  radius_.resize(n);
  for (std::size_t i = 0; i < n; ++i) radius_[i] = types_[p_.type[i]].bounding_radius;
  sweep_.assign(n, 0.0);
  wall_clear_.assign(n, 0.0);
}

void Engine::start_from(const State& s, double time) {
  const std::size_t n = s.particles.size();
  if (s.wall_state.size() != n * walls_.size()) {
    throw std::invalid_argument("the state has " + std::to_string(n == 0 ? 0 : s.wall_state.size() / n) +
                                " walls per particle, this case " + std::to_string(walls_.size()));
  }
  for (std::uint16_t type : s.particles.type) {
    if (type >= types_.size()) {
      throw std::invalid_argument("the state has a particle of type " + std::to_string(type) +
                                  ", this case " + std::to_string(types_.size()) + " types");
    }
  }
  if (s.shells_on.size() != materials_.size()) {
    throw std::invalid_argument("the state has " + std::to_string(s.shells_on.size()) +
                                " materials, this case " + std::to_string(materials_.size()));
  }
  clock_steps_ = 0;
  clock_origin_ = time;
  adopt_particles(s);
  list_ = NeighborList();
  old_list_ = NeighborList();
  pair_state_.clear();
  old_pair_state_.clear();
  pair_result_.clear();
  pair_touching_.clear();
  sub_springs_.clear();
  old_sub_springs_.clear();
  wall_state_.assign(n * walls_.size(), WallState{});
  wall_sub_xi_.assign(clumps_ ? n * walls_.size() * static_cast<std::size_t>(clump_max_) : 0,
                      Vec3::Zero());
  // The gas seen at the particles carries over; how it acts on them (drag law, reference
  // area, Nusselt correlation, buoyancy) is this engine's.
  const FluidForcing own = fluid_;
  fluid_ = s.fluid;
  fluid_.drag = own.drag;
  fluid_.buoyancy = own.buoyancy;
  fluid_.drag_area = own.drag_area;
  fluid_.nusselt = own.nusselt;
  exchange_ = s.exchange;
  // The intra-particle model is this engine's too: the state's shells where it resolves them
  // (shells, or auto once on), their volume mean where it is lumped, shells filled with the
  // particle's temperature where it starts resolving them.
  shells_on_ = s.shells_on;
  for (std::size_t m = 0; m < materials_.size(); ++m) {
    if (shells_on_[m] && settings_.heat.intra_particle == IntraParticle::Lumped) {
      for (std::size_t i = 0; i < n; ++i) {
        if (types_[p_.type[i]].material == m) p_.temperature[i] = mean_temperature(i);
      }
      shells_on_[m] = 0;
    } else if (!shells_on_[m] && settings_.heat.intra_particle == IntraParticle::Shells) {
      enable_shells(m);
    }
  }
  frozen_ = false;
  frozen_pair_conductance_.clear();
  frozen_wall_conductance_.clear();
  thermal_rate_max_ = 0.0;
  forces_ready_ = false;
}

void Engine::freeze() {
  if (frozen_) return;
  for (std::size_t i = 0; i < size(); ++i) {
    p_.v[i].setZero();
    p_.L[i].setZero();
    p_.omega[i].setZero();
  }
  // At rest a contact's force is its spring's alone (no damping): the network's conductances
  // are those of the bed's weight on it.
  // The wall conductances are captured by this evaluation only (wall_contact), the pairs' from
  // their results.
  frozen_wall_conductance_.assign(wall_state_.size(), 0.0);
  capture_wall_conductance_ = true;
  compute_forces(false);
  capture_wall_conductance_ = false;
  frozen_pair_conductance_.assign(list_.pair_count(), 0.0);
  for (std::size_t p = 0; p < list_.pair_count(); ++p) {
    if (pair_touching_[p]) frozen_pair_conductance_[p] = pair_result_[p].conductance;
  }
  frozen_ = true;
  frozen_rates();
}

void Engine::thaw() {
  if (!frozen_) return;
  frozen_ = false;
  frozen_pair_conductance_.clear();
  frozen_wall_conductance_.clear();
  forces_ready_ = false;  // the next step evaluates the contacts afresh
}

void Engine::frozen_rates() {
  const std::size_t n = size();
  const std::size_t n_walls = walls_.size();
  const bool parallel = n >= kParallelParticles;
  const auto& second = list_.second();
  const auto& rev = list_.reverse_pairs();
  const bool heat = settings_.heat.enabled;
#pragma omp parallel for schedule(static) if (parallel)
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t p = list_.begin(i); p < list_.end(i); ++p) {
      if (!pair_touching_[p]) continue;
      pair_result_[p].heat =
          heat ? frozen_pair_conductance_[p] * (p_.temperature[second[p]] - p_.temperature[i]) : 0.0;
    }
  }
  double rate_max = 0.0;
  const bool held = forcing_held();
#pragma omp parallel for schedule(static) reduction(max : rate_max) if (parallel)
  for (std::size_t i = 0; i < n; ++i) {
    double q_pp = 0.0, q_wall = 0.0, q_conv = 0.0, g_sum = 0.0;
    for (std::uint32_t p = list_.begin(i); p < list_.end(i); ++p) {
      if (!pair_touching_[p]) continue;
      q_pp += pair_result_[p].heat;
      g_sum += frozen_pair_conductance_[p];
    }
    for (std::uint32_t k = list_.rbegin(i); k < list_.rend(i); ++k) {
      const std::uint32_t p = rev[k];
      if (!pair_touching_[p]) continue;
      q_pp -= pair_result_[p].heat;
      g_sum += frozen_pair_conductance_[p];
    }
    for (std::size_t w = 0; w < n_walls; ++w) {
      const double G = frozen_wall_conductance_[i * n_walls + w];
      if (G == 0.0) continue;
      q_wall += G * (walls_[w].temperature - p_.temperature[i]);
      g_sum += G;
    }
    Vec3 F = Vec3::Zero();  // the particle does not move: its forces are not needed
    if (fluid_.active) fluid_forcing(i, held, F, q_conv);
    if (!heat) q_pp = q_wall = q_conv = 0.0;
    p_.F[i].setZero();
    p_.T[i].setZero();
    p_.q_pp[i] = q_pp;
    p_.q_wall[i] = q_wall;
    p_.q_conv[i] = q_conv;
    p_.q_total[i] = q_pp + q_wall + q_conv;
    rate_max = std::max(rate_max, (g_sum + (fluid_.active ? p_.hA[i] : 0.0)) / surface_capacity(i));
  }
  thermal_rate_max_ = rate_max;
  // The network's counts (what a full step would report; a resumed engine has no others).
  std::uint64_t contacts = 0, wall_contacts = 0;
  for (std::uint8_t t : pair_touching_) contacts += t;
  for (const WallState& ws : wall_state_) wall_contacts += ws.touching;
  counters_.contacts = contacts;
  counters_.wall_contacts = wall_contacts;
}

void Engine::frozen_step(std::uint64_t dem_steps) {
  if (!frozen_) throw std::logic_error("Engine::frozen_step: the bed is not frozen (freeze() first)");
  const double dt = static_cast<double>(dem_steps) * settings_.dt;
  const std::size_t n = size();
  const double t0 = omp_get_wtime();
  frozen_rates();
  const bool exchange = fluid_.active;
  const bool heat = settings_.heat.enabled;
#pragma omp parallel for schedule(static) if (n >= kParallelParticles)
  for (std::size_t i = 0; i < n; ++i) {
    if (exchange) {
      exchange_.beta[i] += dt * p_.beta[i];
      exchange_.beta_v[i] += dt * p_.beta_v[i];
      exchange_.buoyancy[i] += dt * p_.buoyancy[i];
    }
    if (heat) advance_heat(i, dt, exchange);
  }
  if (exchange) exchange_.elapsed += dt;
  clock_steps_ += dem_steps;
  ++steps_;
  counters_.seconds_integration += omp_get_wtime() - t0;
}

double Engine::fluid_lift_ratio() const {
  const double g = settings_.gravity.norm();
  if (!(g > 0.0) || size() == 0) return 0.0;
  const Vec3 up = -settings_.gravity / g;
  double lift = 0.0, weight = 0.0;
  for (std::size_t i = 0; i < size(); ++i) {
    const ParticleType& t = types_[p_.type[i]];
    weight += t.mass * g;
    if (fluid_.active) {
      lift += (p_.beta[i] * fluid_.velocity[i] - p_.beta_v[i] + p_.buoyancy[i]).dot(up);
    }
  }
  return lift / weight;
}

}  // namespace bedsim::dem
