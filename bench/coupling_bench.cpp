// Coupling overhead on the settled fluidized bed (issue: CFD-DEM coupling benchmark).
//
//   coupling_bench [--steps S] [--repeats R] [--threads N] [--cells NX NY NZ] [--cache DIR]
//
// The DEM side of the coupled loop, as bedsim-dem runs it, with the prescribed backend's
// stand-in on the other end of the real wire: a Hub forwarding frames (a thread, as the
// orchestrator) and a fluid Peer (a thread) answering every ParticleToFluid with the
// FluidToParticle of a uniform air stream (1.2 m/s, 423.15 K) on the box mesh
// (--cells, default 8 x 8 x 150: 10 mm cells over the 80 mm x 80 mm x 1.5 m DEM domain, the
// fluidized bed's [fluid.prescribed]). Per coupling step (dt_cfd / dt = 5 DEM steps) it times:
//   dem       the DEM steps with drag, buoyancy and convection on
//   mapping   gas at the particles (sub-particle averages), the exchange deposits, the new
//             sub-particle weights and the voidage (coupling/coupler)
//   messages  building the ParticleToFluid from the fields, encode and send, and the wait for
//             and decode of the FluidToParticle (two hub hops and the fluid peer's re-encode;
//             the prescribed gas does no other work)
// and reports medians per step and the share of mapping + messages in the step. The messages
// are read and written by bedsim-dem's own code (server/exchange_message.hpp).
// The settled bed is dem_scene_bench's cache (run `dem_scene_bench --scene fluidized-bed`
// first).
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <memory>
#include <chrono>
#include <filesystem>
#include <iostream>

#include <stdlib.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/error.hpp"
#include "bedsim/wire/message.hpp"
#include "bench_scene.hpp"
#include "wire_topology.hpp"
#include "coupling/coupler.hpp"
#include "io/checkpoint.hpp"
#include "server/exchange_message.hpp"

using namespace bedsim::dem;
using namespace bedsim::wire;
using Clock = std::chrono::steady_clock;

