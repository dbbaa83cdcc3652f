// Times the DEM on settled beds of the paper's cylinders (issue: DEM core benchmark).
//
//   dem_scene_bench --scene fixed-bed|fluidized-bed | --case FILE [--lammps-dump FILE]
//                   [--threads N] [--steps S] [--repeats R] [--cache DIR] [--count N] [--heat]
//                   [--no-sort] [--tile K [--tile-settle-until S]]
//
// The bed is built from the case file (cases/<scene>/<scene>.toml, or --case: particles,
// walls, contact law, time step), poured and settled once, and cached as a checkpoint in
// --cache (default build/bench-cache). Or, with --lammps-dump, the bed is another program's:
// the positions and velocities of a LAMMPS/LIGGGHTS custom dump (bench/peer-spheres). Then R
// repeats of S steps are timed from the settled state; the report gives the median
// particle-steps per second, contact evaluations per second, the share of time per phase and
// the memory per particle. As in a run, the particles are sorted in space (Engine::
// sort_spatially) when the timing starts and every dem.sort_interval steps; --no-sort times
// them in the order saved, never sorted. --tile K lays K x K copies of the settled bed side by
// side in x and y (a box K times as wide and deep, its outer walls moved out; the copies meet
// where the inner walls stood): the same bed at K^2 times the particles, for the cost per
// particle-step against the bed's size. The tiled bed (its contact history begun afresh, also
// for K = 1) runs until it has settled by the case's criterion, at least 200 steps, but never
// beyond --tile-settle-until simulated seconds (the cap wins), and is cached beside the
// settled bed.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "engine/insertion.hpp"
#include "io/case_config.hpp"
#include "io/checkpoint.hpp"
#include "bench_scene.hpp"

using namespace bedsim::dem;
using bedsim::bench::load_scene;
namespace fs = std::filesystem;

namespace {

std::size_t bytes_per_particle(const Engine& e) {
  Engine::State s;
  e.save_state(s);
  std::size_t bytes = 0;
  s.particles.visit([&](const auto& a) { bytes += a.capacity() * sizeof(a[0]); });
  bytes += s.pair_state.capacity() * sizeof(Engine::PairState) +
           s.list_second.capacity() * sizeof(std::uint32_t) * 3 +  // second, first, reverse
           s.list_offset.capacity() * sizeof(std::uint32_t) * 2 +
           s.wall_state.capacity() * sizeof(Engine::WallState) +
           s.list_reference.capacity() * sizeof(Vec3);
  // Pair results (force, point, heat, normal force, overlap) live beside the pair states.
  bytes += s.pair_state.size() * (2 * sizeof(Vec3) + 3 * sizeof(double));
  return e.size() ? bytes / e.size() : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"DEM benchmark on settled beds"};
  std::string scene = "fixed-bed", cache = "build/bench-cache";
  int threads = 1, steps = 2000, repeats = 5;
  std::size_t count = 0;
  std::string case_file, dump_file;
  auto* scene_opt =
      app.add_option("--scene", scene)->check(CLI::IsMember({"fixed-bed", "fluidized-bed"}));
  app.add_option("--case", case_file, "A case file instead of --scene (its DEM part)")
      ->check(CLI::ExistingFile)
      ->excludes(scene_opt);
  app.add_option("--lammps-dump", dump_file,
                 "Time the bed of this LAMMPS/LIGGGHTS custom dump (columns id x y z vx vy vz "
                 "omegax omegay omegaz, one particle type) instead of pouring one")
      ->check(CLI::ExistingFile);
  app.add_option("--threads", threads);
  app.add_option("--steps", steps);
  app.add_option("--repeats", repeats);
  app.add_option("--cache", cache);
  app.add_option("--count", count, "Particle count (default: the case's)");

  double settle_until = 0.0;
  app.add_option("--settle-until", settle_until,
                 "Cache the bed at this simulated time if it has not settled by then, s (default: "
                 "twice the case's settle.max_time)");
  bool with_heat = false;
  int tile = 0;
  app.add_option("--tile", tile,
                 "Time K x K copies of the settled bed side by side (a box of planes; their "
                 "contact history begun afresh, also for K = 1)")
      ->check(CLI::Range(1, 16));
  double tile_settle_until = 0.5;
  app.add_option("--tile-settle-until", tile_settle_until,
                 "With --tile: cache the tiled bed this many simulated seconds after tiling if it "
                 "has not settled by the case's criterion by then (default 0.5; a cached tiled bed "
                 "is reused: delete it to settle again)");

