// The DEM engine: particle state (structure of arrays), one explicit time step, contacts,
// walls, conduction and the fluid forcing of the particles.
//
// One step (velocity Verlet, engine/rigid_body.hpp):
//   1. half kick + drift of every particle (parallel over particles)
//   2. Verlet list rebuilt when some particle moved more than half the skin
//   3. pair pass (parallel over first members): box test, narrow phase, spring-dashpot force,
//      conduction; each pair writes only its own slot
//   4. particle pass (parallel over particles): gravity, fluid forces, walls, and the sum of
//      the pair slots of the particle in a fixed order (own pairs by partner, then reverse
//      pairs by partner) - so results are bit-identical for any thread count
//   5. second half kick and the temperature update (explicit Euler on Eq. 4)
//
// A frozen bed (freeze(), docs/heat.md "Frozen bed") keeps its particles where they are and
// its contact network as it was at the freeze: frozen_step() only integrates Eq. 4 on that
// network (conductances of the freeze) with the gas, over steps set by the thermal time scale.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "contact/neighbor_list.hpp"
#include "coupling/drag.hpp"
#include "engine/scene.hpp"
#include "heat/convection.hpp"

namespace bedsim::dem {

/// Node temperatures of a particle's radial shells, centre (0) to surface (shells), K; used only
/// for particles whose material has shells (Engine::enable_shells).
struct ShellTemperatures {
  std::array<double, kMaxShells + 1> T{};
};

/// Per-particle arrays (structure of arrays). visit() lists every array once, for resizing,
/// reordering and checkpoints, so a new array cannot be forgotten by any of them.
struct ParticleArrays {
  std::vector<std::uint32_t> id;       // stable id, assigned at insertion
  std::vector<std::uint16_t> type;     // index into the particle types
  std::vector<Vec3> x, v, L;           // centre (m), velocity (m/s), angular momentum (kg m^2/s)
  std::vector<Quat> q;                 // orientation, body -> world
  std::vector<Mat3> R;                 // rotation matrix of q (cached)
  std::vector<Vec3> omega;             // angular velocity, world, rad/s
  std::vector<Vec3> F, T;              // force (N) and torque (N m) of the last evaluation
  std::vector<double> temperature;     // K (with shells: the surface node's)
  std::vector<ShellTemperatures> shell;  // K, radial nodes (materials with shells only)
  // Gas-exchange terms of the last evaluation (integrated by the half kicks, see
  // ExchangeIntegrals): drag coefficient beta (N s/m), beta v (N), buoyancy (N), h A (W/K).
  std::vector<double> beta;
  std::vector<Vec3> beta_v, buoyancy;
  std::vector<double> hA;
  // Heat rates of the last evaluation (W): total, from walls, from the gas, from other particles.
  std::vector<double> q_total, q_wall, q_conv, q_pp;
  // Energy received since reset_heat_integrals() (J).
  std::vector<double> e_wall, e_conv, e_pp;

  template <class Fn>
  void visit(Fn&& f) {
    f(id); f(type); f(x); f(v); f(L); f(q); f(R); f(omega); f(F); f(T); f(temperature); f(shell);
    f(beta); f(beta_v); f(buoyancy); f(hA); f(q_total); f(q_wall); f(q_conv); f(q_pp);
    f(e_wall); f(e_conv); f(e_pp);
  }
  std::size_t size() const { return x.size(); }
};

/// The gas seen by each particle and how it acts on it (set by the coupling each coupling
/// step; docs/coupling.md says how values are taken at a particle).
struct FluidForcing {
  bool active = false;
  bool drag = true;
  bool buoyancy = true;
  DragReferenceArea drag_area = DragReferenceArea::Projected;
  NusseltCorrelation nusselt = NusseltCorrelation::NonSpherical;
  // Per particle, SI: interstitial velocity, temperature, density, viscosity, conductivity,
  // heat capacity of the gas, and the voidage at the particle.
  std::vector<Vec3> velocity;
  std::vector<double> temperature, density, viscosity, conductivity, heat_capacity, voidage;