namespace {

constexpr auto kDeadline = bedsim::bench::ForwardingTopology::kDeadline;

FluidMesh box_mesh(const Vec3& lo, const Vec3& hi, const std::array<std::uint32_t, 3>& n) {
  FluidMesh m;
  m.cell_count = std::size_t{n[0]} * n[1] * n[2];
  m.bounds_lo = lo;
  m.bounds_hi = hi;
  m.lattice_origin = lo;
  m.lattice_spacing = (hi - lo).cwiseQuotient(Vec3(n[0], n[1], n[2]));
  m.lattice_dims = n;
  const double volume = m.lattice_spacing.prod();
  for (std::uint32_t k = 0; k < n[2]; ++k) {
    for (std::uint32_t j = 0; j < n[1]; ++j) {
      for (std::uint32_t i = 0; i < n[0]; ++i) {
        m.lattice_cell.push_back(static_cast<std::int32_t>(m.centres.size()));
        m.centres.push_back(lo + m.lattice_spacing.cwiseProduct(Vec3(i + 0.5, j + 0.5, k + 0.5)));
        m.volumes.push_back(volume);
      }
    }
  }
  return m;
}

void fill_constant(google::protobuf::RepeatedField<double>* dst, std::size_t n, double v) {
  dst->Resize(static_cast<int>(n), v);
  std::fill(dst->mutable_data(), dst->mutable_data() + n, v);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Coupling overhead on the settled fluidized bed"};
  int steps = 40, repeats = 5, threads = 2;
  std::vector<std::uint32_t> cells = {8, 8, 150};
  std::string cache = "build/bench-cache";
  app.add_option("--steps", steps, "Coupling steps per repeat");
  app.add_option("--repeats", repeats);
  app.add_option("--threads", threads);
  app.add_option("--cells", cells, "Box mesh cells along x, y, z")->expected(3);
  app.add_option("--cache", cache, "dem_scene_bench's cache of settled beds");
  CLI11_PARSE(app, argc, argv);

  const std::string scene = "fluidized-bed";
  const DemCase c = bedsim::bench::load_scene(scene);
  const std::size_t n = c.insertions.at(0).count;
  const std::string file = bedsim::bench::settled_file(cache, scene, n);
  if (!std::filesystem::exists(file)) {
    std::cerr << "no settled bed at " << file << ": run `dem_scene_bench --scene fluidized-bed --cache "
              << cache << "` first\n";
    return 2;
  }
  CheckpointExtras extras;
  const Engine::State settled = read_checkpoint(file, bedsim::bench::settled_tag(scene, n), extras);
  const int substeps = static_cast<int>(std::lround(c.coupling.dt_cfd / c.settings.dt));
  const FluidMesh mesh = box_mesh(c.settings.domain_lo, c.settings.domain_hi, {cells[0], cells[1], cells[2]});
  const std::size_t n_cells = mesh.cell_count;
  omp_set_num_threads(threads);

  char pattern[] = "/tmp/bedsim-coupling-bench-XXXXXX";
  const char* dir = ::mkdtemp(pattern);
  if (dir == nullptr) {
    std::cerr << "cannot create a private directory for the ipc socket under /tmp\n";
    return 1;
  }
  // The wire: hub (forwards) and fluid peer (answers) in threads, the DEM in this one.
  // Air at 423.15 K, 1 atm (ideal gas; Sutherland viscosity; tables for k and cp).
  pb::Envelope gas;
  pb::FluidToParticle& f = *gas.mutable_fluid_to_particle();
  f.mutable_velocity()->Resize(static_cast<int>(3 * n_cells), 0.0);
  for (std::size_t k = 0; k < n_cells; ++k) f.mutable_velocity()->Set(static_cast<int>(3 * k + 2), 1.2);
  fill_constant(f.mutable_temperature(), n_cells, 423.15);
  fill_constant(f.mutable_density(), n_cells, 0.834);
  fill_constant(f.mutable_viscosity(), n_cells, 2.37e-5);
  fill_constant(f.mutable_conductivity(), n_cells, 0.0350);
  fill_constant(f.mutable_heat_capacity(), n_cells, 1016.0);
  auto wire = std::make_unique<bedsim::bench::ForwardingTopology>(
      ipc_endpoint(dir, "hub"), "coupling_bench", [&](pb::Envelope& in) -> pb::Envelope& {
        f.set_step(in.particle_to_fluid().step());
        f.set_time(in.particle_to_fluid().time());
        return gas;
      });
  Peer& dem = wire->dem();

  std::vector<double> t_dem, t_map, t_msg;
  for (int r = 0; r < repeats; ++r) {
    Engine e = make_engine(c);
    e.load_state(settled);
    e.sort_spatially();  // where a run's sorts would have put them
    e.fluid().drag = c.coupling.drag;
    e.fluid().buoyancy = c.coupling.buoyancy;
    e.fluid().drag_area = c.coupling.drag_area;
    e.fluid().nusselt = c.coupling.nusselt;
    Coupler coupler(mesh, e);
    ExchangeFields fields;
    fields.resize(n_cells);
    coupler.map(e);
    coupler.deposit_voidage(e, fields);
    pb::Envelope out, in;
    double dem_s = 0.0, map_s = 0.0, msg_s = 0.0;
    for (int s = 0; s <= steps; ++s) {
      const auto t0 = Clock::now();
      pb::ParticleToFluid& p = *out.mutable_particle_to_fluid();
      p.set_step(static_cast<std::uint64_t>(s));
      p.set_time(e.time());
      write_exchange(fields, p);
      dem.send(out, pb::ROLE_FLUID);
      dem.receive(in, kDeadline);
      check_array_lengths(in, n_cells);
      const auto t1 = Clock::now();
      coupler.gas_to_particles(gas_fields(in.fluid_to_particle()), fields.voidage, e);
      e.fluid().active = true;
      e.exchange().reset(e.size());
      const auto t2 = Clock::now();
      for (int k = 0; k < substeps; ++k) e.step();
      const auto t3 = Clock::now();
      coupler.deposit_exchange(e, fields);
      e.sort_if_due(static_cast<std::uint64_t>(substeps));  // where bedsim-dem sorts
      coupler.map(e);
      coupler.deposit_voidage(e, fields);
      const auto t4 = Clock::now();
      if (s == 0) continue;  // the first step warms caches and the message buffers
      auto sec = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
      msg_s += sec(t0, t1);
      map_s += sec(t1, t2) + sec(t3, t4);
      dem_s += sec(t2, t3);
    }
    t_dem.push_back(dem_s / steps);
    t_map.push_back(map_s / steps);
    t_msg.push_back(msg_s / steps);
  }
  wire.reset();
  std::error_code ignored;
  std::filesystem::remove_all(dir, ignored);

  const double dem_m = median(t_dem), map_m = median(t_map), msg_m = median(t_msg);
  const double total = dem_m + map_m + msg_m;
  std::cout << fmt::format(
      "scene {} ({} particles), {} x {} x {} = {} cells, {} DEM steps per coupling step, {} "
      "threads, {} steps x {} repeats\n"
      "  per coupling step (medians): DEM {:.2f} ms, mapping {:.3f} ms, messages {:.3f} ms\n"
      "  coupling overhead (mapping + messages): {:.2f} % of the step (mapping {:.2f} %, "
      "messages {:.2f} %)\n",
      scene, settled.particles.size(), cells[0], cells[1], cells[2], n_cells, substeps, threads,
      steps, repeats, 1e3 * dem_m, 1e3 * map_m, 1e3 * msg_m, 100.0 * (map_m + msg_m) / total,
      100.0 * map_m / total, 100.0 * msg_m / total);
  return 0;
}
