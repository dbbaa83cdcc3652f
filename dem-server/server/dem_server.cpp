#include "server/dem_server.hpp"

#include <omp.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>

#include <chrono>
#include <cmath>

#include "bedsim/config/reader.hpp"
#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "coupling/coupler.hpp"
#include "engine/insertion.hpp"
#include "io/case_config.hpp"
#include "io/checkpoint.hpp"
#include "io/observables.hpp"
#include "io/snapshot.hpp"
#include "server/dem_check.hpp"
#include "server/exchange_message.hpp"
#include "server/mesh_message.hpp"

namespace bedsim::dem {

namespace pb = ::bedsim::coupling::v1;
using Clock = std::chrono::steady_clock;

namespace {

/// A fatal condition the hub must hear about: the code goes into the Error message.
struct ServerError : std::runtime_error {
  ServerError(pb::Error::Code c, int status, const std::string& m)
      : std::runtime_error(m), code(c), exit_status(status) {}
  pb::Error::Code code;
  int exit_status;
};

class DemServer {
 public:
  explicit DemServer(ServeOptions o) : opt_(std::move(o)) {}
  int run();

 private:
  void read_case();
  void handshake();
  void receive_mesh();
  void fresh_start();
  void resume();
  void settle();
  void send_particle_to_fluid();
  void advance(const pb::FluidToParticle& gas);
  void output(const pb::Control& c, std::uint64_t of_sequence);
  void checkpoint(const pb::Control& c, std::uint64_t of_sequence);
  void send_ack(std::uint64_t of_sequence, const std::string& what,
                const std::map<std::string, double>* diagnostics = nullptr);
  void send_progress(const std::string& phase, double fraction, const std::string& message,
                     const std::map<std::string, double>& values);
  void watch_numerics() const;
  /// A cell holding more solid than its volume (voidage <= 0) stops the run, naming the cell.
  void watch_voidage() const;
  /// After a coupling step: freezes a bed at rest that the gas does not lift, or thaws one
  /// the gas lifts (case_.frozen_bed).
  void frozen_bed_control();
  void check_biot(std::map<std::string, double>& values);
  /// heat.intra_particle = "auto": radial shells for a material whose Biot number passed 0.1.
  void switch_to_shells();
  std::vector<char> biot_warned_;  // per material
  pb::Envelope& envelope() {
    out_.Clear();
    return out_;
  }

