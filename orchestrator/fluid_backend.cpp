#include "fluid_backend.hpp"

#include <sched.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace bedsim::orch {

namespace fs = std::filesystem;

std::vector<std::string> fluid_check_command(const RunSettings& s, const std::string& bin,
                                             const std::string& case_path) {
  if (s.backend == "prescribed") return {bin + "/bedsim-fluid-prescribed", "check", case_path};
  if (s.backend == "builtin") return {bin + "/bedsim-fluid", "check", case_path};
  return {};
}

namespace {

/// Runs an OpenFOAM utility in a case directory with its output in a log; throws on failure.
void run_utility(const std::vector<std::string>& argv, const fs::path& case_dir,
                 const fs::path& log) {
  std::string cmd = "cd '" + fs::absolute(case_dir).string() + "' && WM_PROJECT_DIR=/usr/share/openfoam";
  for (const std::string& a : argv) cmd += " '" + a + "'";
  cmd += " > '" + fs::absolute(log).string() + "' 2>&1";
  const int st = std::system(cmd.c_str());
  if (st != 0) {
    std::ifstream in(log);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.size() > 2000) text = text.substr(text.size() - 2000);
    throw std::runtime_error(fmt::format("{} failed in {} (status {}); log {}:\n{}", argv[0],
                                         case_dir.string(), WEXITSTATUS(st), log.string(), text));
  }
}

// fluid.openfoam.cells: the cell counts of the one hex block of a template's blockMeshDict,
// "hex (v0 ... v7) (nx ny nz)". (Scanned by hand: std::regex trips GCC 12's warnings.)
void set_block_cells(const fs::path& dict, const std::array<int, 3>& cells) {
  std::ifstream in(dict);
  if (!in) throw std::runtime_error(fmt::format("fluid.openfoam.cells: cannot read {}", dict.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const auto skip = [&](std::size_t at) {
    while (at < text.size() && std::isspace(static_cast<unsigned char>(text[at]))) ++at;
    return at;
  };
  std::size_t blocks = 0, counts_begin = 0, counts_end = 0;
  for (std::size_t at = text.find("hex"); at != std::string::npos; at = text.find("hex", at + 3)) {
    const bool word = (at == 0 || !std::isalnum(static_cast<unsigned char>(text[at - 1]))) &&
                      at + 3 < text.size() && !std::isalnum(static_cast<unsigned char>(text[at + 3]));
    std::size_t p = skip(at + 3);
    if (!word || p >= text.size() || text[p] != '(') continue;
    const std::size_t vertices_end = text.find(')', p);
    if (vertices_end == std::string::npos) break;
    p = skip(vertices_end + 1);
    if (p >= text.size() || text[p] != '(') continue;
    const std::size_t close = text.find(')', p);
    if (close == std::string::npos) break;
    ++blocks;
    counts_begin = p;
    counts_end = close + 1;
  }
  if (blocks != 1) {
    throw std::runtime_error(fmt::format(
        "fluid.openfoam.cells: {} has {} hex blocks; the key rewrites a one-block mesh only (give "
        "the template's blockMeshDict the cell counts instead)",
        dict.string(), blocks));
  }
  text.replace(counts_begin, counts_end - counts_begin,
               fmt::format("({} {} {})", cells[0], cells[1], cells[2]));
  std::ofstream o(dict, std::ios::trunc);
  o << text;
  if (!o) throw std::runtime_error(fmt::format("fluid.openfoam.cells: cannot write {}", dict.string()));
}

// The cores this process may run on (its affinity mask; at least 1).
int available_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::sched_getaffinity(0, sizeof(set), &set) != 0) return 1;
  return std::max(1, CPU_COUNT(&set));
}

// The template's numberOfSubdomains, or 0 when it has no decomposeParDict or the entry cannot be
// read ("numberOfSubdomains N;" outside comments; scanned by hand, as above).
int template_subdomains(const fs::path& dict) {
  std::ifstream in(dict);
  if (!in) return 0;
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t comment = line.find("//");
    if (comment != std::string::npos) line.erase(comment);
    std::istringstream words(line);
    std::string key, value;
    if (!(words >> key) || key != "numberOfSubdomains" || !(words >> value)) continue;
    if (!value.empty() && value.back() == ';') value.pop_back();
    if (value.empty() || value.find_first_not_of("0123456789") != std::string::npos) return 0;
    return std::stoi(value);
  }
  return 0;
}

