// CFD time per coupling step of bedsimFoam (docs/performance.md, "Fluid: OpenFOAM").
//
// Each benchmark prepares a scratch copy of a case (blockMesh, decomposePar for 2 ranks),
// starts bedsimFoam and plays the DEM over the real wire. One iteration is one coupling
// step: ParticleToFluid out, FluidToParticle back, with fixed inputs prepared beforehand
// (a packed bed, eps = 0.45, with drag and heat exchange of the size the fixed bed has), so
// what is timed is the gas step plus the exchange. The solver is started once per
// configuration and kept across repetitions; the counters give the median wall time of the
// single steps of a repetition and the solver's CPU time per step (all its processes; on 2
// ranks it includes MPI's busy waiting; on a machine shared with other work the wall time
// measures the sharing too). Run:
//   build/bin/foam_step --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <algorithm>
#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "foam_harness.hpp"

namespace {

using namespace bedsim::test;

struct Config {
  std::string case_name;
  int ranks;
  double dt;  // s, dt_CFD of the case (MODEL.md 7.1, 7.2)
  CaseSettings settings;
};

// A running bedsimFoam with its DEM dummy, kept for all repetitions of one configuration.
struct Session {
  explicit Session(const Config& config)
      : foam_case(scratch.path(), config.case_name, config.settings), dem(scratch.path()) {
    foam_case.block_mesh();
    if (config.ranks > 1) foam_case.decompose();
    fluid = start_bedsim_foam(foam_case, dem, config.ranks);
    dem.handshake();
    const std::size_t n = dem.cells();
    // A packed bed: eps = 0.45, Kd ~ 4e3 kg/(m^3 s) (the drag of 2-3 mm particles at
    // 2 m/s), heat exchange 3e4 W/(m^3 K) with particles at 300 K.
    input = uniform_input(n, 0, 0.0, 0.45);
    dem.step(input);
    for (std::size_t c = 0; c < n; ++c) {
      input.set_drag_coefficient(static_cast<int>(c), 4.0e3);
      input.set_heat_coefficient(static_cast<int>(c), 3.0e4);
      input.set_heat_coefficient_temperature(static_cast<int>(c), 3.0e4 * 300.0);
    }
    dt = config.dt;
  }
  ~Session() {
    try {
      dem.control(pb::Control::KIND_STOP);
      fluid->wait(milliseconds(60000));
    } catch (...) {
    }
  }
  ScratchDir scratch;
  FoamCase foam_case;
  DemDummy dem;
  std::unique_ptr<Child> fluid;
  pb::ParticleToFluid input;
  std::uint64_t step = 0;
  double dt = 0.0;
};

std::map<std::string, std::unique_ptr<Session>>& sessions() {
  static std::map<std::string, std::unique_ptr<Session>> all;
  return all;
}

void foam_step(benchmark::State& state, const Config& config) {
  const std::string key = config.case_name + "/" + std::to_string(config.ranks);
  std::unique_ptr<Session>& session = sessions()[key];
  if (!session) session = std::make_unique<Session>(config);
  std::vector<double> samples;
  samples.reserve(1024);
  const double cpu_before = tree_cpu_seconds(session->fluid->pid());
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): Google Benchmark's loop
    ++session->step;
    session->input.set_step(session->step);
    session->input.set_time(static_cast<double>(session->step) * session->dt);
    const auto start = std::chrono::steady_clock::now();
    const pb::FluidToParticle out = session->dem.step(session->input);
    samples.push_back(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    benchmark::DoNotOptimize(out);
  }
  std::nth_element(samples.begin(), samples.begin() + samples.size() / 2, samples.end());
  state.counters["step_median_ms"] = 1e3 * samples[samples.size() / 2];
  state.counters["solver_cpu_ms"] = 1e3 * (tree_cpu_seconds(session->fluid->pid()) - cpu_before) /
                                    static_cast<double>(samples.size());
  state.counters["cells"] = static_cast<double>(session->dem.cells());
}

CaseSettings fixed_bed() {
  CaseSettings s;
  s.inlet_velocity = 2.0;
  s.inlet_temperature = 373.15;
  s.initial_temperature = 298.15;
  return s;
}

CaseSettings fluidized_bed() {
  CaseSettings s;
  s.inlet_velocity = 1.2;
  s.inlet_temperature = 423.15;
  s.initial_temperature = 300.0;
  return s;
}

const bool registered = [] {
  if (!have_bedsim_foam()) return false;
  for (const Config& c :
       {Config{"fixed-bed", 1, 1e-4, fixed_bed()}, Config{"fixed-bed", 2, 1e-4, fixed_bed()},
        Config{"fluidized-bed", 1, 2e-4, fluidized_bed()},
        Config{"fluidized-bed", 2, 2e-4, fluidized_bed()}}) {
    const std::string name = "foam_step/" + c.case_name + "/ranks:" + std::to_string(c.ranks);
    benchmark::RegisterBenchmark(name.c_str(), [c](benchmark::State& s) { foam_step(s, c); })
        ->Unit(benchmark::kMillisecond)
        ->Iterations(100);
  }
  return true;
}();

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (!registered) {
    std::fprintf(stderr, "foam_step: %s was not built; nothing to measure\n",
                 bedsim_foam_program().c_str());
    return 1;
  }
  benchmark::RunSpecifiedBenchmarks();
  sessions().clear();
  benchmark::Shutdown();
  return 0;
}