  ServeOptions opt_;
  DemCase case_;
  std::unique_ptr<Engine> engine_;
  std::unique_ptr<wire::Peer> peer_;
  std::unique_ptr<Coupler> coupler_;
  std::size_t cells_ = 0;
  pb::Envelope out_, in_;
  ExchangeFields fields_;
  std::uint64_t step_ = 0;      // index of the last ParticleToFluid sent
  double thermal_start_ = 0.0;  // particles' thermal energy when the clock started, J
  int substeps_ = 1;
  std::uint64_t frozen_dem_steps_ = 1;  // DEM steps per coupling step once frozen
  double frozen_seconds_ = 0.0;         // simulated time spent frozen, s
  std::uint64_t thaws_ = 0;
  Clock::time_point last_frozen_report_{};  // the last "does not freeze yet" message
  // Wall time of this sitting's coupling steps in bedsim-dem, s: the whole of each (from the
  // FluidToParticle received to the ParticleToFluid sent) and its DEM steps; logged at stop.
  double coupled_seconds_ = 0.0, coupled_dem_seconds_ = 0.0;
  std::uint64_t coupled_steps_ = 0;
  std::unique_ptr<SnapshotWriter> snapshots_;
  std::optional<CouplingScene> scene_;  // the case's gas, for the coupling limits at run start
  double speed_bound_ = 1e300;          // m/s: faster is an unstable integration (speed_bound)
  /// Throws when the fastest particle passes speed_bound_.
  void watch_speed(double fastest) const;
  /// The deepest contact overlap: warned once above 10 % of the smaller equal-volume radius,
  /// the run stopped above 30 % (docs/stability.md, "Watches").
  void watch_overlap();
  /// At stop: where this sitting's DEM steps spent their time, how the contact solver answered,
  /// and bedsim-dem's own time per coupling step (logs/dem.log).
  void report_sitting() const;
  bool overlap_warned_ = false;
  /// The coupling limits on the mesh the fluid sent: warnings to the log and the hub; a hard
  /// limit stops the run before it starts.
  void check_coupling_limits(const FluidMesh& mesh);
  void report_voidage_lattice() const;
};

int DemServer::run() {
  try {
    read_case();
    handshake();
    receive_mesh();
    if (opt_.resume_from.empty()) {
      fresh_start();
    } else {
      resume();
    }
    while (true) {
      peer_->receive(in_, std::chrono::milliseconds(opt_.step_timeout_ms));
      switch (in_.payload_case()) {
        case pb::Envelope::kFluidToParticle:
        {
          const auto t0 = Clock::now();
          wire::check_arrays(in_, cells_);
          advance(in_.fluid_to_particle());
          send_particle_to_fluid();
          coupled_seconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
          ++coupled_steps_;
          break;
        }
        case pb::Envelope::kControl: {
          const pb::Control& c = in_.control();
          if (c.kind() == pb::Control::KIND_OUTPUT) {
            output(c, in_.sequence());
          } else if (c.kind() == pb::Control::KIND_CHECKPOINT) {
            checkpoint(c, in_.sequence());
          } else if (c.kind() == pb::Control::KIND_STOP) {
            send_ack(in_.sequence(), "stopping");
            spdlog::info("stop at step {}, t = {:.6g} s", step_, engine_->time());
            report_sitting();
            return 0;
          } else {
            throw ServerError(pb::Error::CODE_BAD_MESSAGE, 3,
                              "unexpected control kind " + std::to_string(c.kind()));
          }
          break;
        }
        default:
          throw ServerError(pb::Error::CODE_BAD_MESSAGE, 3,
                            std::string("unexpected message '") + wire::payload_name(in_) +
                                "' while waiting for FluidToParticle or Control");
      }
    }
  } catch (const config::CaseError& e) {
    spdlog::error("{}", e.what());
    if (peer_) {
      pb::Envelope& env = envelope();
      env.mutable_error()->set_code(pb::Error::CODE_INTERNAL);
      env.mutable_error()->set_message(e.what());
      try { peer_->send(env, pb::ROLE_ORCHESTRATOR); } catch (const std::exception&) {}
    }
    return 2;
  } catch (const wire::WireError& e) {
    spdlog::error("wire: {}", e.what());
    const bool link_lost = e.kind() == wire::ErrorKind::PeerGone ||
                           e.kind() == wire::ErrorKind::Timeout ||
                           e.kind() == wire::ErrorKind::Refused;
    if (peer_ && !link_lost) {
      // A bad message (its length, a non-finite value, the protocol): tell the hub what.
      pb::Envelope& env = envelope();
      env.mutable_error()->set_code(wire::error_code(e.kind()));
      env.mutable_error()->set_message(std::string("bedsim-dem: ") + e.what());
      try { peer_->send(env, pb::ROLE_ORCHESTRATOR); } catch (const std::exception&) {}
    }
    return e.kind() == wire::ErrorKind::PeerGone ? 4 : 5;
  } catch (const ServerError& e) {
    spdlog::error("{}", e.what());
    if (peer_) {
      pb::Envelope& env = envelope();
      env.mutable_error()->set_code(e.code);
      env.mutable_error()->set_message(std::string("bedsim-dem: ") + e.what());
      try { peer_->send(env, pb::ROLE_ORCHESTRATOR); } catch (const std::exception&) {}
    }
    return e.exit_status;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    if (peer_) {
      pb::Envelope& env = envelope();
      env.mutable_error()->set_code(pb::Error::CODE_INTERNAL);
      env.mutable_error()->set_message(std::string("bedsim-dem: ") + e.what());
      try { peer_->send(env, pb::ROLE_ORCHESTRATOR); } catch (const std::exception&) {}
    }
    return 3;
  }
}

void DemServer::read_case() {
  const toml::table root = config::load_case(opt_.case_file);
  auto consumed = std::make_shared<config::Consumed>();
  case_ = read_dem_case(root, opt_.case_file, consumed);
  scene_ = coupling_scene_from_case(root);
  speed_bound_ = speed_bound(case_, scene_);
  omp_set_num_threads(std::max(1, opt_.threads));
  engine_ = std::make_unique<Engine>(make_engine(case_));
  engine_->fluid().drag = case_.coupling.drag;
  engine_->fluid().buoyancy = case_.coupling.buoyancy;
  engine_->fluid().drag_area = case_.coupling.drag_area;
  engine_->fluid().nusselt = case_.coupling.nusselt;
  substeps_ = static_cast<int>(std::lround(case_.coupling.dt_cfd / case_.settings.dt));
  frozen_dem_steps_ =
      static_cast<std::uint64_t>(std::llround(case_.frozen_bed.dt_cfd / case_.settings.dt));
  snapshots_ = std::make_unique<SnapshotWriter>(opt_.output_dir);
}

void DemServer::handshake() {
  wire::ChannelOptions channel;
  channel.heartbeat_interval_ms = opt_.heartbeat_interval_ms;
  channel.heartbeat_timeout_ms = opt_.heartbeat_timeout_ms;
  peer_ = std::make_unique<wire::Peer>(opt_.endpoint, pb::ROLE_DEM, channel);
  pb::Envelope& hello = envelope();
  wire::fill_hello(*hello.mutable_hello(), pb::ROLE_DEM, "bedsim-dem", opt_.case_hash);
  hello.mutable_hello()->add_capabilities("checkpoint");
  hello.mutable_hello()->add_capabilities("progress");
  peer_->send(hello, pb::ROLE_ORCHESTRATOR);
  peer_->receive(in_, std::chrono::milliseconds(opt_.step_timeout_ms));
  if (in_.payload_case() != pb::Envelope::kHello) {
    throw ServerError(pb::Error::CODE_BAD_MESSAGE, 3,
                      std::string("expected the hub's Hello, got ") + wire::payload_name(in_));
  }
  wire::check_hello(in_.hello(), opt_.case_hash, pb::ROLE_ORCHESTRATOR);
}

void DemServer::receive_mesh() {
  peer_->receive(in_, std::chrono::milliseconds(opt_.step_timeout_ms));
  if (in_.payload_case() != pb::Envelope::kMesh) {
    throw ServerError(pb::Error::CODE_BAD_MESSAGE, 3,
                      std::string("expected MeshDescription, got ") + wire::payload_name(in_));
  }
  const pb::MeshDescription& m = in_.mesh();
  cells_ = m.cell_count();
  wire::check_arrays(in_, cells_);
  if (cells_ > 0) {
    FluidMesh mesh = to_fluid_mesh(m);
    const std::string problem = mesh.validate();
    if (!problem.empty()) throw ServerError(pb::Error::CODE_BAD_MESH, 3, "fluid mesh: " + problem);
    // Every insertion region must lie in the fluid domain: sample its corners and centre.
    for (const InsertionSpec& ins : case_.insertions) {
      const Vec3 shrink = 1e-6 * (ins.hi - ins.lo);
      std::vector<Vec3> probes = {0.5 * (ins.lo + ins.hi)};
      if (ins.region == InsertionSpec::Region::Box) {
        for (int c = 0; c < 8; ++c) {
          probes.emplace_back((c & 1) ? ins.hi.x() - shrink.x() : ins.lo.x() + shrink.x(),
                              (c & 2) ? ins.hi.y() - shrink.y() : ins.lo.y() + shrink.y(),
                              (c & 4) ? ins.hi.z() - shrink.z() : ins.lo.z() + shrink.z());
        }
      }
      for (const Vec3& x : probes) {
        if (mesh.cell_of(x) < 0) {
          throw ServerError(
              pb::Error::CODE_BAD_MESH, 3,
              fmt::format("the insertion region of particles '{}' reaches ({:.4g}, {:.4g}, {:.4g}) "
                          "m, outside the fluid mesh (bounds [{:.4g}, {:.4g}, {:.4g}] .. [{:.4g}, "
                          "{:.4g}, {:.4g}] m): the mesh must cover the DEM domain",
                          case_.types[ins.type].name, x.x(), x.y(), x.z(), mesh.bounds_lo.x(),
                          mesh.bounds_lo.y(), mesh.bounds_lo.z(), mesh.bounds_hi.x(),
                          mesh.bounds_hi.y(), mesh.bounds_hi.z()));
        }
      }
    }
    check_coupling_limits(mesh);
    coupler_ = std::make_unique<Coupler>(std::move(mesh), *engine_);
    report_voidage_lattice();
  }
  send_ack(in_.sequence(), cells_ > 0 ? fmt::format("mesh of {} cells accepted", cells_)
                                      : std::string("no fluid mesh: DEM only"));
}

void DemServer::report_voidage_lattice() const {
  const FluidMesh& mesh = coupler_->mesh();
  if (mesh.has_faces()) {
    spdlog::info("fluid cells: points placed by the lattice and the cells' faces (exact)");
    return;
  }
  const std::vector<double>& sampled = coupler_->voidage_volumes();
  double worst = 0.0, sum2 = 0.0;
  std::size_t differ = 0, worst_cell = 0;
  for (std::size_t c = 0; c < mesh.cell_count; ++c) {
    const double d = sampled[c] / mesh.volumes[c] - 1.0;
    if (d == 0.0) continue;
    ++differ;
    sum2 += d * d;
    if (std::abs(d) > std::abs(worst)) {
      worst = d;
      worst_cell = c;
    }
  }
  if (differ == 0) {
    spdlog::info("voidage lattice: its voxels tile every fluid cell");
    return;
  }
  const Vec3& x = mesh.centres[worst_cell];
  spdlog::info(
      "voidage lattice: the voxels place sub-particles of a region other than the cell in {} of "
      "{} cells (rms {:.1f} %, at most {:+.1f} % in cell {} at ({:.4g}, {:.4g}, {:.4g}) m); the "
      "voidage divides by the region's volume (docs/coupling.md)",
      differ, mesh.cell_count, 100.0 * std::sqrt(sum2 / static_cast<double>(differ)), 100.0 * worst,
      worst_cell, x.x(), x.y(), x.z());
}

void DemServer::check_coupling_limits(const FluidMesh& mesh) {
  if (!scene_) return;
  CouplingScene s = *scene_;
  double v_min = 1e300;
  for (double v : mesh.voidage_volumes()) {
    if (v > 0.0) v_min = std::min(v_min, v);
  }
  if (!(v_min < 1e300)) return;
  s.min_cell_volume = v_min;
  s.mesh_source = fmt::format("the fluid's mesh of {} cells", mesh.cell_count);
  for (const LimitReport& l : coupling_limits(case_, s)) {
    const std::string text = format_limit(l, opt_.force_limits);
    if (!l.violated) {
      spdlog::info("coupling limit {}", text);
      continue;
    }
    const std::string msg = fmt::format("{} (key {}): {}", text, l.key, l.advice);
    if (l.hard && !opt_.force_limits) throw ServerError(pb::Error::CODE_BAD_MESH, 2, msg);
    spdlog::warn("{}", msg);
    send_progress("warning", -1.0, msg, {{"value", l.value}, {"limit", l.limit}});
  }
}

void DemServer::fresh_start() {
  const auto t0 = Clock::now();
  for (const InsertionSpec& ins : case_.insertions) {
    insert_particles(*engine_, ins);
    send_progress("insertion", -1.0,
                  fmt::format("inserted {} particles of '{}'", ins.count, case_.types[ins.type].name),
                  {{"particles", static_cast<double>(engine_->size())}});
  }
  spdlog::info("inserted {} particles in {:.2f} s", engine_->size(),
               std::chrono::duration<double>(Clock::now() - t0).count());
  if (case_.settle.enabled) settle();
  engine_->reset_heat_integrals();
  thermal_start_ = engine_->thermal_energy();
  step_ = 0;
  engine_->exchange().reset(engine_->size());
  if (coupler_) {
    coupler_->map(*engine_);
    fields_.resize(cells_);
    coupler_->deposit_voidage(*engine_, fields_);
    watch_voidage();
  }
  pb::Envelope& env = envelope();
  pb::ParticleToFluid& p = *env.mutable_particle_to_fluid();
  p.set_step(0);
  p.set_time(engine_->time());
  if (coupler_) {
    write_exchange(fields_, p);
  }
  (*p.mutable_diagnostics())["particles"] = static_cast<double>(engine_->size());
  peer_->send(env, pb::ROLE_FLUID);
}

void DemServer::settle() {
  const SettleSpec& s = case_.settle;
  const bool heat = engine_->settings().heat.enabled;
  engine_->settings().heat.enabled = false;  // the bed settles cold; heating starts with the gas
  SettleClock settle_clock(s, engine_->settings().dt);
  auto last_report = Clock::now();
  while (true) {
    engine_->step();
    engine_->sort_if_due(1);
    const double v = engine_->max_speed();
    watch_speed(v);
    if (settle_clock.after_step(v)) break;
    if (engine_->time() > s.max_time) {
      throw ServerError(pb::Error::CODE_NUMERICAL, 3,
                        fmt::format("the bed did not settle within settle.max_time = {} s: the "
                                    "fastest particle still moves at {:.3g} m/s (settle.max_speed "
                                    "= {} m/s); raise settle.max_time or check the contact "
                                    "parameters", s.max_time, v, s.max_speed));
    }
    if (Clock::now() - last_report > std::chrono::seconds(2)) {
      last_report = Clock::now();
      watch_numerics();
      send_progress("settling", engine_->time() / s.max_time,
                    fmt::format("settling: t = {:.4f} s, max speed {:.3g} m/s", engine_->time(), v),
                    {{"time", engine_->time()}, {"max_speed", v}});
    }
  }
  spdlog::info("settled after {:.4f} s (max speed below {} m/s for {} s)", engine_->time(),
               s.max_speed, s.hold_time);
  send_progress("settled", 1.0, fmt::format("settled after {:.4f} s", engine_->time()),
                {{"time", engine_->time()}});
  engine_->settings().heat.enabled = heat;
  engine_->reset_clock();
}

void DemServer::resume() {
  CheckpointExtras extras;
  const bool start = !opt_.start_hash.empty();
  const Engine::State state =
      read_checkpoint(opt_.resume_from, start ? opt_.start_hash : opt_.case_hash, extras);
  if (start) {
    try {
      engine_->start_from(state, opt_.start_time);
    } catch (const std::invalid_argument& e) {
      throw ServerError(pb::Error::CODE_CASE_MISMATCH, 2,
                        fmt::format("{} cannot start this case: {}", opt_.resume_from, e.what()));
    }
  } else {
    engine_->load_state(state);
    if (extras.count("clock_origin")) engine_->set_clock_origin(extras.at("clock_origin"));
  }
  step_ = static_cast<std::uint64_t>(extras.at("coupling_step"));
  thermal_start_ = extras.at("thermal_energy_start");
  if (extras.count("frozen_seconds")) {
    frozen_seconds_ = extras.at("frozen_seconds");
    thaws_ = static_cast<std::uint64_t>(extras.at("thaws"));
  }
  if (coupler_) {
    // The weights of a DEM waiting for FluidToParticle(step_) are those of its current
    // positions, and the voidage it sent is theirs.
    coupler_->map(*engine_);
    fields_.resize(cells_);
    coupler_->deposit_voidage(*engine_, fields_);
  }
  spdlog::info("{} {} at step {}, t = {:.6g} s", start ? "started from the particles of" : "resumed from",
               opt_.resume_from, step_, engine_->time());
}

void DemServer::advance(const pb::FluidToParticle& gas) {
  if (gas.step() != step_) {
    throw ServerError(pb::Error::CODE_BAD_MESSAGE, 3,
                      fmt::format("FluidToParticle for step {} while the DEM is at step {}",
                                  gas.step(), step_));
  }
  Engine& e = *engine_;
  if (coupler_) {
    coupler_->gas_to_particles(gas_fields(gas), fields_.voidage, e);
    e.fluid().active = true;
  }
  e.exchange().reset(e.size());
  const auto steps_start = Clock::now();
  if (e.frozen()) {
    // Heat steps of at most safety / thermal_rate_max (the explicit limit, engine.hpp), in
    // whole DEM steps; the rate is that of the last evaluation (h A follows the gas slowly).
    const double dt = case_.settings.dt;
    const double rate = e.thermal_rate_max();
    const double limit = rate > 0.0 ? case_.frozen_bed.safety / rate : 1e300;
    // A coupling step of dem.frozen_bed.dt_cfd, m DEM steps; the first after a freeze that
    // fell between two multiples of it ends at the next one, so that outputs and the end time
    // fall on step ends as before the freeze (the gas takes its step from the times).
    const std::uint64_t since_grid = e.clock_steps() % frozen_dem_steps_;
    const std::uint64_t m = frozen_dem_steps_ - since_grid;
    const std::uint64_t n = std::min<std::uint64_t>(
        m, std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(static_cast<double>(m) * dt / limit))));
    for (std::uint64_t k = 0; k < n; ++k) e.frozen_step((k + 1) * m / n - k * m / n);
    frozen_seconds_ += static_cast<double>(m) * dt;
  } else {
    for (int s = 0; s < substeps_; ++s) e.step();
  }
  coupled_dem_seconds_ += std::chrono::duration<double>(Clock::now() - steps_start).count();
  watch_numerics();
  if (!e.frozen()) watch_overlap();
  ++step_;
  if (coupler_) coupler_->deposit_exchange(e, fields_);  // (resets the voidage too)
  // Between the deposit of the last step's exchange and the new mapping: no per-particle
  // weights are held across a sort.
  if (!e.frozen()) e.sort_if_due(static_cast<std::uint64_t>(substeps_));
  if (coupler_) {
    if (!e.frozen()) coupler_->map(e);  // a frozen bed keeps its mapping
    coupler_->deposit_voidage(e, fields_);
    watch_voidage();
  }
  frozen_bed_control();
  switch_to_shells();
}