  void resize(std::size_t n);
  /// Every per-particle array once (Engine::sort_spatially moves them with the particles).
  template <class Fn>
  void visit(Fn&& f) {
    f(velocity); f(temperature); f(density); f(viscosity); f(conductivity); f(heat_capacity);
    f(voidage);
  }
};

/// Exchange with the gas accumulated over DEM steps (time integrals), per particle:
/// what the particles receive, the gas receives the opposite (coupling/exchange deposits it).
/// Momentum integrals follow the half kicks exactly (what the velocity update applied), the
/// heat integrals the temperature update, so the balance with the particles is exact.
struct ExchangeIntegrals {
  double elapsed = 0.0;        // s
  std::vector<double> beta;    // int beta dt, N s^2/m
  std::vector<Vec3> beta_v;    // int beta v dt, N s
  std::vector<Vec3> buoyancy;  // int F_b dt, N s
  std::vector<double> hA;      // int h A dt, J/K
  std::vector<double> hA_Tp;   // int h A T_p dt, J
  void reset(std::size_t n);
  /// Every per-particle array once (as FluidForcing::visit).
  template <class Fn>
  void visit(Fn&& f) {
    f(beta); f(beta_v); f(buoyancy); f(hA); f(hA_Tp);
  }
};

/// Heat-rate totals of the last evaluation (W) and energy received since the last reset (J),
/// summed over particles in index order (deterministic).
struct HeatTotals {
  double wall = 0.0;         // particle-wall conduction into the particles
  double convection = 0.0;   // fluid-particle convection into the particles
  double pp_sum = 0.0;       // sum over particles of the particle-particle exchange (~0)
  double pp_abs = 0.0;       // sum of |Q_pp| over particles (the scale of pp_sum's round-off)
  double wall_energy = 0.0, convection_energy = 0.0, pp_energy = 0.0;  // J since reset
};

/// Counters of the last step and cumulative ones.
struct EngineCounters {
  std::uint64_t pairs = 0;            // pairs in the Verlet list
  std::uint64_t box_tests = 0;        // oriented-box tests this step
  std::uint64_t narrow_calls = 0;     // narrow-phase solves this step
  std::uint64_t contacts = 0;         // touching particle pairs this step
  std::uint64_t wall_contacts = 0;    // touching particle-wall contacts this step
  std::uint64_t list_builds = 0;      // cumulative
  NarrowPhaseStats narrow;            // cumulative
  // Wall time spent per phase, cumulative, s (for the benchmarks' breakdown).
  double seconds_integration = 0.0;   // kicks, drift, temperature update
  double seconds_list = 0.0;          // Verlet list rebuilds (grid binning, pair search)
  double seconds_pairs = 0.0;         // pair pass: box tests, narrow phase, contact forces, own forces
  double seconds_particles = 0.0;     // particle pass: the second-listed pairs' sums, walls
};

/// One line for a log: the wall time of the counted DEM steps and its shares (pairs, particle
/// pass, list rebuilds with their count, integration), from the cumulative counters.
std::string describe_times(const EngineCounters& k);

class Engine {
 public:
  Engine(std::vector<Material> materials, std::vector<ParticleType> types,
         std::vector<Wall> walls, DemSettings settings);

  /// Adds a particle at rest state values; returns its index. Invalidates the contact list.
  /// [in] type index, x (m), q (body -> world), v (m/s), omega (rad/s, world), T (K).
  std::size_t add_particle(std::uint16_t type, const Vec3& x, const Quat& q, const Vec3& v,
                           const Vec3& omega, double temperature);

  /// Advances one DEM step of settings().dt. Not while frozen (thaw() first).
  void step();