  bool no_sort = false;
  app.add_flag("--no-sort", no_sort, "Keep the saved particle order (no spatial sorts)");
  app.add_flag("--heat", with_heat, "Also time the steps with heat transfer on; report the overhead");
  CLI11_PARSE(app, argc, argv);
  if (!(tile_settle_until > 0.0)) {
    std::cerr << fmt::format("--tile-settle-until: expected a positive time in seconds, got {}\n",
                             tile_settle_until);
    return 2;
  }

  if (!case_file.empty()) scene = fs::path(case_file).stem().string();
  DemCase heated = case_file.empty() ? load_scene(scene, count)
                                     : bedsim::bench::load_case_file(case_file, count);
  if (with_heat && !heated.settings.heat.enabled) {
    std::cerr << "the case has heat transfer off: --heat measures nothing\n";
    return 2;
  }
  DemCase c = heated;
  c.settings.heat.enabled = false;
  if (settle_until <= 0.0) settle_until = 2.0 * c.settle.max_time;
  const std::size_t n = c.insertions.at(0).count;
  fs::create_directories(cache);
  const std::string file = bedsim::bench::settled_file(cache, scene, n);
  const std::string tag = bedsim::bench::settled_tag(scene, n);
  omp_set_num_threads(2);
  CheckpointExtras extras;
  Engine::State settled;
  if (!dump_file.empty()) {
    // Another program's bed: its particles where it left them, at rest orientation (spheres).
    bedsim::bench::DumpBed bed;
    try {
      bed = bedsim::bench::read_lammps_dump(dump_file);
    } catch (const std::exception& err) {
      std::cerr << "dem_scene_bench: " << err.what() << "\n";
      return 2;
    }
    if (c.types.size() != 1) {
      std::cerr << "--lammps-dump: the case has " << c.types.size()
                << " particle types; a dump is read as one\n";
      return 2;
    }
    Engine e = make_engine(c);
    const double t0 = c.insertions.at(0).temperature;
    for (std::size_t i = 0; i < bed.x.size(); ++i) {
      e.add_particle(0, bed.x[i], Quat::Identity(), bed.v[i], bed.omega[i], t0);
    }
    e.save_state(settled);
    extras["settle_time"] = 0.0;
    extras["settle_max_speed"] = e.max_speed();
    std::cerr << fmt::format("{} particles from {} (timestep {}), max speed {:.3g} m/s\n",
                             bed.x.size(), dump_file, bed.timestep, e.max_speed());
  } else if (!fs::exists(file)) {
    Engine e = make_engine(c);
    const auto t0 = std::chrono::steady_clock::now();
    insert_particles(e, c.insertions[0]);
    SettleClock calm(c.settle, c.settings.dt);
    while (!calm.settled() && e.time() < settle_until) {
      e.step();
      calm.after_step(e.max_speed());
      if (e.step_count() % 5000 == 0) {
        const ParticleArrays& p = e.particles();
        std::size_t fastest = 0;
        for (std::size_t i = 1; i < p.size(); ++i) {
          if (p.v[i].squaredNorm() > p.v[fastest].squaredNorm()) fastest = i;
        }
        std::cerr << fmt::format(
            "settling {}: t = {:.3f} s, max speed {:.3g} m/s (particle {} at ({:.4f}, {:.4f}, "
            "{:.4f}) m, spin {:.3g} rad/s), {:.0f} s wall\n",
            scene, e.time(), e.max_speed(), fastest, p.x[fastest].x(), p.x[fastest].y(),
            p.x[fastest].z(), p.omega[fastest].norm(),
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      }
    }
    Engine::State s;
    e.save_state(s);
    write_checkpoint(file, s, {{"settle_time", e.time()}, {"settle_max_speed", e.max_speed()}}, tag);
    std::cerr << fmt::format("{} {} particles in {:.3f} s simulated (max speed {:.3g} m/s); cached in {}\n",
                             calm.settled() ? "settled" : "NOT settled to the case's criterion:",
                             n, e.time(), e.max_speed(), file);
  }
  if (dump_file.empty()) settled = read_checkpoint(file, tag, extras);
  if (tile > 0) {
    // K x K copies: the domain and the walls facing -x and -y moved out by (K - 1) widths, a
    // width being the distance between the walls that face each other (the domain may be
    // wider than the box it holds).
    double x_lo = NAN, x_hi = NAN, y_lo = NAN, y_hi = NAN;
    for (const Wall& w : c.walls) {
      if (w.kind != Wall::Kind::Plane) {
        std::cerr << "--tile: the wall '" << w.name << "' is not a plane; tiling needs a box\n";
        return 2;
      }
      if (w.direction.x() > 0.5) x_lo = w.point.x();
      if (w.direction.x() < -0.5) x_hi = w.point.x();
      if (w.direction.y() > 0.5) y_lo = w.point.y();
      if (w.direction.y() < -0.5) y_hi = w.point.y();
    }
    if (!(x_hi > x_lo && y_hi > y_lo)) {
      std::cerr << "--tile: the case needs plane walls facing +x, -x, +y and -y around the bed\n";
      return 2;
    }
    const double wx = x_hi - x_lo, wy = y_hi - y_lo;
    for (DemCase* d : {&c, &heated}) {
      d->settings.domain_hi.x() += (tile - 1) * wx;
      d->settings.domain_hi.y() += (tile - 1) * wy;
      for (Wall& w : d->walls) {
        if (w.direction.x() < -0.5) w.point.x() += (tile - 1) * wx;
        if (w.direction.y() < -0.5) w.point.y() += (tile - 1) * wy;
      }
    }
    // The tiled bed settles once (the seams, where the inner walls stood, give way; every
    // contact gets a history) by the case's own criterion, at least 200 steps, and is cached.
    const std::string tile_file = fmt::format("{}/{}-{}-tile{}.state", cache, scene, n, tile);
    const std::string tile_tag = fmt::format("bench {} {} tile {}", scene, n, tile);
    CheckpointExtras tile_extras;
    if (fs::exists(tile_file)) {
      settled = read_checkpoint(tile_file, tile_tag, tile_extras);
      std::cerr << fmt::format("{} x {} copies of the bed from {} (settled for {:.4f} s after "
                               "tiling, then max speed {:.3g} m/s)\n",
                               tile, tile, tile_file, tile_extras["settle_time"],
                               tile_extras["settle_max_speed"]);
    } else {
      Engine e = make_engine(c);
      const ParticleArrays& p = settled.particles;
      for (int ty = 0; ty < tile; ++ty) {
        for (int tx = 0; tx < tile; ++tx) {
          const Vec3 shift(tx * wx, ty * wy, 0.0);
          for (std::size_t i = 0; i < p.size(); ++i) {
            e.add_particle(p.type[i], p.x[i] + shift, p.q[i], p.v[i], p.omega[i], p.temperature[i]);
          }
        }
      }
      const auto t0 = std::chrono::steady_clock::now();
      SettleClock calm(c.settle, c.settings.dt);
      int taken = 0;
      while ((taken < 200 || !calm.settled()) && e.time() < tile_settle_until) {
        e.step();
        e.sort_if_due(1);
        ++taken;
        calm.after_step(e.max_speed());
        if (taken % 1000 == 0) {
          std::cerr << fmt::format("settling {} x {} copies: t = {:.4f} s, max speed {:.3g} m/s, "
                                   "calm for {:.4f} s of {:.3f}, {:.0f} s wall\n",
                                   tile, tile, e.time(), e.max_speed(), calm.calm_time(), c.settle.hold_time,
                                   std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
      }
      const bool calmed = calm.settled();
      e.save_state(settled);
      tile_extras["settle_time"] = e.time();
      tile_extras["settle_max_speed"] = e.max_speed();
      write_checkpoint(tile_file, settled, tile_extras, tile_tag);
      std::cerr << fmt::format("{} x {} copies of the bed: {} particles in a {:.3f} x {:.3f} m box, "
                               "{} steps run, {} (max speed {:.3g} m/s); cached in {}\n",
                               tile, tile, e.size(), tile * wx, tile * wy, taken,
                               calmed ? "settled by the case's criterion"
                                      : "NOT settled by the case's criterion",
                               e.max_speed(), tile_file);
    }
  }
  omp_set_num_threads(threads);
  struct Timing {
    std::vector<double> rates, contact_rates, narrow_rates;
    EngineCounters last;
    double contacts_per_particle = 0.0, pairs_per_particle = 0.0, box_per_particle = 0.0;
    std::size_t memory = 0;
    std::uint64_t builds = 0;  // list rebuilds in the timed steps
  };
  auto time_once = [&](const DemCase& scene_case, Timing& t) {
    Engine e = make_engine(scene_case);
    e.load_state(settled);
    if (no_sort) {
      e.settings().sort_interval = 0;
    } else {
      e.sort_spatially();  // where a run's sorts would have put them
    }
    e.step();  // warm caches and the list
    const EngineCounters before = e.counters();
    std::uint64_t contacts = 0, narrow = 0, box = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (int s = 0; s < steps; ++s) {
      e.step();
      e.sort_if_due(1);
      contacts += e.counters().contacts + e.counters().wall_contacts;
      narrow += e.counters().narrow_calls;
      box += e.counters().box_tests;
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    t.rates.push_back(static_cast<double>(e.size()) * steps / wall);
    t.contact_rates.push_back(static_cast<double>(contacts) / wall);
    t.narrow_rates.push_back(static_cast<double>(narrow) / wall);
    t.last = e.counters();
    t.builds = e.counters().list_builds - before.list_builds;
    t.last.seconds_integration -= before.seconds_integration;
    t.last.seconds_list -= before.seconds_list;
    t.last.seconds_pairs -= before.seconds_pairs;
    t.last.seconds_particles -= before.seconds_particles;
    t.last.list_builds -= before.list_builds;
    t.contacts_per_particle = static_cast<double>(contacts) / steps / static_cast<double>(e.size());
    t.pairs_per_particle = static_cast<double>(e.counters().pairs) / static_cast<double>(e.size());
    t.box_per_particle = static_cast<double>(box) / steps / static_cast<double>(e.size());
    t.memory = bytes_per_particle(e);
  };
  Timing cold, hot;
  for (int r = 0; r < repeats; ++r) {
    time_once(c, cold);
    if (with_heat) time_once(heated, hot);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  const EngineCounters& last = cold.last;
  const NarrowPhaseStats& nc = last.narrow;
  const double flat = nc.calls > 0 ? 100.0 * static_cast<double>(nc.flat) / static_cast<double>(nc.calls) : 0.0;
  std::cout << fmt::format(
      "scene {} ({} particles, {} {:.3f} s, then max speed {:.3g} m/s), {} threads, {} "
      "steps x {} repeats\n"
      "  particle-steps/s (median)     {:.4g}\n"
      "  contact evaluations/s         {:.4g}   ({:.2f} touching contacts per particle, incl. walls)\n"
      "  narrow-phase calls/s          {:.4g}   (held, shown apart or solved)\n"
      "  list pairs per particle       {:.2f}; box tests per particle-step {:.2f}; list rebuilt {} "
      "times in the last repeat\n"
      "  time shares, last repeat: {}\n"
      "  memory per particle           {} bytes\n"
      "  narrow phase: fallbacks {}, failures {} (cumulative in the last repeat)\n"
      "  narrow phase, last repeat: {}; flat {:.1f} %\n",
      scene, settled.particles.size(), dump_file.empty() ? "poured for" : "from the dump, at",
      extras["settle_time"], extras["settle_max_speed"], threads,
      steps, repeats,
      median(cold.rates), median(cold.contact_rates), cold.contacts_per_particle,
      median(cold.narrow_rates), cold.pairs_per_particle, cold.box_per_particle, cold.builds,
      describe_times(last), cold.memory, last.narrow.fallback, last.narrow.failures,
      describe(nc), flat);
  if (with_heat) {
    const double off = median(cold.rates), on = median(hot.rates);
    std::cout << fmt::format(
        "  with heat transfer on          {:.4g} particle-steps/s: heat costs {:.1f} % of the step "
        "(median step {:.3g} us vs {:.3g} us per particle)\n",
        on, 100.0 * (off / on - 1.0) / (off / on), 1e6 / on, 1e6 / off);
  }
  return 0;
}