void DemServer::frozen_bed_control() {
  const FrozenBedSpec& f = case_.frozen_bed;
  Engine& e = *engine_;
  if (f.mode == FrozenBedSpec::Mode::Off) return;
  const double lift = e.fluid_lift_ratio();
  if (!e.frozen()) {
    if (e.time() < f.after - 1e-9 * f.after) return;
    const double v = e.max_speed();
    const bool lifted = f.mode == FrozenBedSpec::Mode::Auto && lift >= f.max_lift;
    if (v >= f.max_speed || lifted) {
      // Say why not, now and then: a user waiting for the speed-up should know what holds it.
      if (Clock::now() - last_frozen_report_ > std::chrono::seconds(10)) {
        last_frozen_report_ = Clock::now();
        const std::string msg = fmt::format(
            "the bed does not freeze yet at t = {:.6g} s: {}{}{}", e.time(),
            v >= f.max_speed ? fmt::format("the fastest particle moves at {:.3g} m/s "
                                           "(dem.frozen_bed.max_speed {} m/s)", v, f.max_speed)
                             : std::string(),
            v >= f.max_speed && lifted ? "; " : "",
            lifted ? fmt::format("the gas lifts {:.3g} of its weight (dem.frozen_bed.max_lift {})",
                                 lift, f.max_lift)
                   : std::string());
        spdlog::info("{}", msg);
        send_progress("not frozen", -1.0, msg, {{"time", e.time()}, {"lift_ratio", lift}, {"max_speed", v}});
      }
      return;
    }
    e.freeze();
    const std::string msg = fmt::format(
        "the bed froze at t = {:.6g} s (fastest particle {:.3g} m/s, gas lift {:.3g} of the "
        "weight): heat only on its {} contacts, coupling step {} s",
        e.time(), v, lift, e.counters().contacts, f.dt_cfd);
    spdlog::info("{}", msg);
    send_progress("frozen", -1.0, msg, {{"time", e.time()}, {"lift_ratio", lift}});
    return;
  }
  if (f.mode == FrozenBedSpec::Mode::Auto && lift > f.thaw_lift) {
    e.thaw();
    ++thaws_;
    const std::string msg = fmt::format(
        "the bed thawed at t = {:.6g} s: the gas lifts {:.3g} of its weight (thaw_lift {}); "
        "full DEM steps again", e.time(), lift, f.thaw_lift);
    spdlog::warn("{}", msg);
    send_progress("thawed", -1.0, msg, {{"time", e.time()}, {"lift_ratio", lift}});
  }
}