  /// Freezes the bed: velocities set to zero, the contacts evaluated once at rest, and each
  /// touching pair's and particle-wall contact's conductance kept (W/K). Heat rates of the
  /// frozen network are ready afterwards (thermal_rate_max()).
  void freeze();
  /// Back to full DEM steps from the frozen positions, at rest.
  void thaw();
  bool frozen() const { return frozen_; }
  /// One explicit Euler step of Eq. 4 on the frozen network over `dem_steps` DEM time steps
  /// (the clock advances by dem_steps dt): conduction through the kept conductances, the
  /// isothermal walls and the gas (drag coefficients and h A as in a full step, at rest).
  void frozen_step(std::uint64_t dem_steps);
  /// max_i (sum of the conductances of i + h_i A_i) / (m_i c_i) of the last frozen
  /// evaluation, 1/s. An explicit step no longer than its inverse keeps every new temperature
  /// a convex combination of the old ones and the wall and gas temperatures (no overshoot, so
  /// stable); a step well beyond it oscillates and grows.
  double thermal_rate_max() const { return thermal_rate_max_; }
  /// The gas's force on the particles along -gravity over the bed's weight (drag and
  /// buoyancy of the last evaluation): about 1 where the gas would lift the bed.
  double fluid_lift_ratio() const;
  /// Sets the simulated time to zero (after a settling phase: the run's clock starts when the
  /// gas is switched on). The step counter keeps counting.
  void reset_clock() {
    clock_steps_ = 0;
    clock_origin_ = 0.0;
  }
  /// Where the clock started, s: 0, or the time of another run's state this engine started from
  /// (start_from: the steps count from there at this engine's dt). Checkpointed by the server.
  double clock_origin() const { return clock_origin_; }
  void set_clock_origin(double t) { clock_origin_ = t; }

  std::size_t size() const { return p_.size(); }
  /// Simulated time, s: the clock's origin plus the steps since it started times dt (no
  /// accumulated sum).
  double time() const { return clock_origin_ + static_cast<double>(clock_steps_) * settings_.dt; }
  std::uint64_t step_count() const { return steps_; }
  /// DEM steps since the clock started (time() = clock_origin() + clock_steps() dt).
  std::uint64_t clock_steps() const { return clock_steps_; }

  const DemSettings& settings() const { return settings_; }
  DemSettings& settings() { return settings_; }
  const std::vector<Material>& materials() const { return materials_; }
  const std::vector<ParticleType>& types() const { return types_; }
  const std::vector<Wall>& walls() const { return walls_; }
  /// Replaces wall i between steps (moved, or its thermal condition or material changed);
  /// the same checks as the constructor's, and every particle's wall clearance is reset.
  void set_wall(std::size_t i, Wall w);

  /// Puts the particles in the order of the neighbour grid's cells (z slabs, then y rows,
  /// then x; NeighborList::spatial_order), so that neighbours in space are neighbours in
  /// memory and each thread's contiguous share of the particles is one region of the bed: its
  /// data then stays in its own core's caches (docs/performance.md, "Particles sorted in
  /// space"). Everything per particle and per pair moves with them; a pair whose members trade
  /// places keeps its contact (spring, warm start) seen from the other side. Not while frozen
  /// and not with multi-sphere clumps (returns false); true if the order changed. Between
  /// steps only, and with the coupling's per-particle weights remapped (DemServer sorts before
  /// it maps).
  bool sort_spatially();
  /// sort_spatially() when a multiple of settings().sort_interval steps was passed in the
  /// last `steps` steps and the bed has at least settings().sort_min_particles particles. A
  /// function of the step count only: the same run sorts at the same steps, resumed or not.
  bool sort_if_due(std::uint64_t steps);

  /// Read access to the particle arrays (index order may change at spatial sorts; ids not).
  const ParticleArrays& particles() const { return p_; }
  /// Temperatures may be set between steps (initial conditions, tests).
  std::vector<double>& temperatures() { return p_.temperature; }

  FluidForcing& fluid() { return fluid_; }
  const FluidForcing& fluid() const { return fluid_; }
  ExchangeIntegrals& exchange() { return exchange_; }
  const ExchangeIntegrals& exchange() const { return exchange_; }
  /// Sums the heat rates of the last evaluation and the energies since the last reset.
  HeatTotals heat_totals() const;
  void reset_heat_integrals();
  const EngineCounters& counters() const { return counters_; }

