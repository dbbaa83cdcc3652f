#include "coupled_run.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <atomic>
#include <csignal>
#include <chrono>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>

#include "bedsim/proto/schema_hash.hpp"
#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "bedsim/wire/recording.hpp"
#include "case_file.hpp"
#include "fluid_backend.hpp"
#include "process.hpp"
#include "progress.hpp"
#include "series.hpp"

namespace bedsim::orch {

namespace fs = std::filesystem;
namespace pb = ::bedsim::coupling::v1;
using Clock = std::chrono::steady_clock;

namespace {

std::atomic<int> g_interrupt{0};

// How long a peer that left the hub (its socket closed, a send to it failed) is given for its
// exit status, which says how it died, before it is reported as silent: a gas on MPI ranks whose
// master died closes the socket at once, and mpirun takes the other ranks down and reports the
// signal some 1.1 s later.
constexpr double kExitStatusWait = 3.0;  // s

/// True while the process is stopped (SIGSTOP, Ctrl-Z, a debugger): no exit status will come.
bool stopped(const ChildProcess& c) {
  const char st = c.state();
  return st == 'T' || st == 't';
}
// First SIGINT/SIGTERM: finish the step, checkpoint, stop the peers. A second one: default.
void on_signal(int sig) {
  g_interrupt = sig;
  std::signal(sig, SIG_DFL);
}

/// Why a run stops early; the exit status and the message for the user.
struct RunFailure : std::runtime_error {
  RunFailure(int status, const std::string& m) : std::runtime_error(m), exit_status(status) {}
  int exit_status;
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// Runs a command and captures its output (stdout and stderr). Returns the exit status.
int capture(const std::vector<std::string>& argv, std::string& output) {
  std::string cmd;
  for (const std::string& a : argv) cmd += quote(a) + " ";
  cmd += "2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return 127;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) output.append(buf, n);
  const int st = ::pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

/// Writes `text` to `path` atomically: a temporary file beside it, fsync, rename, fsync of the
/// directory. A failure (a full disk, a read-only directory) throws RunFailure(3) and leaves
/// any earlier `path` as it was.
void write_text(const fs::path& path, const std::string& text) {
  const std::string tmp = path.string() + ".tmp";
  const auto fail = [&](const char* what) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw RunFailure(3, fmt::format("cannot {} {}: {}", what, tmp, err));
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail("create");
  for (std::size_t done = 0; done < text.size();) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      ::close(fd);
      fail("write");
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    ::close(fd);
    fail("flush");
  }
  if (::close(fd) != 0) fail("close");
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail("rename");
  const int dir = ::open(path.parent_path().empty() ? "." : path.parent_path().c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw RunFailure(2, fmt::format("cannot read {}", path.string()));
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          out += fmt::format("\\u{:04x}", c);
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

/// A validated case, ready to run.
struct Prepared {
  LoadedCase loaded;
  RunSettings settings;
  std::string text;  // resolved case
  std::string hash;  // physics hash
  std::string dem_report, fluid_report;
  bool forced = false;  // hard limits are warnings (--force)
};

/// The owners' messages name the resolved copy `copy` of the case, with lines of that copy:
/// point them at the user's file instead, at the line of the key they name ("COPY:LINE: key
/// 'K'"), or at the --set that gave it.
std::string at_user_file(std::string msg, const std::string& copy, const LoadedCase& loaded) {
  const std::string tag = ": key '";
  for (std::size_t pos = 0; (pos = msg.find(copy, pos)) != std::string::npos;) {
    std::size_t end = pos + copy.size();
    std::string where = loaded.file;
    if (end < msg.size() && msg[end] == ':') {
      std::size_t digits = end + 1;
      while (digits < msg.size() && std::isdigit(static_cast<unsigned char>(msg[digits]))) ++digits;
      const std::size_t quote = msg.find('\'', digits + tag.size());
      if (digits > end + 1 && msg.compare(digits, tag.size(), tag) == 0 && quote != std::string::npos) {
        where = key_location(loaded, msg.substr(digits + tag.size(), quote - digits - tag.size()));
        end = digits;
      }
    }
    msg.replace(pos, end - pos, where);
    pos += where.size();
  }
  return msg;
}

/// Loads, applies the overrides, validates every section with its owner. Throws
/// config::CaseError or RunFailure(2) with the owner's report.
Prepared prepare(const RunOptions& o) {
  std::vector<std::string> sets = o.sets;
  if (!o.fluid.empty()) sets.push_back("fluid.backend=\"" + o.fluid + "\"");
  if (o.end_time > 0.0) sets.push_back(fmt::format("run.end_time={:.17g}", o.end_time));
  if (o.threads > 0) sets.push_back(fmt::format("run.threads={}", o.threads));
  Prepared p;
  p.forced = o.force;
  p.loaded = load_with_overrides(o.case_file, sets);
  p.settings = read_run_settings(p.loaded);
  p.text = resolved_text(p.loaded);
  p.hash = physics_hash(p.loaded);
  // Each owner checks its sections on a private copy of the resolved case.
  char dir_template[] = "/tmp/bedsim-check-XXXXXX";
  const char* dir = ::mkdtemp(dir_template);
  if (dir == nullptr) throw RunFailure(3, "cannot create a temporary directory in /tmp");
  const fs::path tmp = fs::path(dir) / "case.toml";
  {
    std::ofstream out(tmp);
    out << p.text;
  }
  const std::string bin = executable_dir();
  std::string failures;
  std::vector<std::string> dem_check = {bin + "/bedsim-dem", "check", tmp.string()};
  if (o.force) dem_check.push_back("--force");
  if (capture(dem_check, p.dem_report) != 0) {
    failures += "bedsim-dem refuses the case:\n" + p.dem_report;
  }
  const std::vector<std::string> fluid_check = fluid_check_command(p.settings, bin, tmp.string());
  if (p.settings.backend == "replay") {
    fs::remove_all(dir);
    throw RunFailure(2, fmt::format("{}: fluid.backend = \"replay\" is not a backend of `bedsim "
                                    "run`: to run the DEM against a recording's fluid messages use "
                                    "`bedsim replay FILE --side dem`", o.case_file));
  }
  if (!fluid_check.empty() && ::access(fluid_check[0].c_str(), X_OK) != 0) {
    fs::remove_all(dir);
    throw RunFailure(2, fmt::format(
        "{}: fluid.backend = \"{}\" needs {}, which this build does not have (build it: "
        "scripts/build); or use another backend",
        o.case_file, p.settings.backend, fluid_check[0]));
  }
  if (!fluid_check.empty() && capture(fluid_check, p.fluid_report) != 0) {
    failures += fmt::format("{} refuses the case:\n{}", fluid_check[0], p.fluid_report);
  }
  fs::remove_all(dir);
  if (!failures.empty()) {
    throw RunFailure(2, at_user_file(failures, tmp.string(), p.loaded));
  }
  return p;
}

/// The state of the conductor at a cut, saved in each checkpoint.
struct ConductorState {
  std::uint64_t step = 0;
  double time = 0.0;
  double next_output = 0.0;
  double next_snapshot = 0.0;
  std::uint64_t snapshot_index = 0;
  std::size_t series_rows = 0;
  double wall_seconds = 0.0;  // wall time of the run so far (earlier sittings included)
  std::uint64_t f2p_size = 0;   // f2p.bin beside it: its size and CRC-32, checked on resume
  std::uint32_t f2p_crc = 0;

  std::string to_text() const {
    return fmt::format("step {}\ntime {:.17g}\nnext_output {:.17g}\nnext_snapshot {:.17g}\n"
                       "snapshot_index {}\nseries_rows {}\nwall_seconds {:.6f}\nf2p_size {}\n"
                       "f2p_crc32 {}\nend of conductor state\n",
                       step, time, next_output, next_snapshot, snapshot_index, series_rows,
                       wall_seconds, f2p_size, f2p_crc);
  }
  static ConductorState from_text(const std::string& text, const std::string& where) {
    ConductorState s;
    std::istringstream in(text);
    std::string key;
    std::map<std::string, std::string> kv;
    std::string value;
    while (in >> key >> value) kv[key] = value;
    try {
      s.step = std::stoull(kv.at("step"));
      s.time = std::stod(kv.at("time"));
      s.next_output = std::stod(kv.at("next_output"));
      s.next_snapshot = std::stod(kv.at("next_snapshot"));
      s.snapshot_index = std::stoull(kv.at("snapshot_index"));
      s.series_rows = std::stoull(kv.at("series_rows"));
      s.wall_seconds = std::stod(kv.at("wall_seconds"));
      s.f2p_size = std::stoull(kv.at("f2p_size"));
      s.f2p_crc = static_cast<std::uint32_t>(std::stoul(kv.at("f2p_crc32")));
      if (kv.at("end") != "of") throw std::runtime_error("no end line");
    } catch (const std::exception&) {
      throw RunFailure(2, fmt::format("{}: not a complete conductor state: the checkpoint is torn "
                                      "(a copy cut short, or a damaged disk)",
                                      where));
    }
    return s;
  }
};

/// RUN/start.from of a run started --from another run's checkpoint (bedsim run --from): the
/// name of the copy in RUN/checkpoints, the source's case hash and where it came from.
struct StartFrom {
  std::string checkpoint, hash, source;
  double time = 0.0;  // of the cut: where the run's own span begins
};

StartFrom read_start_from(const fs::path& run_dir) {
  StartFrom s;
  std::ifstream in(run_dir / "start.from");
  std::string key, value;
  while (in >> key && std::getline(in >> std::ws, value)) {
    if (key == "checkpoint") s.checkpoint = value;
    if (key == "hash") s.hash = value;
    if (key == "source") s.source = value;
    if (key == "time") s.time = std::strtod(value.c_str(), nullptr);
  }
  return s;
}

/// The first multiple of `interval` after `t` (by more than the cut's tolerance).
double next_multiple(double t, double interval, double end_time) {
  const double tol = 1e-9 * std::max(1.0, end_time);
  double k = std::ceil((t + tol) / interval);
  while (k * interval <= t + tol) k += 1.0;
  return k * interval;
}

class CoupledRun {
 public:
  CoupledRun(Prepared p, fs::path dir, std::string record, double record_limit_mb, bool resume,
             Transport transport)
      : p_(std::move(p)), dir_(std::move(dir)), record_(std::move(record)),
        record_limit_bytes_(record_limit_mb * 1e6), resume_(resume),
        transport_(std::move(transport)) {}
  CoupledRun(const CoupledRun&) = delete;
  CoupledRun& operator=(const CoupledRun&) = delete;
  /// Closes the hub and removes its socket directory: a run directory holds no socket once
  /// bedsim has left (it copies with any tool; only a killed bedsim leaves one behind).
  ~CoupledRun() {
    hub_.reset();
    std::error_code ec;
    if (!sock_dir_.empty()) fs::remove_all(sock_dir_, ec);
  }
  int run();

 private:
  /// Resume: reads the conductor's state and the held FluidToParticle of the latest checkpoint,
  /// checked whole. Throws RunFailure(2) for a torn one.
  void read_cut();
  /// The run from its start or from the cut read by read_cut().
  int run_from_cut();
  void start_children();
  void handshake();
  void loop();
  void sync_point(const std::string& f2p_bytes, const pb::Envelope& f2p);
  void output(bool snapshot);
  /// The fluid's diagnostics at an output (docs/stability.md, "Watches"): a non-finite value
  /// stops the run; a residual, the continuity error or the Courant number past its limit is
  /// warned, once per quantity.
  void watch_fluid();
  std::set<std::string> fluid_warned_;
  /// Whether a checkpoint can be cut: from the DEM's first ParticleToFluid on (or a resume).
  /// Before (insertion, settling), an interrupt stops the run at once: there is nothing to save.
  bool cut_possible_ = false;
  void checkpoint();
  void stop_children();
  void write_run_json(const std::string& status, const std::string& message);

  /// Waits for the next message from `from`, showing Progress messages of any peer and
  /// turning Errors and dead children into RunFailure.
  const pb::Envelope& await(pb::Role from, pb::Envelope::PayloadCase expected,
                            std::string* bytes = nullptr);
  void check_children();
  /// Receives what reaches the hub within half a second into pending_; true if anything did.
  bool take_late_frames();
  void send(pb::Role to, pb::Envelope& env);
  void forward(pb::Role to, const std::string& bytes, pb::Role from);
  /// Appends a message to the recording; closes it, with a message, once it would pass
  /// --record-limit (the messages up to there make a valid, shorter recording).
  void record(std::uint64_t sequence, pb::Role from, pb::Role to, const std::string& bytes);
  ChildProcess* child_for(pb::Role r);
  /// The peer `who` is gone from the hub (`what`: the wire's message): throws RunFailure naming
  /// its process and how it died (its exit status, if it comes within `wait_s`), or that it is
  /// still there but silent (stopped, or hung).
  [[noreturn]] void peer_lost(pb::Role who, const std::string& what, double wait_s);

  Prepared p_;
  fs::path dir_;
  // A run started --from another run's checkpoint, at that checkpoint (RUN/start.from): the
  // source's case hash, which its peers accept of that checkpoint; empty otherwise.
  std::string start_hash_;
  std::string record_;
  double record_limit_bytes_ = 0.0;  // 0: no limit
  bool resume_;
  Transport transport_;
  std::unique_ptr<wire::Hub> hub_;
  std::unique_ptr<wire::RecordingWriter> recorder_;
  std::optional<ChildProcess> dem_, fluid_;
  std::unique_ptr<SeriesWriter> series_;
  Progress progress_;
  ConductorState state_;
  std::string held_f2p_;  // bytes of the FluidToParticle held at the cut
  pb::Envelope in_, out_;
  std::deque<wire::Frame> pending_;  // frames that came early (e.g. a mesh during the Hellos)
  std::map<std::string, double> last_dem_, last_fluid_;
  Clock::time_point started_ = Clock::now();
  Clock::time_point last_checkpoint_ = Clock::now();
  double wall_before_ = 0.0;
  std::uint64_t steps_this_sitting_ = 0;
  // Acks and Errors sent and received by the hub: they always travel inline (a process's last
  // words: docs/transport.md), so run.json reports them beside the inline count.
  std::uint64_t acks_and_errors_ = 0;
  // This sitting's wall time per side of the lock-step loop, from the hub's clock: from a
  // FluidToParticle forwarded to the DEM until its ParticleToFluid arrived (the DEM's steps,
  // its mapping and messages), from that ParticleToFluid forwarded to the fluid until its
  // FluidToParticle arrived (the gas step and its messages); the settling before the first
  // ParticleToFluid is not counted.
  double dem_seconds_ = 0.0, fluid_seconds_ = 0.0;
  std::uint64_t timed_steps_ = 0;
  bool fluid_process_ = false;
  bool dem_late_taken_ = false, fluid_late_taken_ = false;  // check_children()'s grace, used
  fs::path sock_dir_;
  std::string phase_ = "starting the peers";  // what bedsim is doing, for messages
};

ChildProcess* CoupledRun::child_for(pb::Role r) {
  if (r == pb::ROLE_DEM && dem_) return &*dem_;
  if (r == pb::ROLE_FLUID && fluid_) return &*fluid_;
  return nullptr;
}

bool CoupledRun::take_late_frames() {
  bool got = false;
  const auto deadline = Clock::now() + std::chrono::milliseconds(500);
  while (Clock::now() < deadline) {
    try {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      pending_.push_back(hub_->receive(std::max(std::chrono::milliseconds(1), left)));
      got = true;
    } catch (const wire::WireError& e) {
      if (e.kind() == wire::ErrorKind::Timeout) break;
      if (e.kind() != wire::ErrorKind::PeerGone) throw;
    }
  }
  return got;
}

void CoupledRun::check_children() {
  for (std::optional<ChildProcess>* c : {&dem_, &fluid_}) {
    if (!*c) continue;
    if (const auto st = (*c)->poll()) {
      // A peer that answers and exits at once (its Ack of STOP) can be reaped before the hub's
      // I/O thread has queued that answer (the peer's linger put it into the socket, no more):
      // once per peer, what arrives in the next half second goes first, and await() takes it.
      bool& grace = c == &dem_ ? dem_late_taken_ : fluid_late_taken_;
      if (!grace) {
        grace = true;
        if (take_late_frames()) return;
      }
      throw RunFailure(3, fmt::format("{} (pid {}) {} while bedsim was {}; its last log lines "
                                      "({}):\n{}",
                                      (*c)->name(), (*c)->pid(), st->describe(), phase_,
                                      (*c)->log_path(), (*c)->log_tail(12)));
    }
  }
}

void CoupledRun::peer_lost(pb::Role who, const std::string& what, double wait_s) {
  ChildProcess* c = child_for(who);
  if (c == nullptr) throw RunFailure(3, "a peer disconnected: " + what);
  // Its exit status says how it died: give it `wait_s` to arrive (none comes from a stopped one).
  for (int i = 0; i < static_cast<int>(wait_s / 0.05) && !c->poll() && !stopped(*c); ++i) {
    ::usleep(50000);
  }
  check_children();
  throw RunFailure(
      3, fmt::format("{} (pid {}) stopped answering while bedsim was {}: {}; the process is "
                     "still there ({}) and bedsim ends it; its last log lines ({}):\n{}",
                     c->name(), c->pid(), phase_, what,
                     stopped(*c) ? "stopped: by SIGSTOP, Ctrl-Z or a debugger"
                                 : "not stopped: hung, or starved of CPU past run.heartbeat_timeout",
                     c->log_path(), c->log_tail(12)));
}

void CoupledRun::send(pb::Role to, pb::Envelope& env) {
  if (env.has_ack() || env.has_error()) ++acks_and_errors_;
  try {
    hub_->send(to, env);
  } catch (const wire::WireError& e) {
    if (e.kind() != wire::ErrorKind::PeerGone) throw;
    peer_lost(to, e.what(), kExitStatusWait);
  }
  if (recorder_) record(env.sequence(), pb::ROLE_ORCHESTRATOR, to, env.SerializeAsString());
}

void CoupledRun::forward(pb::Role to, const std::string& bytes, pb::Role /*from*/) {
  // Recorded when received (every frame the hub receives is recorded once, with the
  // receiver its sender addressed); a forward adds nothing new.
  try {
    hub_->send_bytes(to, bytes);
  } catch (const wire::WireError& e) {
    if (e.kind() != wire::ErrorKind::PeerGone) throw;
    peer_lost(to, e.what(), kExitStatusWait);
  }
}

void CoupledRun::record(std::uint64_t sequence, pb::Role from, pb::Role to, const std::string& bytes) {
  if (record_limit_bytes_ > 0.0 &&
      static_cast<double>(recorder_->bytes_written() + bytes.size() + 64) > record_limit_bytes_) {
    const std::uint64_t n = recorder_->records_written(), size = recorder_->bytes_written();
    recorder_.reset();  // flushes and closes
    const std::string msg = fmt::format(
        "the recording {} reached --record-limit {:.6g} MB at coupling step {} ({} records, {} "
        "bytes): recording stopped, the run goes on; `bedsim replay` replays what it holds",
        record_, record_limit_bytes_ / 1e6, state_.step, n, size);
    progress_.note("bedsim", msg);
    return;
  }
  recorder_->write(sequence, from, to, bytes);
}

const pb::Envelope& CoupledRun::await(pb::Role from, pb::Envelope::PayloadCase expected,
                                      std::string* bytes) {
  // run.step_timeout bounds a silence, not the work: a peer's Progress (a long settling, say)
  // starts the wait afresh.
  auto deadline = Clock::now() + std::chrono::duration<double>(p_.settings.step_timeout);
  while (true) {
    // Messages first, then the children's status: a peer may answer and exit at once (STOP),
    // and its answer must not be lost to the news of its exit.
    wire::Frame frame;
    try {
      if (!pending_.empty()) {
        frame = std::move(pending_.front());
        pending_.pop_front();
      } else {
        frame = hub_->receive(std::chrono::milliseconds(200));
      }
    } catch (const wire::WireError& e) {
      if (e.kind() == wire::ErrorKind::Timeout) {
        check_children();
        if (g_interrupt != 0 && !cut_possible_) {
          throw RunFailure(130, fmt::format("interrupted by signal {} while {}, before the first "
                                            "coupling step: there is nothing to checkpoint yet "
                                            "(run the case again to start over)",
                                            g_interrupt.load(), phase_));
        }
        if (Clock::now() > deadline) {
          throw RunFailure(3, fmt::format("no message from {} for {} s (run.step_timeout): it is "
                                          "stuck or stopped; see {}",
                                          wire::role_name(from), p_.settings.step_timeout,
                                          child_for(from) ? child_for(from)->log_path() : "its log"));
        }
        continue;
      }
      if (e.kind() == wire::ErrorKind::PeerGone) {
        // Another peer left (one already stopped, or one whose death the exit status will
        // report at the next quiet moment): keep waiting for this one.
        if (hub_->connected(from)) continue;
        // Prefer the exit status (it says how the process died) when it comes in time.
        const ChildProcess* gone = child_for(from);
        for (int i = 0; i < static_cast<int>(kExitStatusWait / 0.05) && pending_.empty() &&
                        !(gone && stopped(*gone));
             ++i) {
          check_children();
          ::usleep(50000);
        }
        if (!pending_.empty()) continue;
        peer_lost(from, e.what(), 0.0);
      }
      throw;
    }
    wire::parse_envelope(frame.bytes, in_);
    if (in_.has_ack() || in_.has_error()) ++acks_and_errors_;
    if (recorder_) record(in_.sequence(), frame.from, in_.receiver(), frame.bytes);
    if (in_.payload_case() == pb::Envelope::kProgress) {
      progress_.note(wire::role_name(frame.from), in_.progress().message());
      if (frame.from == from) deadline = Clock::now() + std::chrono::duration<double>(p_.settings.step_timeout);
      continue;
    }
    if (in_.payload_case() == pb::Envelope::kError) {
      throw RunFailure(3, fmt::format("{} reported an error (code {}): {}",
                                      child_for(frame.from) ? child_for(frame.from)->name()
                                                            : wire::role_name(frame.from),
                                      pb::Error::Code_Name(in_.error().code()),
                                      in_.error().message()));
    }
    if (frame.from != from || in_.payload_case() != expected) {
      throw RunFailure(3, fmt::format("protocol: expected {} from {}, got {} from {}",
                                      static_cast<int>(expected), wire::role_name(from),
                                      wire::payload_name(in_), wire::role_name(frame.from)));
    }
    if (bytes != nullptr) *bytes = std::move(frame.bytes);
    return in_;
  }
}

void CoupledRun::start_children() {
  const std::string bin = executable_dir();
  fs::create_directories(dir_ / "logs");
  std::string endpoint = transport_.bind;
  if (endpoint.empty()) {
    try {
      sock_dir_ = private_socket_dir(dir_.string());
    } catch (const std::runtime_error& e) {
      throw RunFailure(3, e.what());
    }
    endpoint = wire::ipc_endpoint(sock_dir_.string(), "hub");
  }
  wire::ChannelOptions ch;
  ch.heartbeat_interval_ms = p_.settings.heartbeat_interval_ms;
  ch.heartbeat_timeout_ms = p_.settings.heartbeat_timeout_ms;
  std::vector<std::string> dem_env, fluid_env;
  if (!transport_.keys.empty()) {
    // The hub's key pair and the two peers' public keys; each child its own key file.
    const fs::path k(transport_.keys);
    try {
      const wire::CurveKeyPair hub = wire::read_curve_key_file((k / "hub.key").string(), true);
      ch.curve.public_key = hub.public_key;
      ch.curve.secret_key = hub.secret_key;
      for (const char* peer : {"dem", "fluid"}) {
        ch.curve.authorized.push_back(
            wire::read_curve_key_file((k / (std::string(peer) + ".pub")).string(), false).public_key);
      }
    } catch (const wire::WireError& e) {
      throw RunFailure(2, e.what());
    }
    const std::string server = "BEDSIM_CURVE_SERVER=" + (k / "hub.pub").string();
    dem_env = {server, "BEDSIM_CURVE_KEY=" + (k / "dem.key").string()};
    fluid_env = {server, "BEDSIM_CURVE_KEY=" + (k / "fluid.key").string()};
  }
  // The children run on this host: their messages go through shared memory (docs/transport.md)
  // unless the user's BEDSIM_SHARED_MEMORY=0, which they inherit, says otherwise (another
  // value was refused by transport_problem before anything was written).
  if (std::getenv("BEDSIM_SHARED_MEMORY") == nullptr) {  // a value 1 or 0 is inherited
    dem_env.push_back("BEDSIM_SHARED_MEMORY=1");
    fluid_env.push_back("BEDSIM_SHARED_MEMORY=1");
  }
  // The DEM's OpenMP threads sleep while they wait (for the gas, or for each other) instead
  // of spinning: a spinning thread takes the core that the gas solver, the hub or any other
  // work on the machine needs. Measured in docs/performance.md ("OpenMP threads that wait"):
  // the fixed bed's frozen phase 2.3x faster beside other work, within 8 % when alone. A
  // user's own OMP_WAIT_POLICY or GOMP_SPINCOUNT is inherited instead.
  if (std::getenv("OMP_WAIT_POLICY") == nullptr && std::getenv("GOMP_SPINCOUNT") == nullptr) {
    dem_env.push_back("OMP_WAIT_POLICY=passive");
    fluid_env.push_back("OMP_WAIT_POLICY=passive");
  }
  hub_ = std::make_unique<wire::Hub>(endpoint, ch);
  // The children connect where the hub listens: a wildcard bind is reached through loopback.
  endpoint = hub_->endpoint();
  for (const char* any : {"tcp://0.0.0.0:", "tcp://*:"}) {
    if (endpoint.rfind(any, 0) == 0) endpoint = "tcp://127.0.0.1:" + endpoint.substr(std::strlen(any));
  }
  if (!record_.empty()) {
    wire::rec::RecordingHeader h;
    h.set_case_hash(p_.hash);
    h.set_case_text(p_.text);
    h.set_software_version(wire::kSoftwareVersion);
    h.set_case_directory(fs::absolute(p_.loaded.directory).string());
    recorder_ = std::make_unique<wire::RecordingWriter>(record_, h);
  }
  const fs::path ckpt = resume_ ? fs::path(read_text(dir_ / "checkpoints" / "latest")) : fs::path();
  const std::vector<std::string> dem =
      dem_command(p_.settings, bin, dir_.string(), endpoint, p_.hash,
                  resume_ ? (dir_ / "checkpoints" / ckpt / "dem.state").string() : "", p_.forced,
                  start_hash_, state_.time);
  dem_.emplace("bedsim-dem", dem, (dir_ / "logs" / "dem.log").string(), dem_env);
  FluidLaunch launch = prepare_fluid(p_.settings, p_.loaded.directory, dir_, bin, endpoint, p_.hash,
                                     resume_ ? (dir_ / "checkpoints" / ckpt / "fluid").string() : "",
                                     start_hash_);
  launch.env.insert(launch.env.end(), fluid_env.begin(), fluid_env.end());
  if (!launch.argv.empty()) {
    fluid_.emplace(launch.name, launch.argv, (dir_ / "logs" / "fluid.log").string(), launch.env,
                   launch.workdir);
    fluid_process_ = true;
  }
}

void CoupledRun::handshake() {
  phase_ = "waiting for the peers' Hello";
  std::vector<pb::Role> peers = {pb::ROLE_DEM};
  if (fluid_process_) peers.push_back(pb::ROLE_FLUID);
  std::map<pb::Role, bool> said_hello;
  while (said_hello.size() < peers.size()) {
    check_children();
    wire::Frame frame;
    try {
      frame = hub_->receive(std::chrono::milliseconds(200));
    } catch (const wire::WireError& e) {
      if (e.kind() == wire::ErrorKind::Timeout) {
        if (Clock::now() - started_ > std::chrono::seconds(120)) {
          throw RunFailure(3, "the peers did not say Hello within 120 s; see the logs in " +
                                  (dir_ / "logs").string());
        }
        continue;
      }
      throw;
    }
    pb::Envelope env;
    wire::parse_envelope(frame.bytes, env);
    if (env.payload_case() != pb::Envelope::kHello) {
      if (said_hello.count(frame.from) != 0) {
        // A greeted peer goes on (the fluid sends its mesh): keep it for later.
        pending_.push_back(std::move(frame));
        continue;
      }
      throw RunFailure(3, fmt::format("{} sent {} before its Hello", wire::role_name(frame.from),
                                      wire::payload_name(env)));
    }
    if (recorder_) record(env.sequence(), frame.from, env.receiver(), frame.bytes);
    try {
      wire::check_hello(env.hello(), p_.hash, frame.from);
    } catch (const wire::WireError& e) {
      pb::Envelope err;
      err.mutable_error()->set_code(wire::error_code(e.kind()));
      err.mutable_error()->set_message(e.what());
      send(frame.from, err);
      throw RunFailure(3, fmt::format("{} refused at the handshake: {}", env.hello().program(), e.what()));
    }
    said_hello[frame.from] = true;
    pb::Envelope hello;
    wire::fill_hello(*hello.mutable_hello(), pb::ROLE_ORCHESTRATOR, "bedsim", p_.hash);
    send(frame.from, hello);
  }
  // The mesh: from the fluid, or an empty one for a DEM-only run.
  if (fluid_process_) {
    std::string bytes;
    await(pb::ROLE_FLUID, pb::Envelope::kMesh, &bytes);
    forward(pb::ROLE_DEM, bytes, pb::ROLE_FLUID);
  } else {
    // A DEM-only run: a mesh of no cells (bounds and lattice present but empty).
    pb::Envelope mesh;
    pb::MeshDescription& m = *mesh.mutable_mesh();
    m.set_cell_count(0);
    for (int d = 0; d < 3; ++d) {
      m.add_bounds_min(0.0);
      m.add_bounds_max(0.0);
      m.mutable_lattice()->add_origin(0.0);
      m.mutable_lattice()->add_spacing(1.0);
      m.mutable_lattice()->add_dimensions(0);
    }
    send(pb::ROLE_DEM, mesh);
  }
  std::string ack;
  phase_ = "waiting for the DEM to accept the mesh";
  await(pb::ROLE_DEM, pb::Envelope::kAck, &ack);
  progress_.note("dem", in_.ack().what());
  if (fluid_process_) forward(pb::ROLE_FLUID, ack, pb::ROLE_DEM);
}

void CoupledRun::watch_fluid() {
  const std::string who = fluid_ ? (*fluid_).name() : std::string("the fluid");
  for (const auto& [key, value] : last_fluid_) {
    if (!std::isfinite(value)) {
      throw RunFailure(3, fmt::format("{} reported {} = {} at coupling step {} (t = {:.6g} s): the "
                                      "gas solve has diverged (the checkpoints written before "
                                      "are kept)",
                                      who, key, value, state_.step, state_.time));
    }
  }
  struct Watch {
    const char* key;
    double limit;
    const char* meaning;
  };
  // Initial residuals of the step (bedsimFoam's stepDiagnostics.H): a converging transient
  // starts each step from 1e-3 or less (the demo: U 6e-3, h 4e-3, p 9e-4, p_final 7e-4).
  static const Watch watches[] = {
      {"courant_max", 1.0, "the gas Courant number passed 1, where bedsimFoam's PISO loop loses "
                           "accuracy and then stability: reduce coupling.dt_cfd (or "
                           "dem.frozen_bed.dt_cfd)"},
      {"residual_p_final", 0.1, "the last pressure corrector starts from a residual above 0.1: the "
                                "gas is not converging within its step"},
      {"residual_U", 0.5, "the momentum equation starts its step from a residual above 0.5: the "
                          "gas velocity changes by its own size in one step"},
      {"residual_h", 0.5, "the energy equation starts its step from a residual above 0.5"},
      {"continuity_error", 1e-3, "the gas loses or gains more than 0.1 % of its mass per step"},
  };
  for (const Watch& w : watches) {
    const auto it = last_fluid_.find(w.key);
    if (it == last_fluid_.end() || !(it->second > w.limit) || fluid_warned_.count(w.key)) continue;
    fluid_warned_.insert(w.key);
    progress_.note("bedsim", fmt::format("WARNING: {} reports {} = {:.3g} (limit {}) at coupling "
                                         "step {} (t = {:.6g} s): {}",
                                         who, w.key, it->second, w.limit, state_.step, state_.time,
                                         w.meaning));
  }
}

void CoupledRun::output(bool snapshot) {
  phase_ = fmt::format("writing the outputs of step {}", state_.step);
  for (pb::Role r : {pb::ROLE_DEM, pb::ROLE_FLUID}) {
    if (r == pb::ROLE_FLUID && !fluid_process_) continue;
    pb::Envelope env;
    pb::Control& c = *env.mutable_control();
    c.set_kind(pb::Control::KIND_OUTPUT);
    c.set_step(state_.step);
    c.set_time(state_.time);
    if (snapshot) {
      c.set_path(r == pb::ROLE_DEM
                     ? (dir_ / "particles" / fmt::format("particles_{:06d}.vtp", state_.snapshot_index)).string()
                     : (dir_ / "fluid").string());
    }
    send(r, env);
    const pb::Envelope& ack = await(r, pb::Envelope::kAck);
    std::map<std::string, double>& target = r == pb::ROLE_DEM ? last_dem_ : last_fluid_;
    target.clear();
    for (const auto& [k, v] : ack.ack().diagnostics()) target[k] = v;
  }
  watch_fluid();
  series_->add(state_.time, state_.step, last_dem_, last_fluid_);
  state_.series_rows = series_->rows();
  if (snapshot) ++state_.snapshot_index;
}

void CoupledRun::checkpoint() {
  phase_ = fmt::format("writing the checkpoint of step {}", state_.step);
  const fs::path name = fmt::format("step-{:010d}", state_.step);
  const fs::path dir = dir_ / "checkpoints" / name;
  // The checkpoint counts only once `latest` names it: a crash before leaves the previous one.
  const std::string previous = fs::exists(dir_ / "checkpoints" / "latest")
                                   ? read_text(dir_ / "checkpoints" / "latest")
                                   : std::string();
  try {
    fs::create_directories(dir / "fluid");
    for (pb::Role r : {pb::ROLE_DEM, pb::ROLE_FLUID}) {
      if (r == pb::ROLE_FLUID && !fluid_process_) continue;
      pb::Envelope env;
      pb::Control& c = *env.mutable_control();
      c.set_kind(pb::Control::KIND_CHECKPOINT);
      c.set_step(state_.step);
      c.set_time(state_.time);
      c.set_path((r == pb::ROLE_DEM ? dir : dir / "fluid").string());
      send(r, env);
      await(r, pb::Envelope::kAck);
    }
    state_.wall_seconds =
        wall_before_ + std::chrono::duration<double>(Clock::now() - started_).count();
    write_text(dir / "f2p.bin", held_f2p_);
    state_.f2p_size = held_f2p_.size();
    state_.f2p_crc = wire::crc32(held_f2p_);
    write_text(dir / "conductor.state", state_.to_text());
  } catch (...) {
    // Not written whole, so never named: what it holds goes (on a full disk, the space).
    std::error_code ec;
    if (name.string() != previous) fs::remove_all(dir, ec);
    throw;
  }
  write_text(dir_ / "checkpoints" / "latest", name.string());
  // Keep the latest two.
  for (const auto& entry : fs::directory_iterator(dir_ / "checkpoints")) {
    const std::string n = entry.path().filename().string();
    if (entry.is_directory() && n != name.string() && n != previous) fs::remove_all(entry.path());
  }
  last_checkpoint_ = Clock::now();
}

void CoupledRun::sync_point(const std::string& f2p_bytes, const pb::Envelope& f2p) {
  (void)f2p;
  held_f2p_ = f2p_bytes;
  const double tol = 1e-9 * std::max(1.0, p_.settings.end_time);
  const bool at_end = state_.time >= p_.settings.end_time - tol;
  const bool snap_due = p_.settings.snapshot_interval > 0.0 && state_.time >= state_.next_snapshot - tol;
  if (state_.time >= state_.next_output - tol || at_end || snap_due) {
    output(snap_due || (at_end && p_.settings.snapshot_interval > 0.0));
    while (state_.next_output <= state_.time + tol) state_.next_output += p_.settings.output_interval;
    if (snap_due) {
      while (state_.next_snapshot <= state_.time + tol) state_.next_snapshot += p_.settings.snapshot_interval;
    }
  }
  const double since = std::chrono::duration<double>(Clock::now() - last_checkpoint_).count();
  const bool interrupted = g_interrupt != 0;
  if (at_end || interrupted || since >= p_.settings.checkpoint_interval) checkpoint();
  progress_.update(state_.time, p_.settings.end_time, state_.step, last_dem_);
  if (interrupted) {
    stop_children();
    throw RunFailure(130, fmt::format("interrupted by signal {} at t = {:.6g} s; a checkpoint "
                                      "was written", g_interrupt.load(), state_.time));
  }
}

void CoupledRun::loop() {
  std::string bytes;
  if (resume_) {
    // Both peers wait at the cut: the DEM for the held FluidToParticle(k).
    forward(pb::ROLE_DEM, held_f2p_, pb::ROLE_FLUID);
  }
  // A wait that began with a FluidToParticle forwarded to a DEM ready for it: not the first
  // after a resume, whose DEM is still loading its checkpoint (1.5 s for the fluidized bed's
  // 18,000 pellets: 7 ms on each step of a 200-step segment).
  bool dem_timed = false;
  cut_possible_ = resume_;
  while (true) {
    phase_ = fmt::format("waiting for the DEM's step {} (t = {:.6g} s)", state_.step + (resume_ || state_.step ? 1 : 0), state_.time);
    const auto dem_start = Clock::now();
    await(pb::ROLE_DEM, pb::Envelope::kParticleToFluid, &bytes);
    cut_possible_ = true;
    if (dem_timed) {
      dem_seconds_ += std::chrono::duration<double>(Clock::now() - dem_start).count();
      ++timed_steps_;
    }
    const std::uint64_t k = in_.particle_to_fluid().step();
    const double t = in_.particle_to_fluid().time();
    pb::Envelope f2p;
    std::string f2p_bytes;
    if (fluid_process_) {
      const auto fluid_start = Clock::now();
      forward(pb::ROLE_FLUID, bytes, pb::ROLE_DEM);
      phase_ = fmt::format("waiting for the fluid's step {}", k);
      await(pb::ROLE_FLUID, pb::Envelope::kFluidToParticle, &f2p_bytes);
      if (dem_timed) fluid_seconds_ += std::chrono::duration<double>(Clock::now() - fluid_start).count();
      f2p = in_;
    } else {
      pb::Envelope& e = out_;
      e.Clear();
      e.mutable_fluid_to_particle()->set_step(k);
      e.mutable_fluid_to_particle()->set_time(t);
      e.set_protocol_version(wire::kProtocolVersion);
      e.set_sender(pb::ROLE_FLUID);
      e.set_receiver(pb::ROLE_DEM);
      e.set_sequence(k + 1);
      f2p_bytes = e.SerializeAsString();
      f2p = e;
      if (recorder_) record(e.sequence(), pb::ROLE_ORCHESTRATOR, pb::ROLE_DEM, f2p_bytes);
    }
    state_.step = k;
    state_.time = t;
    ++steps_this_sitting_;
    sync_point(f2p_bytes, f2p);
    if (state_.time >= p_.settings.end_time - 1e-9 * std::max(1.0, p_.settings.end_time)) return;
    forward(pb::ROLE_DEM, f2p_bytes, pb::ROLE_FLUID);
    dem_timed = true;
  }
}

void CoupledRun::stop_children() {
  // One peer at a time: STOP, its Ack, then its exit (a clean exit of a stopped peer is not a
  // failure, so it leaves the watch list before the next one is stopped).
  for (pb::Role r : {pb::ROLE_DEM, pb::ROLE_FLUID}) {
    std::optional<ChildProcess>& child = r == pb::ROLE_DEM ? dem_ : fluid_;
    if (!child) continue;
    phase_ = std::string("stopping ") + child->name();
    pb::Envelope env;
    env.mutable_control()->set_kind(pb::Control::KIND_STOP);
    send(r, env);
    await(r, pb::Envelope::kAck);
    const ExitStatus st = child->stop(30.0);
    const std::string name = child->name(), log = child->log_path();
    child.reset();
    if (st.signal != 0 || st.code != 0) {
      throw RunFailure(3, fmt::format("{} {} after STOP; see {}", name, st.describe(), log));
    }
  }
}

void CoupledRun::write_run_json(const std::string& status, const std::string& message) {
  const double wall = wall_before_ + std::chrono::duration<double>(Clock::now() - started_).count();
  const double sitting = std::chrono::duration<double>(Clock::now() - started_).count();
  std::string j = "{\n";
  j += fmt::format("  \"status\": {},\n  \"message\": {},\n", json_string(status), json_string(message));
  j += fmt::format("  \"software\": {},\n  \"protocol_version\": {},\n  \"schema_hash\": {},\n",
                   json_string(wire::kSoftwareVersion), wire::kProtocolVersion,
                   json_string(wire::kSchemaHash));
  j += fmt::format("  \"case\": {},\n  \"case_file\": {},\n  \"case_hash\": {},\n",
                   json_string(p_.settings.name), json_string(p_.loaded.file), json_string(p_.hash));
  j += fmt::format("  \"fluid_backend\": {},\n  \"threads\": {},\n", json_string(p_.settings.backend),
                   p_.settings.threads);
  j += fmt::format("  \"simulated_time\": {:.10g},\n  \"end_time\": {:.10g},\n  \"coupling_steps\": {},\n",
                   state_.time, p_.settings.end_time, state_.step);
  const double per_step = timed_steps_ ? 1e3 / static_cast<double>(timed_steps_) : 0.0;
  const double timed = dem_seconds_ + fluid_seconds_;
  j += fmt::format("  \"timings\": {{\"wall_seconds\": {:.3f}, \"this_sitting_seconds\": {:.3f}, "
                   "\"coupling_steps_this_sitting\": {}, \"coupling_steps_per_second\": {:.4g}, "
                   "\"timed_coupling_steps\": {}, \"dem_ms_per_step\": {:.4g}, "
                   "\"fluid_ms_per_step\": {:.4g}, \"fluid_share\": {:.4g}}},\n",
                   wall, sitting, steps_this_sitting_,
                   sitting > 0 ? static_cast<double>(steps_this_sitting_) / sitting : 0.0,
                   timed_steps_, dem_seconds_ * per_step, fluid_seconds_ * per_step,
                   timed > 0.0 ? fluid_seconds_ / timed : 0.0);
  if (last_dem_.count("frozen")) {
    // The frozen-bed reduction (docs/heat.md): whether the bed is frozen at the last output,
    // the simulated time it spent frozen, its thaws and the gas's lift on it then.
    j += fmt::format("  \"frozen_bed\": {{\"frozen\": {}, \"frozen_seconds\": {:.10g}, \"thaws\": {}, "
                     "\"lift_ratio\": {:.6g}}},\n",
                     last_dem_.at("frozen") > 0.5 ? "true" : "false", last_dem_["frozen_seconds"],
                     static_cast<long long>(last_dem_["thaws"]), last_dem_["lift_ratio"]);
  }
  if (hub_) {
    // How the messages travelled this sitting (docs/transport.md, "Shared memory").
    const wire::TransferCounts c = hub_->counts();
    j += fmt::format("  \"wire\": {{\"messages_shared_memory\": {}, \"messages_inline\": {}, "
                     "\"acks_and_errors\": {}}},\n",
                     c.sent_shared + c.received_shared, c.sent_inline + c.received_inline,
                     acks_and_errors_);
  }
  j += fmt::format("  \"models_dem\": {},\n  \"models_fluid\": {},\n", json_string(p_.dem_report),
                   json_string(p_.fluid_report));
  j += fmt::format("  \"resolved_case\": {}\n}}\n", json_string(p_.text));
  write_text(dir_ / "run.json", j);
}

int CoupledRun::run() {
  if (resume_) {
    try {
      read_cut();
    } catch (const RunFailure& e) {
      std::cerr << "bedsim resume: " << e.what() << "\n";
      return e.exit_status;
    }
    if (state_.time >= p_.settings.end_time - 1e-9 * std::max(1.0, p_.settings.end_time)) {
      std::cerr << fmt::format("bedsim resume: {} already reached its end time {} s; pass "
                               "--end-time with a later time to continue it\n",
                               dir_.string(), p_.settings.end_time);
      return 2;
    }
  }
  return run_from_cut();
}

void CoupledRun::read_cut() {
  const fs::path checkpoints = dir_ / "checkpoints";
  const std::string latest = read_text(checkpoints / "latest");
  const fs::path cut = checkpoints / latest;
  // Of a torn checkpoint the one before it may be whole: say how to take it.
  std::string before;
  for (const auto& entry : fs::directory_iterator(checkpoints)) {
    const std::string n = entry.path().filename().string();
    if (entry.is_directory() && n != latest && n > before) before = n;
  }
  const std::string hint =
      before.empty() ? std::string()
                     : fmt::format("; to continue from the checkpoint before it, write {} into {}",
                                   before, (checkpoints / "latest").string());
  try {
    state_ = ConductorState::from_text(read_text(cut / "conductor.state"),
                                       (cut / "conductor.state").string());
  } catch (const RunFailure& e) {
    throw RunFailure(e.exit_status, e.what() + hint);
  }
  held_f2p_ = read_text(cut / "f2p.bin");
  if (held_f2p_.size() != state_.f2p_size || wire::crc32(held_f2p_) != state_.f2p_crc) {
    throw RunFailure(2, fmt::format("{}: holds {} bytes with CRC-32 {}, its conductor.state "
                                    "expects {} bytes with CRC-32 {}: the checkpoint is torn (a "
                                    "copy cut short, or a damaged disk){}",
                                    (cut / "f2p.bin").string(), held_f2p_.size(),
                                    wire::crc32(held_f2p_), state_.f2p_size, state_.f2p_crc, hint));
  }
  wall_before_ = state_.wall_seconds;
  const StartFrom start = read_start_from(dir_);
  progress_.set_origin(start.time);
  if (!start.checkpoint.empty() && start.checkpoint == latest) {
    // The first sitting of a run --from another run's checkpoint: that run's rows, snapshots
    // and wall time are not this run's; its outputs fall on this run's own intervals.
    start_hash_ = start.hash;
    state_.series_rows = 0;
    state_.snapshot_index = 0;
    state_.wall_seconds = wall_before_ = 0.0;
    state_.next_output = next_multiple(state_.time, p_.settings.output_interval, p_.settings.end_time);
    state_.next_snapshot = p_.settings.snapshot_interval > 0.0
                               ? next_multiple(state_.time, p_.settings.snapshot_interval, p_.settings.end_time)
                               : 0.0;
  }
}

int CoupledRun::run_from_cut() {
  series_ = std::make_unique<SeriesWriter>((dir_ / "series.csv").string(), state_.series_rows,
                                           resume_ && start_hash_.empty());
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  write_run_json("running", "");
  try {
    start_children();
    handshake();
    loop();
    stop_children();
    progress_.finish(state_.time, p_.settings.end_time);
    write_run_json("done", "");
    std::cerr << fmt::format("bedsim: done: t = {:.6g} s, {} coupling steps, {:.1f} s wall; "
                             "results in {}\n",
                             state_.time, state_.step,
                             std::chrono::duration<double>(Clock::now() - started_).count(),
                             dir_.string());
    return 0;
  } catch (const RunFailure& e) {
    progress_.finish(state_.time, p_.settings.end_time);
    std::cerr << "bedsim: " << e.what() << "\n";
    for (const std::string& r : hub_ ? hub_->refused() : std::vector<std::string>{}) {
      std::cerr << "bedsim: the hub refused a connection " << r << "\n";
    }
    const bool have_ckpt = fs::exists(dir_ / "checkpoints" / "latest");
    if (have_ckpt) {
      std::cerr << fmt::format("bedsim: the last checkpoint ({}) is intact: `bedsim resume {}` "
                               "continues from it\n",
                               read_text(dir_ / "checkpoints" / "latest"), dir_.string());
    }
    write_run_json(e.exit_status == 130 ? "interrupted" : "failed", e.what());
    // An interrupted run has told its peers to stop; after a failure nobody has.
    for (std::optional<ChildProcess>* c : {&dem_, &fluid_}) {
      if (*c) (*c)->stop(e.exit_status == 130 ? 0.5 : 0.1);
    }
    return e.exit_status;
  } catch (const std::exception& e) {
    progress_.finish(state_.time, p_.settings.end_time);
    std::cerr << "bedsim: " << e.what() << "\n";
    write_run_json("failed", e.what());
    for (std::optional<ChildProcess>* c : {&dem_, &fluid_}) {
      if (*c) (*c)->stop(0.5);
    }
    return 3;
  }
}

}  // namespace

int check_command(const RunOptions& o) {
  try {
    const Prepared p = prepare(o);
    std::cout << fmt::format("case {} ({}): valid\n", p.settings.name, o.case_file);
    std::cout << fmt::format("  fluid backend: {}\n  end time {} s, output every {} s, snapshots "
                             "every {} s, checkpoints every {} s of wall time, {} DEM threads\n",
                             p.settings.backend, p.settings.end_time, p.settings.output_interval,
                             p.settings.snapshot_interval, p.settings.checkpoint_interval,
                             p.settings.threads);
    std::cout << p.dem_report;
    if (!p.fluid_report.empty()) std::cout << p.fluid_report;
    std::cout << fmt::format("  physics hash {}\n", p.hash);
    return 0;
  } catch (const config::CaseError& e) {
    std::cerr << "bedsim check: " << e.what() << "\n";
    return 2;
  } catch (const RunFailure& e) {
    std::cerr << "bedsim check: " << e.what() << "\n";
    return e.exit_status;
  }
}

std::string transport_problem(const Transport& t) {
  try {
    wire::shared_memory_from_environment();  // the children inherit it: 1, 0 or unset
  } catch (const wire::WireError& e) {
    return e.what();
  }
  if (!t.bind.empty() && t.bind.rfind("tcp://", 0) != 0 && t.bind.rfind("ipc://", 0) != 0) {
    return fmt::format("--bind {}: expected tcp://ADDRESS:PORT (PORT 0 or * for any free port) "
                       "or ipc://PATH",
                       t.bind);
  }
  if (wire::reaches_beyond_loopback(t.bind) && t.keys.empty()) {
    return fmt::format("--bind {} listens beyond this machine: give --keys DIR (CURVE keys made "
                       "by `bedsim keys --curve DIR`), so that only bedsim's own peers can join, "
                       "or bind tcp://127.0.0.1:PORT",
                       t.bind);
  }
  if (!t.keys.empty() && !fs::is_directory(t.keys)) {
    return fmt::format("--keys {}: not a directory (make one with `bedsim keys --curve {}`)",
                       t.keys, t.keys);
  }
  if (!t.keys.empty()) {
    try {
      for (const char* who : {"hub", "dem", "fluid"}) {
        (void)wire::read_curve_key_file((fs::path(t.keys) / (std::string(who) + ".key")).string(), true);
        (void)wire::read_curve_key_file((fs::path(t.keys) / (std::string(who) + ".pub")).string(), false);
      }
    } catch (const wire::WireError& e) {
      return e.what();
    }
  }
  return {};
}

int make_curve_keys(const std::string& dir) {
  const fs::path d(dir);
  if (fs::exists(d / "hub.key")) {
    std::cerr << fmt::format("bedsim keys: {} holds keys already; remove it or give a new "
                             "directory (peers started with the old keys would be refused)\n",
                             dir);
    return 2;
  }
  try {
    std::error_code ec;
    fs::create_directories(d, ec);
    if (ec || ::chmod(d.c_str(), 0700) != 0) {
      std::cerr << fmt::format("bedsim keys: cannot create {} with mode 0700\n", dir);
      return 2;
    }
    for (const char* who : {"hub", "dem", "fluid"}) {
      const wire::CurveKeyPair pair = wire::curve_keypair();
      wire::write_curve_key_file((d / (std::string(who) + ".key")).string(), pair, false);
      wire::write_curve_key_file((d / (std::string(who) + ".pub")).string(), pair, true);
    }
  } catch (const wire::WireError& e) {
    std::cerr << "bedsim keys: " << e.what() << "\n";
    return 2;
  }
  std::cout << fmt::format("bedsim keys: CURVE key pairs for the hub, the DEM and the fluid in {} "
                           "(secret keys mode 0600); use them with bedsim run --bind "
                           "tcp://ADDRESS:PORT --keys {}\n",
                           dir, dir);
  return 0;
}

namespace {

/// The cut that `bedsim run --from` starts from: RUN (its latest checkpoint) or a checkpoint
/// directory RUN/checkpoints/NAME, with that run's case hash and resolved case.
struct FromCut {
  fs::path run, cut;
  std::string name, hash;
  ConductorState state;
  LoadedCase source;
};

std::string trimmed(std::string s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  return s;
}

/// Throws RunFailure(2) naming what is missing.
FromCut find_from(const std::string& from) {
  FromCut f;
  const fs::path given(from);
  if (fs::exists(given / "checkpoints" / "latest")) {
    f.run = given;
    f.name = trimmed(read_text(given / "checkpoints" / "latest"));
    f.cut = given / "checkpoints" / f.name;
  } else if (fs::exists(given / "conductor.state")) {
    fs::path cut = fs::absolute(given).lexically_normal();
    if (cut.filename().empty()) cut = cut.parent_path();  // a trailing slash
    f.cut = cut;
    f.name = cut.filename().string();
    f.run = cut.parent_path().parent_path();
  } else {
    throw RunFailure(2, fmt::format("--from {}: neither a run directory with a checkpoint "
                                    "(checkpoints/latest) nor a checkpoint directory "
                                    "(conductor.state)", from));
  }
  f.state = ConductorState::from_text(read_text(f.cut / "conductor.state"),
                                      (f.cut / "conductor.state").string());
  f.hash = run_json_field(f.run.string(), "case_hash");
  if (f.hash.empty()) {
    throw RunFailure(2, fmt::format("--from {}: {} has no case_hash", from,
                                    (f.run / "run.json").string()));
  }
  f.source = load_with_overrides((f.run / "case.resolved.toml").string(), {});
  return f;
}

std::string node_text(const toml::table& t, const std::string& dotted) {
  const toml::node_view<const toml::node> n = t.at_path(dotted);
  if (!n) return "(not given)";
  std::ostringstream s;
  s << n;
  return s.str();
}

std::vector<std::string> section_names(const toml::table& t, const char* section) {
  std::vector<std::string> v;
  if (const toml::table* s = t[section].as_table()) {
    for (auto&& kv : *s) v.emplace_back(kv.first.str());
  }
  return v;
}

/// What a start from `src`'s state needs of the new case `now`: the same particle types (names,
/// in order, and counts), materials, walls, fluid backend and fluid mesh. Returns one line per
/// difference, empty when none.
std::string start_mismatch(const toml::table& src, const toml::table& now) {
  std::string out;
  const auto join = [](const std::vector<std::string>& v) {
    std::string j;
    for (const std::string& s : v) j += (j.empty() ? "" : ", ") + s;
    return "[" + j + "]";
  };
  for (const char* section : {"particles", "materials", "walls"}) {
    const auto a = section_names(src, section), b = section_names(now, section);
    if (a != b) out += fmt::format("\n  [{}]: {} in the source, {} here", section, join(a), join(b));
  }
  std::vector<std::string> keys;
  for (const std::string& type : section_names(src, "particles")) keys.push_back("particles." + type + ".count");
  for (const char* k : {"fluid.backend", "fluid.openfoam.template", "fluid.openfoam.cells",
                        "fluid.openfoam.processes", "fluid.builtin.lo", "fluid.builtin.hi",
                        "fluid.builtin.cells"}) {
    keys.emplace_back(k);
  }
  for (const std::string& k : keys) {
    const std::string a = node_text(src, k), b = node_text(now, k);
    if (a != b) out += fmt::format("\n  {}: {} in the source, {} here", k, a, b);
  }
  return out;
}

/// The cut of o.from, checked against the prepared case: no --record, a state that fits, an
/// end time after the cut. Throws RunFailure(2) with the reasons.
FromCut check_from(const RunOptions& o, const Prepared& p) {
  if (!o.record.empty()) {
    throw RunFailure(2, "--record and --from: a recording starts at a run's first step; record "
                        "the source run instead");
  }
  FromCut from;
  try {
    from = find_from(o.from);
  } catch (const config::CaseError& e) {
    throw RunFailure(2, fmt::format("--from {}: {}", o.from, e.what()));
  }
  if (const std::string m = start_mismatch(from.source.table, p.loaded.table); !m.empty()) {
    throw RunFailure(2, fmt::format("--from {}: the state of that run does not fit {}: a start "
                                    "from another run's checkpoint keeps its particles, walls "
                                    "and fluid mesh, and these differ:{}",
                                    o.from, o.case_file, m));
  }
  const double tol = 1e-9 * std::max(1.0, p.settings.end_time);
  if (p.settings.end_time <= from.state.time + tol) {
    throw RunFailure(2, fmt::format("--from {}: the checkpoint is at t = {:.10g} s, the case's "
                                    "end time (run.end_time, or --end-time) is {:.10g} s: give a "
                                    "later one",
                                    o.from, from.state.time, p.settings.end_time));
  }
  return from;
}

}  // namespace

CheckedCase check_case(const RunOptions& o) {
  try {
    const Prepared p = prepare(o);
    if (!o.from.empty()) (void)check_from(o, p);
    return {p.settings.name, p.text};
  } catch (const config::CaseError& e) {
    throw CaseProblem(2, e.what());
  } catch (const RunFailure& e) {
    throw CaseProblem(e.exit_status, e.what());
  }
}

void write_file_atomically(const std::string& path, const std::string& text) {
  try {
    write_text(path, text);
  } catch (const RunFailure& e) {
    throw std::runtime_error(e.what());
  }
}

std::string json_quoted(const std::string& s) { return json_string(s); }

std::string run_json_field(const std::string& run_dir, const std::string& key) {
  std::ifstream in(fs::path(run_dir) / "run.json");
  const std::string tag = "\"" + key + "\": \"";
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t at = line.find(tag);
    if (at == std::string::npos) continue;
    const std::size_t end = line.find('"', at + tag.size());
    if (end != std::string::npos) return line.substr(at + tag.size(), end - at - tag.size());
  }
  return {};
}

int run_command(const RunOptions& o) {
  if (const std::string problem = transport_problem(o.transport); !problem.empty()) {
    std::cerr << "bedsim run: " << problem << "\n";
    return 2;
  }
  Prepared p;
  try {
    p = prepare(o);
  } catch (const config::CaseError& e) {
    std::cerr << "bedsim run: " << e.what() << "\n";
    return 2;
  } catch (const RunFailure& e) {
    std::cerr << "bedsim run: " << e.what() << "\n";
    return e.exit_status;
  }
  FromCut from;
  if (!o.from.empty()) {
    try {
      from = check_from(o, p);
    } catch (const RunFailure& e) {
      std::cerr << "bedsim run: " << e.what() << "\n";
      return e.exit_status;
    }
  }
  const fs::path dir = o.out_dir.empty() ? fs::path("runs") / p.settings.name : fs::path(o.out_dir);
  if (!o.from.empty() && fs::exists(dir) &&
      fs::equivalent(fs::absolute(dir), fs::absolute(from.run))) {
    std::cerr << fmt::format("bedsim run: --from {} and --out {} are the same run: give another "
                             "--out (bedsim resume continues a run in place)\n",
                             o.from, dir.string());
    return 2;
  }
  if (fs::exists(dir) && !fs::is_empty(dir)) {
    if (!o.force) {
      std::cerr << fmt::format("bedsim run: {} exists and is not empty; nothing was changed. "
                               "Choose another --out, `bedsim resume {}` to continue it, or "
                               "--force to replace it\n",
                               dir.string(), dir.string());
      return 2;
    }
    fs::remove_all(dir);
  }
  fs::create_directories(dir);
  write_text(dir / "case.toml", read_text(o.case_file));
  write_text(dir / "case.resolved.toml", p.text);
  write_text(dir / "case.dir", fs::absolute(p.loaded.directory).string());
  if (!o.from.empty()) {
    // A copy of the cut, with a note of whose it is: the first sitting restarts both peers from
    // it as a resume would, their checkpoints of this run's case hash from then on.
    const fs::path copy = dir / "checkpoints" / from.name;
    std::error_code ec;
    fs::create_directories(copy.parent_path(), ec);
    fs::copy(from.cut, copy, fs::copy_options::recursive, ec);
    if (ec) {
      std::cerr << fmt::format("bedsim run: cannot copy {} to {}: {}\n", from.cut.string(),
                               copy.string(), ec.message());
      return 3;
    }
    write_text(dir / "start.from",
               fmt::format("checkpoint {}\nhash {}\nsource {}\ntime {:.17g}\n", from.name, from.hash,
                           fs::absolute(from.cut).string(), from.state.time));
    write_text(dir / "checkpoints" / "latest", from.name);
    std::cerr << fmt::format("bedsim: starting from {} (t = {:.6g} s, coupling step {})\n",
                             from.cut.string(), from.state.time, from.state.step);
  }
  if (o.force) {
    write_text(dir / "case.forced",
               "bedsim run --force: the hard limits of bedsim check are warnings in this run "
               "(bedsim resume keeps them so)\n");
  }
  return CoupledRun(std::move(p), dir, o.record, o.record_limit_mb, !o.from.empty(), o.transport).run();
}

int resume_command(const std::string& run_dir, double end_time, int threads,
                   const Transport& transport) {
  if (const std::string problem = transport_problem(transport); !problem.empty()) {
    std::cerr << "bedsim resume: " << problem << "\n";
    return 2;
  }
  const fs::path dir(run_dir);
  if (!fs::exists(dir / "checkpoints" / "latest")) {
    std::cerr << fmt::format("bedsim resume: {} has no checkpoint (checkpoints/latest missing)\n",
                             run_dir);
    return 2;
  }
  RunOptions o;
  o.case_file = (dir / "case.resolved.toml").string();
  o.end_time = end_time;
  o.threads = threads;
  o.force = fs::exists(dir / "case.forced");
  Prepared p;
  try {
    p = prepare(o);
    // Relative paths in the case refer to the original case directory.
    if (fs::exists(dir / "case.dir")) {
      std::string d = read_text(dir / "case.dir");
      while (!d.empty() && (d.back() == '\n' || d.back() == ' ')) d.pop_back();
      p.loaded.directory = d;
    }
  } catch (const config::CaseError& e) {
    std::cerr << "bedsim resume: " << e.what() << "\n";
    return 2;
  } catch (const RunFailure& e) {
    std::cerr << "bedsim resume: " << e.what() << "\n";
    return e.exit_status;
  }
  if (end_time > 0.0 || threads > 0) write_text(dir / "case.resolved.toml", p.text);
  return CoupledRun(std::move(p), dir, "", 0.0, true, transport).run();
}

}  // namespace bedsim::orch