void DemServer::send_particle_to_fluid() {
  pb::Envelope& env = envelope();
  pb::ParticleToFluid& p = *env.mutable_particle_to_fluid();
  p.set_step(step_);
  p.set_time(engine_->time());
  if (coupler_) {
    write_exchange(fields_, p);
    (*p.mutable_diagnostics())["min_voidage"] = fields_.min_voidage;
    (*p.mutable_diagnostics())["particles_outside_fluid"] =
        static_cast<double>(coupler_->stats().particles_outside);
  }
  (*p.mutable_diagnostics())["max_speed"] = engine_->max_speed();
  (*p.mutable_diagnostics())["contacts"] = static_cast<double>(engine_->counters().contacts);
  // The fluid may then solve its flow less often (fluid.openfoam.flow_interval); only while
  // frozen, so the messages of other runs are as before.
  if (engine_->frozen()) (*p.mutable_diagnostics())["frozen"] = 1.0;
  peer_->send(env, pb::ROLE_FLUID);
}

void DemServer::watch_speed(double fastest) const {
  if (!(fastest > speed_bound_)) return;
  const ParticleArrays& p = engine_->particles();
  std::size_t worst = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.v[i].squaredNorm() > p.v[worst].squaredNorm()) worst = i;
  }
  throw ServerError(
      pb::Error::CODE_NUMERICAL, 3,
      fmt::format("particle {} moves at {:.4g} m/s at ({:.4g}, {:.4g}, {:.4g}) m after DEM step {} "
                  "(t = {:.6g} s), beyond the energy bound {:.3g} m/s (3 x (insertion speed + free "
                  "fall through the domain + gas speed) + 1 m/s: contacts only dissipate): the "
                  "integration is unstable; dem.dt = {} s against the critical step bedsim check "
                  "reports",
                  p.id[worst], p.v[worst].norm(), p.x[worst].x(), p.x[worst].y(), p.x[worst].z(),
                  engine_->step_count(), engine_->time(), speed_bound_, case_.settings.dt));
}