  /// Kinetic energy (translation + rotation), J; potential energy in gravity relative to
  /// z = 0, J; elastic energy stored in the normal springs, J.
  double kinetic_energy() const;
  double gravitational_energy() const;
  double spring_energy() const;
  double max_speed() const;
  /// The deepest particle-particle overlap of the last force evaluation relative to the
  /// smaller equal-volume radius of the pair (a watch of the contact stiffness, docs/stability.md).
  struct DeepestOverlap {
    double ratio = 0.0;    // overlap / min(r_i, r_j), -
    double overlap = 0.0;  // m
    std::uint64_t id_i = 0, id_j = 0;
    Vec3 point = Vec3::Zero();
  };
  DeepestOverlap deepest_overlap() const;
  /// Particles outside the domain box.
  std::size_t escaped() const;
  /// Thermal energy sum m c_p T, J (with shells: over the nodes' volumes).
  double thermal_energy() const;

  /// Radial shells (docs/heat.md "Inside a particle"): from now on the particles of `material`
  /// carry settings().heat.shells shells of equal thickness on their equal-volume sphere, each
  /// node starting at the particle's temperature; contacts and the gas see the surface node,
  /// the heat they bring enters it, conduction inside is implicit (Fourier's law between nodes).
  void enable_shells(std::size_t material);
  bool has_shells(std::size_t material) const {
    return material < shells_on_.size() && shells_on_[material] != 0;
  }
  /// The particle's volume-mean temperature, K (the lumped temperature without shells).
  double mean_temperature(std::size_t i) const;
  /// Largest Biot number h d_p / k_p of the last evaluation per material (MODEL.md 3).
  std::vector<double> biot_by_material() const;

  /// Per-pair state carried between steps (contact history).
  struct PairState {
    WarmStart warm;
    Vec3 xi = Vec3::Zero();        // tangential spring, m
    std::uint8_t box_axis = 0;     // last separating axis of the box test
    std::uint8_t touching = 0;
    /// A certified lower bound on the distance between the pair's surfaces, m, less the
    /// motion since it was measured (> 0: the pair cannot touch, its tests are skipped).
    double clear = 0.0;
  };
  /// The tangential spring of one touching sphere pair of two multi-sphere clumps (sphere
  /// ia of the pair's first particle, ib of its second), and its overlap (m).
  struct SubSpring {
    std::uint16_t ia = 0, ib = 0;
    std::uint32_t pad = 0;  // explicit, so that checkpoints hold no uninitialised bytes
    double overlap = 0.0;
    Vec3 xi = Vec3::Zero();
  };
  /// Per particle-wall state.
  struct WallState {
    Vec3 xi = Vec3::Zero();
    std::uint8_t touching = 0;
  };

  /// The complete state, for checkpoints (io/checkpoint) and resume: restoring it and
  /// stepping reproduces an uninterrupted run bit for bit.
  struct State;
  void save_state(State& s) const;
  void load_state(const State& s);
  /// A new start from another run's state (bedsim run --from) at simulated time `time` (the
  /// state's: its dt may not be this engine's, so the clock restarts there): its particles
  /// (poses, velocities, temperatures, shells) and exchange totals under this engine's
  /// settings, with the contact history begun afresh: no neighbour list, no tangential
  /// springs, the bed not frozen, forces evaluated at the first step. The particle types and
  /// walls must be the state's (the same count of each; throws std::invalid_argument otherwise).
  void start_from(const State& s, double time);

 private:
  struct PairResult {
    Vec3 force = Vec3::Zero();   // on the second particle, N
    Vec3 point = Vec3::Zero();   // contact point, m
    double heat = 0.0;           // into the first particle, W
    double normal_force = 0.0;   // N
    double overlap = 0.0;        // m
    double conductance = 0.0;    // W/K (Eq. 19 without the temperature difference)
    /// Multi-sphere pairs: the couple of the sub-contacts' forces about `point`, on the second
    /// particle (N m; the first receives its opposite); 0 for single contacts.
    Vec3 couple = Vec3::Zero();
  };

