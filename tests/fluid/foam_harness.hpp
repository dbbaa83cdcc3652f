// Test harness for bedsimFoam: a scratch copy of an OpenFOAM case, the OpenFOAM tools that
// prepare it (blockMesh, decomposePar), bedsimFoam as a child process, and a "solver dummy"
// that binds the hub's socket and plays the DEM over the real wire (sender = ROLE_DEM).
// Used by tests/fluid and bench/foam_step. (tests/support/process_runner.hpp runs a program
// to completion; bedsimFoam must run while the test talks to it, hence Child.)
#pragma once

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <spawn.h>
#include <sstream>
#include <stdexcept>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include "bedsim/proto/schema_hash.hpp"
#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/error.hpp"
#include "bedsim/wire/message.hpp"

extern char** environ;

namespace bedsim::test {

namespace fs = std::filesystem;
namespace pb = ::bedsim::wire::pb;
using std::chrono::milliseconds;

/// Where bedsimFoam is built (build/bin).
inline std::string bedsim_foam_program() {
  return std::string(BEDSIM_BIN_DIR) + "/bedsimFoam";
}

/// True when bedsimFoam was built (BEDSIM_OPENFOAM found the headers); tests skip otherwise.
inline bool have_bedsim_foam() {
  return ::access(bedsim_foam_program().c_str(), X_OK) == 0;
}

// In GoogleTest tests (gtest.h included first): skip, with the reason, when there is no solver.
#if defined(GTEST_SKIP)
#define BEDSIM_REQUIRE_FOAM()                                                               \
  do {                                                                                      \
    if (!::bedsim::test::have_bedsim_foam()) {                                              \
      GTEST_SKIP() << "bedsimFoam was not built (" << ::bedsim::test::bedsim_foam_program() \
                   << " missing): run scripts/setup-openfoam-headers and reconfigure";      \
    }                                                                                       \
  } while (0)
#endif

/// A scratch directory, removed at the end unless BEDSIM_KEEP_TEST_DIRS is set.
class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern = (fs::temp_directory_path() / "bedsim-foam-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~ScratchDir() {
    if (std::getenv("BEDSIM_KEEP_TEST_DIRS") == nullptr) {
      std::error_code ignored;
      fs::remove_all(path_, ignored);
    }
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

inline std::string read_file(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

inline void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

/// Replaces every occurrence of `from` in a file; throws if there is none (the case changed
/// under the test).
inline void replace_in_file(const fs::path& path, const std::string& from, const std::string& to) {
  std::string text = read_file(path);
  std::size_t at = text.find(from);
  if (at == std::string::npos) {
    throw std::runtime_error("'" + from + "' not found in " + path.string());
  }
  while (at != std::string::npos) {
    text.replace(at, from.size(), to);
    at = text.find(from, at + to.size());
  }
  write_file(path, text);
}

/// The environment of children: ours, plus what OpenFOAM and Open MPI need here.
inline std::vector<std::string> child_environment() {
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e) env.emplace_back(*e);
  if (std::getenv("WM_PROJECT_DIR") == nullptr)
    env.emplace_back("WM_PROJECT_DIR=/usr/share/openfoam");
  // Containers often forbid the cross-memory attach of Open MPI's shared-memory transport.
  env.emplace_back("OMPI_MCA_btl_vader_single_copy_mechanism=none");
  env.emplace_back("OMPI_MCA_rmaps_base_oversubscribe=1");
  // Ranks waiting for the master yield the core instead of spinning on it: this machine has
  // two cores, shared with the test (the hub) and whatever else runs.
  env.emplace_back("OMPI_MCA_mpi_yield_when_idle=1");
  return env;
}

/// A child process with stdout and stderr in a log file, in its own process group (so that
/// mpirun and its ranks go down together). Killed if still running when destroyed.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const fs::path& log) : log_(log) {
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    std::vector<std::string> env_text = child_environment();
    std::vector<char*> env;
    for (std::string& e : env_text) env.push_back(e.data());
    env.push_back(nullptr);

    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    posix_spawnattr_t attributes;
    posix_spawnattr_init(&attributes);
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP);
    posix_spawnattr_setpgroup(&attributes, 0);
    const int rc = posix_spawnp(&pid_, args[0], &actions, &attributes, args.data(), env.data());
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attributes);
    if (rc != 0) throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
  }
  ~Child() {
    if (!status_) {
      ::kill(-pid_, SIGKILL);
      int ignored = 0;
      ::waitpid(pid_, &ignored, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  /// Waits at most `timeout` for the exit; returns the exit code, or nullopt if still
  /// running (then kills it). A death by signal counts as 128 + signal.
  std::optional<int> wait(milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!status_) {
      int raw = 0;
      const pid_t done = ::waitpid(pid_, &raw, WNOHANG);
      if (done == pid_) {
        status_ = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
        break;
      }
      if (std::chrono::steady_clock::now() > deadline) {
        ::kill(-pid_, SIGKILL);
        ::waitpid(pid_, &raw, 0);
        status_ = 128 + SIGKILL;
        return std::nullopt;
      }
      std::this_thread::sleep_for(milliseconds(20));
    }
    return status_;
  }

  std::string log() const { return read_file(log_); }
  /// Process id (also the process group of everything it started).
  pid_t pid() const { return pid_; }

 private:
  fs::path log_;
  pid_t pid_ = -1;
  std::optional<int> status_;
};

/// Runs an OpenFOAM tool to completion; throws with its log on failure.
inline void run_tool(const std::vector<std::string>& argv, const fs::path& log,
                     milliseconds timeout = milliseconds(120000)) {
  Child child(argv, log);
  const std::optional<int> rc = child.wait(timeout);
  if (!rc || *rc != 0) {
    throw std::runtime_error(argv[0] + " failed (" + (rc ? std::to_string(*rc) : "timeout") +
                             "):\n" + child.log());
  }
}

/// The gas and case settings a test writes into constant/bedsimProperties.
struct CaseSettings {
  double inlet_velocity = 2.0;          // m/s superficial
  double inlet_temperature = 373.15;    // K
  double initial_temperature = 373.15;  // K
  double pressure0 = 101325.0;          // Pa
  double molar_mass = 0.028965;         // kg/mol
  double gravity_z = -9.81;             // m/s^2
  double handshake_timeout = 30.0;      // s
  double step_timeout = 60.0;           // s
};

/// A scratch copy of one of the project's OpenFOAM cases, meshed.
class FoamCase {
 public:
  FoamCase(const fs::path& scratch, const std::string& name, const CaseSettings& settings)
      : dir_(scratch / "case") {
    fs::create_directories(scratch);
    fs::copy(fs::path(BEDSIM_SOURCE_DIR) / "cases" / name / "openfoam", dir_,
             fs::copy_options::recursive);
    write_settings(settings);
  }

  const fs::path& dir() const { return dir_; }

  void write_settings(const CaseSettings& s) const {
    std::ostringstream text;
    text.precision(17);
    text << "FoamFile { version 2.0; format ascii; class dictionary; object bedsimProperties; }\n"
         << "inletVelocity " << s.inlet_velocity << ";\n"
         << "inletTemperature " << s.inlet_temperature << ";\n"
         << "initialTemperature " << s.initial_temperature << ";\n"
         << "pressure0 " << s.pressure0 << ";\n"
         << "molarMass " << s.molar_mass << ";\n"
         << "gravity (0 0 " << s.gravity_z << ");\n"
         << "handshakeTimeout " << s.handshake_timeout << ";\n"
         << "stepTimeout " << s.step_timeout << ";\n";
    write_file(dir_ / "constant" / "bedsimProperties", text.str());
  }

  void block_mesh() const {
    run_tool({"blockMesh", "-case", dir_.string()}, dir_ / "log.blockMesh");
  }
  void decompose() const {
    run_tool({"decomposePar", "-force", "-case", dir_.string()}, dir_ / "log.decomposePar");
  }

 private:
  fs::path dir_;
};

/// The DEM side and the hub in one: binds the hub's ROUTER, answers the fluid's handshake as
/// the orchestrator would (its Hello) and as the DEM would (Ack of the mesh), then exchanges
/// ParticleToFluid / FluidToParticle stamped with sender = ROLE_DEM.
class DemDummy {
 public:
  explicit DemDummy(const fs::path& scratch, const std::string& case_hash = "test-case-hash")
      : hub_(wire::ipc_endpoint(made(scratch) + "/ipc", "hub")), case_hash_(case_hash) {}

  const std::string& endpoint() const { return hub_.endpoint(); }
  static std::string made(const fs::path& dir) {
    fs::create_directories(dir);
    return dir.string();
  }
  const std::string& case_hash() const { return case_hash_; }
  wire::Hub& hub() { return hub_; }

  /// Receives the next message from any peer and parses it.
  pb::Envelope receive(milliseconds timeout = milliseconds(60000)) {
    const wire::Frame frame = hub_.receive(timeout);
    pb::Envelope envelope;
    wire::parse_envelope(frame.bytes, envelope);
    return envelope;
  }

  /// The hub's part of the handshake: the fluid's Hello, then ours (modified by `tweak`).
  pb::Hello accept_hello(const std::function<void(pb::Hello&)>& tweak = {}) {
    const pb::Envelope hello = receive();
    if (!hello.has_hello()) {
      throw std::runtime_error(std::string("expected Hello, got ") + wire::payload_name(hello));
    }
    pb::Envelope ours;
    wire::fill_hello(*ours.mutable_hello(), pb::ROLE_ORCHESTRATOR, "bedsim-test-hub", case_hash_);
    if (tweak) tweak(*ours.mutable_hello());
    hub_.send(pb::ROLE_FLUID, ours);
    return hello.hello();
  }

  /// The whole handshake; returns the fluid's MeshDescription.
  const pb::MeshDescription& handshake() {
    accept_hello();
    const pb::Envelope mesh = receive();
    if (!mesh.has_mesh()) {
      throw std::runtime_error(std::string("expected MeshDescription, got ") +
                               wire::payload_name(mesh));
    }
    mesh_ = mesh.mesh();
    wire::check_array_lengths(mesh, mesh_.cell_count());
    pb::Envelope ack;
    ack.mutable_ack()->set_of_sequence(mesh.sequence());
    ack.mutable_ack()->set_what("mesh accepted by the test's DEM");
    send_as_dem(ack);
    return mesh_;
  }

  const pb::MeshDescription& mesh() const { return mesh_; }
  std::size_t cells() const { return static_cast<std::size_t>(mesh_.cell_count()); }

  /// Sends an envelope as the DEM would (sender = ROLE_DEM, its own sequence).
  void send_as_dem(pb::Envelope& envelope) {
    envelope.set_protocol_version(wire::kProtocolVersion);
    envelope.set_sequence(++dem_sequence_);
    envelope.set_sender(pb::ROLE_DEM);
    envelope.set_receiver(pb::ROLE_FLUID);
    std::string bytes;
    envelope.SerializeToString(&bytes);
    hub_.send_bytes(pb::ROLE_FLUID, bytes);
  }

  /// One coupling step: sends `input` and returns the fluid's answer (checked lengths).
  pb::FluidToParticle step(const pb::ParticleToFluid& input,
                           milliseconds timeout = milliseconds(60000)) {
    pb::Envelope envelope;
    *envelope.mutable_particle_to_fluid() = input;
    send_as_dem(envelope);
    const pb::Envelope answer = receive(timeout);
    if (answer.has_error()) {
      throw std::runtime_error("bedsimFoam reports an error: " + answer.error().message());
    }
    if (!answer.has_fluid_to_particle()) {
      throw std::runtime_error(std::string("expected FluidToParticle, got ") +
                               wire::payload_name(answer));
    }
    wire::check_array_lengths(answer, mesh_.cell_count());
    return answer.fluid_to_particle();
  }

  /// A Control message from the hub; returns the Ack.
  pb::Ack control(pb::Control::Kind kind, const std::string& path = {}) {
    pb::Envelope envelope;
    envelope.mutable_control()->set_kind(kind);
    envelope.mutable_control()->set_path(path);
    hub_.send(pb::ROLE_FLUID, envelope);
    const pb::Envelope answer = receive();
    if (!answer.has_ack()) {
      throw std::runtime_error(std::string("expected Ack, got ") + wire::payload_name(answer) +
                               (answer.has_error() ? ": " + answer.error().message() : ""));
    }
    return answer.ack();
  }

 private:
  wire::Hub hub_;
  std::string case_hash_;
  pb::MeshDescription mesh_;
  std::uint64_t dem_sequence_ = 0;
};

/// Starts bedsimFoam (serial, or under mpirun with `ranks` > 1) on a case.
/// [in] heartbeat_ms: bedsimFoam's heartbeat interval; it counts the hub as gone after five
/// missed (a loaded 2-core machine can starve the hub's I/O thread for a second).
inline std::unique_ptr<Child> start_bedsim_foam(const FoamCase& foam_case, const DemDummy& dem,
                                                int ranks = 1,
                                                const std::vector<std::string>& extra = {},
                                                int heartbeat_ms = 1000) {
  std::vector<std::string> argv;
  if (ranks > 1) {
    argv = {"mpirun", "--allow-run-as-root", "--oversubscribe", "-np", std::to_string(ranks)};
  }
  argv.push_back(bedsim_foam_program());
  argv.insert(argv.end(),
              {"-case", foam_case.dir().string(), "-endpoint", dem.endpoint(), "-caseHash",
               dem.case_hash(), "-heartbeatMs", std::to_string(heartbeat_ms)});
  if (ranks > 1) argv.push_back("-parallel");
  argv.insert(argv.end(), extra.begin(), extra.end());
  return std::make_unique<Child>(argv,
                                 foam_case.dir() / ("log.bedsimFoam." + std::to_string(ranks)));
}

// CPU time (user + system) of a process and all its descendants, s (read from /proc):
// bedsimFoam, or mpirun with its daemon and ranks (which run in process groups of their own).
// Robust against a machine shared with other work, unlike wall time.
inline double tree_cpu_seconds(pid_t root) {
  std::map<long, long> parent;
  std::map<long, double> ticks;
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(entry.path() / "stat");
    std::string text;
    std::getline(in, text);
    const std::size_t close = text.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream fields(text.substr(close + 2));
    std::string state, skip;
    long ppid = 0;
    fields >> state >> ppid;
    for (int i = 0; i < 9; ++i) fields >> skip;  // pgrp .. cmajflt
    double utime = 0.0, stime = 0.0;
    fields >> utime >> stime;
    const long pid = std::stol(name);
    parent[pid] = ppid;
    ticks[pid] = utime + stime;
  }
  double sum = 0.0;
  for (const auto& [pid, t] : ticks) {
    for (long p = pid; p > 1; p = parent.count(p) ? parent[p] : 0) {
      if (p == root) {
        sum += t;
        break;
      }
    }
  }
  return sum / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

/// A ParticleToFluid with every array sized for `cells` and zero exchange.
inline pb::ParticleToFluid uniform_input(std::size_t cells, std::uint64_t step, double time,
                                         double voidage) {
  pb::ParticleToFluid input;
  input.set_step(step);
  input.set_time(time);
  input.mutable_voidage()->Resize(static_cast<int>(cells), voidage);
  input.mutable_drag_coefficient()->Resize(static_cast<int>(cells), 0.0);
  input.mutable_drag_coefficient_velocity()->Resize(static_cast<int>(3 * cells), 0.0);
  input.mutable_explicit_force()->Resize(static_cast<int>(3 * cells), 0.0);
  input.mutable_heat_coefficient()->Resize(static_cast<int>(cells), 0.0);
  input.mutable_heat_coefficient_temperature()->Resize(static_cast<int>(cells), 0.0);
  return input;
}

/// A diagnostics value of a FluidToParticle; throws if missing.
inline double diagnostic(const pb::FluidToParticle& out, const std::string& key) {
  const auto found = out.diagnostics().find(key);
  if (found == out.diagnostics().end()) throw std::runtime_error("no diagnostic " + key);
  return found->second;
}

}  // namespace bedsim::test