void DemServer::report_sitting() const {
  spdlog::info("this sitting's {}", describe_times(engine_->counters()));
  spdlog::info("{}", describe(engine_->counters().narrow));
  if (coupled_steps_ == 0) return;
  const double per = 1e3 / static_cast<double>(coupled_steps_);
  spdlog::info(
      "coupling steps of this sitting: {}, {:.2f} ms each in bedsim-dem from the gas received to "
      "the particles sent: {:.2f} ms of DEM steps (full or frozen), {:.2f} ms of the rest "
      "(mapping, deposits, checks, sorts, messages)",
      coupled_steps_, coupled_seconds_ * per, coupled_dem_seconds_ * per,
      (coupled_seconds_ - coupled_dem_seconds_) * per);
}

void DemServer::watch_numerics() const {
  const ParticleArrays& p = engine_->particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const char* what = nullptr;
    if (!p.x[i].allFinite()) what = "position";
    else if (!p.v[i].allFinite()) what = "velocity";
    else if (!std::isfinite(p.temperature[i])) what = "temperature";
    if (what != nullptr) {
      throw ServerError(pb::Error::CODE_NUMERICAL, 3,
                        fmt::format("non-finite {} of particle {} at DEM step {} (t = {:.6g} s): "
                                    "the DEM step is probably too large for the contact "
                                    "stiffness (bedsim check reports the limit)",
                                    what, p.id[i], engine_->step_count(), engine_->time()));
    }
  }
  watch_speed(engine_->max_speed());
}