  void compute_forces(bool rebuild);
  /// A half kick of particle i (velocity Verlet) and its share of the exchange with the gas;
  /// implicit_drag: the drag on the kicked velocity (DragScheme::SemiImplicit).
  void kick(std::size_t i, double inv_mass, double hdt, bool exchange, bool implicit_drag);
  void pair_pass();
  /// load_state's and start_from's common part: the state's step count, ids and particles,
  /// their bounding radii, no sweep since (the caller checked the types).
  void adopt_particles(const State& s);
  void particle_pass();
  void rebuild_list();
  /// The contact of particle i with wall w into F, T, Q_wall; [out] gap: a lower bound on
  /// their distance (m; < 0 when they may touch).
  void wall_contact(std::size_t i, std::size_t w, Vec3& F, Vec3& T, double& Q_wall, double& gap);
  /// The sphere-wall contacts of a multi-sphere particle i with wall w: the summed force
  /// (on the wall, N) into F, T as wall_contact; returns whether any touches, and the summed
  /// normal force and deepest overlap for the conduction.
  bool clump_wall_contact(std::size_t i, std::size_t w, Vec3& F, Vec3& T, double& f_n_sum,
                          double& overlap_max);
  /// The contact of two multi-sphere particles i, j (listed pair p): the sum of their
  /// overlapping sphere pairs into pr, the springs in sub_springs_[p]. Returns touching;
  /// [out] gap: a certified lower bound on their distance when not touching (m).
  bool clump_pair(std::size_t i, std::size_t j, std::size_t p, double dt, PairResult& pr,
                  std::vector<SubSpring>& scratch, double& gap, std::uint64_t& tests);
  /// The gas's drag, buoyancy and convection on particle i, added to F and Q_conv; held:
  /// reuse the particle's beta, buoyancy and h A of the step that evaluated them
  /// (forcing_held()).
  void fluid_forcing(std::size_t i, bool held, Vec3& F, double& Q_conv);
  /// Whether this DEM step holds the gas's coefficients (DemSettings::forcing_hold_steps): all
  /// but every (hold + 1)-th step since the exchange's last reset. Once per step, not per
  /// particle.
  bool forcing_held() const {
    return settings_.forcing_hold_steps > 0 &&
           std::llround(exchange_.elapsed / settings_.dt) % (settings_.forcing_hold_steps + 1) != 0;
  }
  /// Heat rates of the frozen network at the current temperatures (sets q_*, hA, beta).
  void frozen_rates();
  /// Advances particle i's temperature over dt with its heat rate q_total: explicit Euler
  /// (lumped) or the implicit shell solve with q_total into the surface node.
  void update_temperature(std::size_t i, double dt);
  /// The heat part of a step for particle i: the gas-exchange and energy integrals over dt,
  /// then update_temperature.
  void advance_heat(std::size_t i, double dt, bool exchange);
  /// Heat capacity that an explicit boundary flux sees, J/K: m c, or the surface node's.
  double surface_capacity(std::size_t i) const;
  void build_shell_geometry();
  void check_wall(const Wall& w) const;  // throws std::invalid_argument naming the wall

  std::vector<Material> materials_;
  std::vector<ParticleType> types_;
  std::vector<Wall> walls_;
  DemSettings settings_;

  ParticleArrays p_;
  std::vector<double> radius_;  // bounding radii, for the broad phase
  /// Per particle, a bound on how far any point of it moved in the last drift, m (0 before
  /// the first): a pair's clearance shrinks by the sum of its two particles' sweeps.
  std::vector<double> sweep_;
  /// Per particle, a lower bound on its distance to every wall less its sweeps since it was
  /// measured, m (> 0: the walls are skipped; 0: evaluate them). Not checkpointed: a skipped
  /// wall changes nothing, so a resume that measures afresh gives the same results.
  std::vector<double> wall_clear_;