// fluid.openfoam.processes: decomposePar needs numberOfSubdomains equal to the ranks. A template
// whose decomposeParDict says so is kept as it is; otherwise the prepared case gets one that cuts
// the mesh into N slabs along z (OpenFOAM's simple method), the flow direction of bedsim's cases
// (the inlet at the bottom: fluid.openfoam.inlet_velocity is along +z).
void fit_decomposition(const fs::path& dict, int processes) {
  const int found = template_subdomains(dict);
  if (found == processes) return;
  std::ofstream o(dict, std::ios::trunc);
  o << "/*--------------------------------*- C++ -*----------------------------------*\\\n"
    << fmt::format("  Written by bedsim: fluid.openfoam.processes = {} ", processes)
    << (found > 0 ? fmt::format("(the template's numberOfSubdomains is {})", found)
                  : std::string("(the template has no numberOfSubdomains)"))
    << ".\n  Slabs along z; for another cut give the template a decomposeParDict of "
    << processes << " subdomains.\n"
    << "\\*---------------------------------------------------------------------------*/\n"
       "FoamFile\n{\n    version     2.0;\n    format      ascii;\n    class       "
       "dictionary;\n    location    \"system\";\n    object      decomposeParDict;\n}\n\n"
    << fmt::format("numberOfSubdomains  {};\n\nmethod          simple;\n\ncoeffs\n{{\n    n"
                   "           (1 1 {});\n}}\n",
                   processes, processes);
  if (!o) {
    throw std::runtime_error(
        fmt::format("fluid.openfoam.processes: cannot write {}", dict.string()));
  }
}

}  // namespace