void DemServer::watch_overlap() {
  const Engine::DeepestOverlap d = engine_->deepest_overlap();
  if (!(d.ratio > 0.1)) return;
  const std::string where = fmt::format(
      "particles {} and {} overlap by {:.3g} m, {:.1f} % of the smaller equal-volume radius, at "
      "({:.4g}, {:.4g}, {:.4g}) m after DEM step {} (t = {:.6g} s)",
      d.id_i, d.id_j, d.overlap, 100.0 * d.ratio, d.point.x(), d.point.y(), d.point.z(),
      engine_->step_count(), engine_->time());
  if (d.ratio > 0.3) {
    throw ServerError(pb::Error::CODE_NUMERICAL, 3,
                      where + ": the particles interpenetrate (above 30 %), the contact no longer "
                              "describes touching bodies; the spring is far too soft for the "
                              "load (raise dem.particle_particle.k_n) or the integration is "
                              "unstable");
  }
  if (overlap_warned_) return;
  overlap_warned_ = true;
  const std::string msg =
      where + ": above 10 % the contact's geometry (normal, point, overlap of the super-ellipsoids) "
              "stops standing for an elastic indentation; dem.particle_particle.k_n is soft for "
              "the load (warned once)";
  spdlog::warn("{}", msg);
  send_progress("warning", -1.0, msg, {{"overlap_ratio", d.ratio}});
}