  // Pairs.
  NeighborList list_, old_list_;
  std::vector<PairState> pair_state_, old_pair_state_;
  std::vector<PairResult> pair_result_;
  /// Per listed pair, whether it touched at the last force evaluation (PairState::touching,
  /// packed so that the particle pass reads one byte per pair, not a whole state).
  std::vector<std::uint8_t> pair_touching_;
  std::vector<WallState> wall_state_;  // size() x walls_.size()
  // Multi-sphere clumps (empty unless the scene has them): per listed pair its touching
  // sphere pairs' springs, in (ia, ib) order; per particle-wall-sphere the wall spring (m),
  // clump_max_ entries per particle-wall.
  bool clumps_ = false;
  int clump_max_ = 0;
  std::vector<std::vector<SubSpring>> sub_springs_, old_sub_springs_;
  std::vector<Vec3> wall_sub_xi_;
  std::vector<std::vector<SubSpring>> sub_scratch_;  // per thread
  bool capture_wall_conductance_ = false;  // freeze(): wall_contact fills frozen_wall_conductance_

  // Radial shells: per material on/off; per type the nodes' volume fractions and the faces'
  // conductance factors 4 pi r_f^2 / dr (m; times k gives W/K).
  std::vector<std::uint8_t> shells_on_;
  std::vector<std::array<double, kMaxShells + 1>> shell_volume_fraction_;
  std::vector<std::array<double, kMaxShells>> shell_face_factor_;

  // Frozen bed.
  bool frozen_ = false;
  std::vector<double> frozen_pair_conductance_;  // W/K per listed pair, 0 if not touching
  std::vector<double> frozen_wall_conductance_;  // W/K per particle-wall
  double thermal_rate_max_ = 0.0;                // 1/s

  FluidForcing fluid_;
  ExchangeIntegrals exchange_;
  EngineCounters counters_;
  std::vector<NarrowPhaseStats> thread_stats_;
  // The contact dashpots per pairing, from the laws and masses at each force evaluation:
  // [a * types + b] particle-particle, [types * types + a] particle-wall.
  std::vector<Dashpot> dashpots_;
  void refresh_dashpots();
  const Dashpot& pair_dashpot(std::size_t a, std::size_t b) const { return dashpots_[a * types_.size() + b]; }
  const Dashpot& wall_dashpot(std::size_t a) const { return dashpots_[types_.size() * types_.size() + a]; }

  // The pair pass's share of the particles per thread, [split_[t], split_[t + 1]), moved
  // after each pass so that the threads' measured times balance (which thread computes a
  // pair does not change its result), and each thread's busy time of the last pass, s.
  std::vector<std::size_t> split_;
  std::vector<double> split_busy_;
  std::vector<std::size_t> split_next_;  // balance_split's scratch
  void balance_split(std::size_t n);

  double max_skin_ = 0.0;          // the adaptive skin's upper bound, m
  std::uint64_t clock_steps_ = 0;  // steps since the clock started
  double clock_origin_ = 0.0;      // s: the time the clock started from
  std::uint64_t steps_ = 0;
  bool forces_ready_ = false;
  std::uint32_t next_id_ = 0;
};

struct Engine::State {
  std::uint64_t clock_steps = 0;
  std::uint64_t steps = 0;
  std::uint32_t next_id = 0;
  bool forces_ready = false;
  ParticleArrays particles;
  std::vector<std::uint32_t> list_offset, list_second;
  std::vector<Vec3> list_reference;
  double list_skin = 0.0;
  std::uint64_t list_builds = 0;
  std::vector<PairState> pair_state;
  std::vector<WallState> wall_state;
  FluidForcing fluid;
  ExchangeIntegrals exchange;
  std::vector<std::uint8_t> shells_on;  // per material
  // Frozen bed (empty arrays when not frozen).
  bool frozen = false;
  std::vector<std::uint8_t> pair_touching;
  std::vector<double> frozen_pair_conductance, frozen_wall_conductance;
  // Multi-sphere clumps (empty without): per listed pair the offset of its sphere-pair
  // springs (pairs + 1), the springs, and the per particle-wall-sphere wall springs.
  std::vector<std::uint64_t> sub_offset;
  std::vector<SubSpring> sub_spring;
  std::vector<Vec3> wall_sub_xi;
};

}  // namespace bedsim::dem