FluidLaunch prepare_fluid(const RunSettings& s, const std::string& case_dir,
                          const std::string& run_dir, const std::string& bin,
                          const std::string& endpoint, const std::string& hash,
                          const std::string& resume_path, const std::string& start_hash) {
  FluidLaunch l;
  // Absolute: the OpenFOAM utilities run in the case folder (cd), and a relative run
  // directory (the default runs/<name>) would not be found from there.
  const fs::path run = fs::absolute(run_dir);
  const std::string resolved = (run / "case.resolved.toml").string();
  if (s.backend == "none") return l;
  if (s.backend == "prescribed" || s.backend == "builtin") {
    l.name = s.backend == "prescribed" ? "bedsim-fluid-prescribed" : "bedsim-fluid";
    l.argv = {bin + "/" + l.name, "serve", "--endpoint", endpoint, "--case", resolved,
              "--case-hash", hash, "--out", run_dir,
              "--heartbeat-interval-ms", std::to_string(s.heartbeat_interval_ms),
              "--heartbeat-timeout-ms", std::to_string(s.heartbeat_timeout_ms),
              "--step-timeout-ms", std::to_string(static_cast<long>(1000.0 * s.step_timeout))};
    if (!resume_path.empty()) {
      l.argv.push_back("--resume");
      l.argv.push_back(resume_path);
    }
    return l;
  }
  if (s.backend == "openfoam") {
    l.name = "bedsimFoam";
    const fs::path foam = run / "fluid" / "openfoam";
    if (resume_path.empty() || !fs::exists(foam / "system" / "controlDict")) {
      const fs::path tmpl = fs::path(case_dir) / s.openfoam_template;
      if (!fs::exists(tmpl / "system" / "controlDict")) {
        throw std::runtime_error(fmt::format(
            "fluid.openfoam.template: {} is not an OpenFOAM case folder (no system/controlDict)",
            tmpl.string()));
      }
      fs::create_directories(foam.parent_path());
      fs::copy(tmpl, foam, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
      std::ofstream props(foam / "constant" / "bedsimProperties");
      props << "/*--------------------------------*- C++ -*----------------------------------*\\\n"
               "  Written by bedsim from the case file; edit the case file, not this.\n"
               "\\*---------------------------------------------------------------------------*/\n"
               "FoamFile\n{\n    version     2.0;\n    format      ascii;\n    class       "
               "dictionary;\n    object      bedsimProperties;\n}\n\n";
      props << fmt::format("inletVelocity       {:.17g};\n", s.inlet_velocity);
      props << fmt::format("inletTemperature    {:.17g};\n", s.inlet_temperature);
      props << fmt::format("initialTemperature  {:.17g};\n", s.initial_temperature);
      props << fmt::format("pressure0           {:.17g};\n", s.pressure0);
      props << "molarMass           0.0289647;  // air\n";
      props << fmt::format("gravity             ({:.17g} {:.17g} {:.17g});\n", s.gravity[0],
                           s.gravity[1], s.gravity[2]);
      props << fmt::format("flowInterval        {};\n", s.flow_interval);
      props << fmt::format("stepTimeout         {:.17g};  // run.step_timeout\n", s.step_timeout);
      if (s.lattice_spacing > 0.0) props << fmt::format("latticeSpacing      {:.17g};\n", s.lattice_spacing);
      props.close();
      if (s.openfoam_cells[0] > 0) set_block_cells(foam / "system" / "blockMeshDict", s.openfoam_cells);
      run_utility({"blockMesh"}, foam, run / "logs" / "blockMesh.log");
      if (s.openfoam_processes > 1) {
        fit_decomposition(foam / "system" / "decomposeParDict", s.openfoam_processes);
        run_utility({"decomposePar", "-force"}, foam, run / "logs" / "decomposePar.log");
      }
    }
    std::vector<std::string> solver = {bin + "/bedsimFoam", "-case", foam.string(), "-endpoint",
                                       endpoint, "-caseHash", hash};
    if (!resume_path.empty()) {
      solver.push_back("-resumeFrom");
      solver.push_back(fs::absolute(resume_path).string());
      if (!start_hash.empty()) {
        solver.push_back("-startHash");
        solver.push_back(start_hash);
      }
    }
    if (s.openfoam_processes > 1) {
      l.argv = {"mpirun", "--allow-run-as-root", "--oversubscribe", "-np",
                std::to_string(s.openfoam_processes)};
      l.argv.insert(l.argv.end(), solver.begin(), solver.end());
      l.argv.push_back("-parallel");
    } else {
      l.argv = solver;
    }
    // OpenFOAM reads its etc/ files before main(). Between coupling steps the ranks sleep
    // (bedsimFoam's rankWake.H); within a step, while the DEM's threads sleep, a rank waiting
    // for another polls, which costs nothing when each rank has a core of its own and is then
    // faster than yielding the core at every poll (the fluidized bed's gas step on 2 ranks and
    // 2 cores: 20.9 against 24.5 ms, docs/performance.md "The fluid on two ranks"). With more
    // ranks than cores a polling rank would hold the core of the rank it waits for: they yield.
    const bool oversubscribed = s.openfoam_processes > available_cores();
    l.env = {"WM_PROJECT_DIR=/usr/share/openfoam",
             std::string("OMPI_MCA_mpi_yield_when_idle=") + (oversubscribed ? "1" : "0")};
    return l;
  }
  throw std::runtime_error("fluid backend '" + s.backend + "' is not available in this build");
}

std::vector<std::string> dem_command(const RunSettings& s, const std::string& bin,
                                     const std::string& run_dir, const std::string& endpoint,
                                     const std::string& hash, const std::string& resume_state,
                                     bool force_limits, const std::string& start_hash,
                                     double start_time) {
  std::vector<std::string> dem = {bin + "/bedsim-dem", "serve",
                                  "--endpoint", endpoint,
                                  "--case", (fs::path(run_dir) / "case.resolved.toml").string(),
                                  "--case-hash", hash,
                                  "--out", run_dir,
                                  "--threads", std::to_string(s.threads),
                                  "--heartbeat-interval-ms", std::to_string(s.heartbeat_interval_ms),
                                  "--heartbeat-timeout-ms", std::to_string(s.heartbeat_timeout_ms),
                                  "--step-timeout-ms", std::to_string(static_cast<long>(1000.0 * s.step_timeout))};
  if (!resume_state.empty()) {
    dem.push_back("--resume");
    dem.push_back(resume_state);
    if (!start_hash.empty()) {
      dem.push_back("--start-hash");
      dem.push_back(start_hash);
      dem.push_back("--start-time");
      dem.push_back(fmt::format("{:.17g}", start_time));
    }
  }
  if (force_limits) dem.push_back("--force-limits");
  return dem;
}

std::string private_socket_dir(const std::string& run_dir) {
  fs::path dir = fs::path(run_dir) / ".ipc";
  if ((dir / "hub.sock").string().size() + 6 > 100) {
    char t[] = "/tmp/bedsim-ipc-XXXXXX";
    const char* d = ::mkdtemp(t);
    if (d == nullptr) throw std::runtime_error("cannot create a private socket directory in /tmp");
    dir = d;
  }
  fs::remove_all(dir / "hub.sock");
  return dir.string();
}

}  // namespace bedsim::orch