void DemServer::watch_voidage() const {
  if (fields_.min_voidage > 0.0) return;
  const std::size_t c = fields_.min_voidage_cell;
  const FluidMesh& mesh = coupler_->mesh();
  const Vec3& x = mesh.centres[c];
  throw ServerError(
      pb::Error::CODE_NUMERICAL, 3,
      fmt::format("fluid cell {} (centre ({:.4g}, {:.4g}, {:.4g}) m, volume {:.3g} m^3 as the "
                  "voidage lattice samples it) holds more "
                  "solid than its volume after DEM step {} (t = {:.6g} s): voidage {:.4g}. The "
                  "sub-particles are too large for the cells there (bedsim check reports the "
                  "largest sub-particle against the smallest cell): more "
                  "particles.<name>.subparticles or coarser cells",
                  c, x.x(), x.y(), x.z(), coupler_->voidage_volumes()[c], engine_->step_count(),
                  engine_->time(), fields_.min_voidage));
}

void DemServer::output(const pb::Control& c, std::uint64_t of_sequence) {
  const DemSettings& s = engine_->settings();
  double pixel = 0.5 * std::min({case_.types[0].shape.params().a, case_.types[0].shape.params().b,
                                 case_.types[0].shape.params().c});
  std::map<std::string, double> values =
      series_values(*engine_, s.domain_lo, s.domain_hi, pixel, thermal_start_);
  values["dem_step"] = static_cast<double>(engine_->step_count());
  if (case_.frozen_bed.mode != FrozenBedSpec::Mode::Off) {
    values["frozen"] = engine_->frozen() ? 1.0 : 0.0;
    values["frozen_seconds"] = frozen_seconds_;
    values["lift_ratio"] = engine_->fluid_lift_ratio();
    values["thaws"] = static_cast<double>(thaws_);
  }
  check_biot(values);
  if (!c.path().empty()) snapshots_->write(*engine_, c.path(), engine_->time());
  send_ack(of_sequence, "output", &values);
}

