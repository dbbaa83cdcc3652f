#include "case_file.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "bedsim/wire/message.hpp"

namespace bedsim::orch {

using config::KeySpec;
using config::Reader;

const std::vector<KeySpec>& orchestrator_keys() {
  static const std::vector<KeySpec> keys = {
      {"case", "table", "-", "-", "What the case is"},
      {"case.name", "string", "-", "the file name", "Short name (used in titles)"},
      {"case.description", "string", "-", "\"\"", "One line about the case"},
      {"run", "table", "-", "required", "Run control (not part of the physics hash)"},
      {"run.end_time", "number", "s", "required", "Simulated time to reach (after settling)"},
      {"run.output_interval", "number", "s", "end_time / 100", "Simulated time between series rows"},
      {"run.snapshot_interval", "number", "s", "end_time / 10",
       "Simulated time between particle and fluid snapshots (0: none)"},
      {"run.checkpoint_interval", "number", "s", "900", "Wall-clock time between checkpoints"},
      {"run.threads", "integer", "-", "1", "DEM threads (results are identical for any count)"},
      {"run.step_timeout", "number", "s", "600", "Longest wait for a peer's next message"},
      {"run.heartbeat_interval", "number", "s", "1", "ZeroMQ heartbeat interval"},
      {"run.heartbeat_timeout", "number", "s", "10", "A peer silent this long counts as gone"},
      {"fluid", "table", "-", "backend none", "The gas"},
      {"fluid.backend", "string", "-", "\"none\"",
       "\"none\" (DEM only), \"prescribed\", \"builtin\" (bedsim-fluid) or \"openfoam\"; recorded fluid messages: `bedsim replay FILE --side dem`"},
      {"fluid.openfoam", "table", "-", "-", "bedsimFoam settings (written to constant/bedsimProperties)"},
      {"fluid.openfoam.template", "string", "-", "\"openfoam\"",
       "OpenFOAM case folder (system/, constant/, 0/), relative to the case file"},
      {"fluid.openfoam.processes", "integer", "-", "1", "MPI ranks (decomposePar + mpirun when > 1; slabs along z unless the template's decomposeParDict has this many subdomains)"},
      {"fluid.openfoam.inlet_velocity", "number", "m/s", "required", "Superficial inlet velocity, +z"},
      {"fluid.openfoam.inlet_temperature", "number", "K", "required", "Inlet gas temperature"},
      {"fluid.openfoam.initial_temperature", "number", "K", "inlet_temperature", "Initial gas temperature"},
      {"fluid.openfoam.pressure", "number", "Pa", "101325", "Thermodynamic pressure p0 (low Mach)"},
      {"fluid.openfoam.lattice_spacing", "number", "m", "the backend's default",
       "Voxel size of the cell-lookup lattice"},
      {"fluid.openfoam.cells", "vector3", "-", "the template's",
       "Cells along x, y, z of a one-block template mesh (blockMeshDict's hex block rewritten; "
       "the cell size knob of docs/speed-accuracy.md)"},
      {"fluid.openfoam.flow_interval", "integer", "-", "1",
       "While the bed is frozen and its voidage equals the step before's, solve the flow "
       "(momentum, pressure) only every this many coupling steps, the energy equation every step "
       "(docs/fluid-openfoam.md)"},
  };
  return keys;
}

namespace {

/// Sections and who owns them; nullptr: bedsim itself.
struct Section {
  const char* name;
  const char* owner;
};
const Section kSections[] = {
    {"case", nullptr},          {"run", nullptr},           {"fluid", nullptr},
    {"materials", "bedsim-dem"}, {"particles", "bedsim-dem"}, {"walls", "bedsim-dem"},
    {"dem", "bedsim-dem"},       {"heat", "bedsim-dem"},      {"coupling", "bedsim-dem"},
    {"settle", "bedsim-dem"},
};

}  // namespace

LoadedCase load_with_overrides(const std::string& file, const std::vector<std::string>& sets) {
  LoadedCase c;
  c.file = file;
  c.directory = std::filesystem::absolute(file).parent_path().string();
  c.table = config::load_case(file);
  for (const std::string& s : sets) c.overridden.push_back(config::apply_override(c.table, s));
  return c;
}

std::string key_location(const LoadedCase& c, const std::string& key) {
  if (std::find(c.overridden.begin(), c.overridden.end(), key) != c.overridden.end()) {
    return fmt::format("{} (--set {})", c.file, key);
  }
  const toml::node* n = c.table.at_path(key).node();
  if (n == nullptr) return c.file;
  const toml::source_region& src = n->source();
  if (src.begin.line > 0) return fmt::format("{}:{}", c.file, src.begin.line);
  return c.file;
}

RunSettings read_run_settings(const LoadedCase& c) {
  for (const auto& [key, node] : c.table) {
    bool known = false;
    for (const Section& s : kSections) known = known || key.str() == s.name;
    if (!known) {
      std::string names;
      for (const Section& s : kSections) names += std::string(names.empty() ? "" : ", ") + s.name;
      const int line = static_cast<int>(node.source().begin.line);
      throw config::CaseError(line > 0 ? fmt::format("{}:{}", c.file, line) : c.file,
                              std::string(key.str()),
                              fmt::format("unknown section; a case has: {}", names));
    }
  }
  auto consumed = std::make_shared<config::Consumed>();
  const Reader top = Reader::root(c.table, c.file, orchestrator_keys(), consumed);
  RunSettings s;
  const Reader cs = top.table("case");
  s.name = cs.text("name", std::filesystem::path(c.file).stem().string());
  s.description = cs.text("description", "");
  const Reader run = top.table("run", true);
  s.end_time = run.positive("end_time", run.number("end_time"));
  s.output_interval = run.positive("output_interval", run.number("output_interval", s.end_time / 100.0));
  s.snapshot_interval = run.non_negative("snapshot_interval", run.number("snapshot_interval", s.end_time / 10.0));
  s.checkpoint_interval = run.positive("checkpoint_interval", run.number("checkpoint_interval", 900.0));
  const std::int64_t threads = run.integer("threads", 1);
  if (threads < 1 || threads > 1024) run.fail("threads", fmt::format("expected 1 to 1024, found {}", threads));
  s.threads = static_cast<int>(threads);
  s.step_timeout = run.positive("step_timeout", run.number("step_timeout", 600.0));
  s.heartbeat_interval_ms = static_cast<int>(1000.0 * run.positive("heartbeat_interval", run.number("heartbeat_interval", 1.0)));
  s.heartbeat_timeout_ms = static_cast<int>(1000.0 * run.positive("heartbeat_timeout", run.number("heartbeat_timeout", 10.0)));
  if (s.heartbeat_timeout_ms <= s.heartbeat_interval_ms) {
    run.fail("heartbeat_timeout", "must exceed run.heartbeat_interval");
  }
  const Reader fluid = top.table("fluid");
  s.backend = fluid.choice("backend", "none", {"none", "prescribed", "openfoam", "builtin", "replay"});
  if (s.backend == "openfoam") {
    const Reader of = fluid.table("openfoam", true);
    s.openfoam_template = of.text("template", "openfoam");
    const std::int64_t np = of.integer("processes", 1);
    if (np < 1 || np > 256) of.fail("processes", "expected 1 to 256 MPI ranks");
    s.openfoam_processes = static_cast<int>(np);
    s.inlet_velocity = of.non_negative("inlet_velocity", of.number("inlet_velocity"));
    s.inlet_temperature = of.positive("inlet_temperature", of.number("inlet_temperature"));
    s.initial_temperature = of.positive("initial_temperature", of.number("initial_temperature", s.inlet_temperature));
    s.pressure0 = of.positive("pressure", of.number("pressure", 101325.0));
    s.lattice_spacing = of.non_negative("lattice_spacing", of.number("lattice_spacing", 0.0));
    if (of.has("cells")) {
      const std::array<double, 3> n = of.vector3("cells");
      for (int d = 0; d < 3; ++d) {
        if (!(n[d] >= 1.0 && n[d] <= 10000.0 && n[d] == std::floor(n[d]))) {
          of.fail("cells", fmt::format("expected three whole numbers of cells from 1 to 10000, found "
                                       "{} along {}", n[d], "xyz"[d]));
        }
        s.openfoam_cells[static_cast<std::size_t>(d)] = static_cast<int>(n[d]);
      }
    }
    const std::int64_t flow = of.integer("flow_interval", 1);
    if (flow < 1 || flow > 100000) of.fail("flow_interval", "expected 1 to 100000 coupling steps");
    s.flow_interval = static_cast<int>(flow);
  } else if (fluid.has("openfoam")) {
    // The table may stay in the file for other backends; its keys are still checked.
    const Reader of = fluid.table("openfoam");
    of.text("template", "openfoam");
    of.integer("processes", 1);
    of.number("inlet_velocity", 0.0);
    of.number("inlet_temperature", 0.0);
    of.number("initial_temperature", 0.0);
    of.number("pressure", 0.0);
    of.number("lattice_spacing", 0.0);
    if (of.has("cells")) of.vector3("cells");
    of.integer("flow_interval", 1);
  }
  // The gas sees the DEM's gravity; bedsim-dem validates dem.gravity, bedsim only reads it.
  if (const toml::array* g = c.table.at_path("dem.gravity").as_array(); g != nullptr && g->size() == 3) {
    for (std::size_t d = 0; d < 3; ++d) {
      if (const auto v = (*g)[d].value<double>()) s.gravity[d] = *v;
    }
  }
  // Sub-tables of [fluid] owned by the backends are checked by them.
  for (const char* owned : {"prescribed", "builtin"}) {
    if (const toml::node* n = c.table.at_path(std::string("fluid.") + owned).node()) {
      (void)n;
      consumed->mark(std::string("fluid.") + owned);
      const toml::table* t = c.table.at_path(std::string("fluid.") + owned).as_table();
      if (t != nullptr) {
        std::function<void(const toml::table&, const std::string&)> mark =
            [&](const toml::table& tt, const std::string& prefix) {
              for (const auto& [k, v] : tt) {
                const std::string key = prefix + "." + std::string(k.str());
                consumed->mark(key);
                if (v.is_table()) mark(*v.as_table(), key);
              }
            };
        mark(*t, std::string("fluid.") + owned);
      }
    }
  }
  for (const char* section : {"case", "run", "fluid"}) {
    if (c.table.get(section) != nullptr) top.table(section).finish();
  }
  return s;
}

std::string resolved_text(const LoadedCase& c) { return config::to_toml(c.table); }

std::string physics_hash(const LoadedCase& c) {
  toml::table physics = c.table;
  physics.erase("run");
  return wire::sha256_hex(config::to_toml(physics));
}

}  // namespace bedsim::orch