void DemServer::switch_to_shells() {
  // heat.intra_particle = "auto": a material gets radial shells at the end of the first
  // coupling step where its Biot number passes 0.1; its particles' profiles start uniform at
  // their temperatures then (below 0.1 the lumped model is within a few % of uniform).
  if (case_.settings.heat.intra_particle != IntraParticle::Auto) return;
  const std::vector<double> bi = engine_->biot_by_material();
  for (std::size_t m = 0; m < bi.size(); ++m) {
    if (bi[m] <= 0.1 || engine_->has_shells(m)) continue;
    engine_->enable_shells(m);
    const std::string msg = fmt::format(
        "the Biot number of material '{}' reached {:.3g} at t = {:.6g} s: its particles now carry "
        "{} radial shells (heat.intra_particle = \"auto\")",
        case_.materials[m].name, bi[m], engine_->time(), case_.settings.heat.shells);
    spdlog::info("{}", msg);
    send_progress("shells", -1.0, msg, {{"biot", bi[m]}});
  }
}

void DemServer::check_biot(std::map<std::string, double>& values) {
  // Bi = h d_p / k_p with h = (h A) / A of the last evaluation (MODEL.md section 3).
  const std::vector<double> bi_max = engine_->biot_by_material();
  biot_warned_.resize(case_.materials.size(), 0);
  double overall = 0.0;
  for (std::size_t m = 0; m < bi_max.size(); ++m) {
    overall = std::max(overall, bi_max[m]);
    if (bi_max[m] > 0.1 && !biot_warned_[m] && !engine_->has_shells(m) &&
        case_.settings.heat.intra_particle != IntraParticle::Auto) {
      biot_warned_[m] = 1;
      const std::string msg = fmt::format(
          "the Biot number of material '{}' reaches {:.3g}, above the lumped-model limit 0.1: "
          "particle temperatures are not uniform inside, the lumped model overstates the "
          "heating of their cores (heat.intra_particle = \"shells\" or \"auto\" resolves them)",
          case_.materials[m].name, bi_max[m]);
      spdlog::warn("{}", msg);
      send_progress("warning", -1.0, msg, {{"biot", bi_max[m]}});
    }
  }
  values["Biot_max"] = overall;
}

void DemServer::checkpoint(const pb::Control& c, std::uint64_t of_sequence) {
  Engine::State state;
  engine_->save_state(state);
  const CheckpointExtras extras = {{"coupling_step", static_cast<double>(step_)},
                                   {"thermal_energy_start", thermal_start_},
                                   {"frozen_seconds", frozen_seconds_},
                                   {"thaws", static_cast<double>(thaws_)},
                                   {"clock_origin", engine_->clock_origin()}};
  const std::string path = c.path() + "/dem.state";
  try {
    write_checkpoint(path, state, extras, opt_.case_hash);
  } catch (const CheckpointError& e) {
    throw ServerError(pb::Error::CODE_IO, 3, e.what());  // a full disk, say: an I/O error
  }
  send_ack(of_sequence, "checkpoint " + path);
}

void DemServer::send_ack(std::uint64_t of_sequence, const std::string& what,
                         const std::map<std::string, double>* diagnostics) {
  pb::Envelope& env = envelope();
  pb::Ack& a = *env.mutable_ack();
  a.set_of_sequence(of_sequence);
  a.set_what(what);
  if (diagnostics != nullptr) {
    for (const auto& [k, v] : *diagnostics) (*a.mutable_diagnostics())[k] = v;
  }
  peer_->send(env, pb::ROLE_ORCHESTRATOR);
}

void DemServer::send_progress(const std::string& phase, double fraction,
                              const std::string& message,
                              const std::map<std::string, double>& values) {
  pb::Envelope& env = envelope();
  pb::Progress& p = *env.mutable_progress();
  p.set_phase(phase);
  p.set_fraction(fraction);
  p.set_message(message);
  for (const auto& [k, v] : values) (*p.mutable_values())[k] = v;
  peer_->send(env, pb::ROLE_ORCHESTRATOR);
}

}  // namespace

int serve(const ServeOptions& options) { return DemServer(options).run(); }

}  // namespace bedsim::dem
