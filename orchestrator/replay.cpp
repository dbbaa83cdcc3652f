#include "replay.hpp"

#include <fmt/format.h>
#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>
#include <google/protobuf/reflection.h>
#include <google/protobuf/text_format.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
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

namespace bedsim::orch {

namespace fs = std::filesystem;
namespace pb = ::bedsim::coupling::v1;
namespace gp = ::google::protobuf;
using Clock = std::chrono::steady_clock;

namespace {

/// Ends the replay with an exit status (1 divergence, 2 bad input, 3 live side failed).
struct ReplayStop : std::runtime_error {
  ReplayStop(int s, const std::string& m) : std::runtime_error(m), status(s) {}
  int status;
};

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) throw ReplayStop(2, fmt::format("cannot write {}", path.string()));
}

/// Where one value of a message differs.
struct Divergence {
  std::string field;        // e.g. "voidage", "diagnostics[T_mean]", "mesh.lattice.cell"
  long long index = -1;     // element of a repeated field, -1 for a singular one
  std::string recorded, live;
  double difference = 0.0, relative = 0.0;
};

/// Field-by-field comparison of two decoded messages of one type. Doubles agree bit for bit
/// at tolerance 0, else when |a - b| <= tolerance * scale, scale the largest magnitude of the
/// field (a repeated field's over all its elements, so values near zero in a field of large
/// ones are judged at the field's scale). Skips `ignored` fields (full names).
class Comparison {
 public:
  Comparison(double tolerance, std::set<std::string> ignored)
      : tolerance_(tolerance), ignored_(std::move(ignored)) {}

  /// Returns the first divergence, or nullopt.
  std::optional<Divergence> compare(const gp::Message& a, const gp::Message& b) {
    first_.reset();
    message(a, b, "");
    return first_;
  }
  /// Largest relative difference of the doubles compared so far (all messages).
  double largest_relative() const { return largest_; }
  const std::string& largest_where() const { return largest_where_; }

 private:
  static std::string text(double v) { return fmt::format("{:.17g}", v); }

  bool doubles_agree(double a, double b, double scale, double& relative) const {
    if (std::isnan(a) && std::isnan(b)) {
      relative = 0.0;
      return true;
    }
    const double d = std::fabs(a - b);
    relative = d == 0.0 ? 0.0 : (scale > 0.0 ? d / scale : HUGE_VAL);
    if (tolerance_ == 0.0) return std::memcmp(&a, &b, sizeof a) == 0;
    return d <= tolerance_ * scale;
  }

  void note(const std::string& field, long long index, double a, double b, double scale) {
    double relative = 0.0;
    const bool ok = doubles_agree(a, b, scale, relative);
    if (relative > largest_ && std::isfinite(relative)) {
      largest_ = relative;
      largest_where_ = index < 0 ? field : fmt::format("{}[{}]", field, index);
    }
    if (!ok && !first_) first_ = Divergence{field, index, text(a), text(b), std::fabs(a - b), relative};
  }

  void differ(const std::string& field, long long index, const std::string& a, const std::string& b) {
    if (!first_) first_ = Divergence{field, index, a, b, 0.0, 0.0};
  }

  void message(const gp::Message& a, const gp::Message& b, const std::string& prefix) {
    const gp::Descriptor* d = a.GetDescriptor();
    const gp::Reflection* ra = a.GetReflection();
    const gp::Reflection* rb = b.GetReflection();
    for (int i = 0; i < d->field_count() && !first_; ++i) {
      const gp::FieldDescriptor* f = d->field(i);
      if (ignored_.count(f->full_name()) != 0) continue;
      const std::string name = prefix + f->name();
      if (f->is_map()) {
        map(a, b, f, name);
      } else if (f->is_repeated()) {
        repeated(a, b, f, name);
      } else if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_MESSAGE) {
        if (ra->HasField(a, f) != rb->HasField(b, f)) {
          differ(name, -1, ra->HasField(a, f) ? "present" : "absent", rb->HasField(b, f) ? "present" : "absent");
        } else if (ra->HasField(a, f)) {
          message(ra->GetMessage(a, f), rb->GetMessage(b, f), name + ".");
        }
      } else if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_DOUBLE) {
        const double x = ra->GetDouble(a, f), y = rb->GetDouble(b, f);
        note(name, -1, x, y, std::max(std::fabs(x), std::fabs(y)));
      } else {
        std::string x, y;
        gp::TextFormat::PrintFieldValueToString(a, f, -1, &x);
        gp::TextFormat::PrintFieldValueToString(b, f, -1, &y);
        if (x != y) differ(name, -1, x, y);
      }
    }
  }

  // The maps of the protocol are string -> double (diagnostics).
  void map(const gp::Message& a, const gp::Message& b, const gp::FieldDescriptor* f,
           const std::string& name) {
    auto read = [&](const gp::Message& m) {
      std::map<std::string, double> out;
      const gp::Reflection* r = m.GetReflection();
      for (int k = 0; k < r->FieldSize(m, f); ++k) {
        const gp::Message& entry = r->GetRepeatedMessage(m, f, k);
        const gp::Descriptor* ed = entry.GetDescriptor();
        out[entry.GetReflection()->GetString(entry, ed->field(0))] =
            entry.GetReflection()->GetDouble(entry, ed->field(1));
      }
      return out;
    };
    const std::map<std::string, double> x = read(a), y = read(b);
    for (const auto& [key, v] : x) {
      const auto it = y.find(key);
      if (it == y.end()) {
        differ(name + "[" + key + "]", -1, text(v), "(missing)");
        return;
      }
      note(name + "[" + key + "]", -1, v, it->second, std::max(std::fabs(v), std::fabs(it->second)));
      if (first_) return;
    }
    for (const auto& [key, v] : y) {
      if (x.count(key) == 0) {
        differ(name + "[" + key + "]", -1, "(missing)", text(v));
        return;
      }
    }
  }

  void repeated(const gp::Message& a, const gp::Message& b, const gp::FieldDescriptor* f,
                const std::string& name) {
    const gp::Reflection* ra = a.GetReflection();
    const gp::Reflection* rb = b.GetReflection();
    const int n = ra->FieldSize(a, f);
    if (n != rb->FieldSize(b, f)) {
      differ(name + " (length)", -1, std::to_string(n), std::to_string(rb->FieldSize(b, f)));
      return;
    }
    if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_DOUBLE) {
      const gp::RepeatedFieldRef<double> x = ra->GetRepeatedFieldRef<double>(a, f);
      const gp::RepeatedFieldRef<double> y = rb->GetRepeatedFieldRef<double>(b, f);
      double scale = 0.0;
      for (int k = 0; k < n; ++k) scale = std::max({scale, std::fabs(x.Get(k)), std::fabs(y.Get(k))});
      for (int k = 0; k < n && !first_; ++k) note(name, k, x.Get(k), y.Get(k), scale);
      return;
    }
    for (int k = 0; k < n && !first_; ++k) {
      if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_MESSAGE) {
        message(ra->GetRepeatedMessage(a, f, k), rb->GetRepeatedMessage(b, f, k),
                fmt::format("{}[{}].", name, k));
        continue;
      }
      std::string x, y;
      gp::TextFormat::PrintFieldValueToString(a, f, k, &x);
      gp::TextFormat::PrintFieldValueToString(b, f, k, &y);
      if (x != y) differ(name, k, x, y);
    }
  }

  double tolerance_;
  std::set<std::string> ignored_;
  std::optional<Divergence> first_;
  double largest_ = 0.0;
  std::string largest_where_;
};


/// "ParticleToFluid", "Ack of OUTPUT", ... for messages.
std::string control_name(pb::Control::Kind k) {
  switch (k) {
    case pb::Control::KIND_OUTPUT: return "OUTPUT";
    case pb::Control::KIND_CHECKPOINT: return "CHECKPOINT";
    case pb::Control::KIND_STOP: return "STOP";
    case pb::Control::KIND_START: return "START";
    case pb::Control::KIND_RESUME: return "RESUME";
    default: return "Control";
  }
}

/// The payload as a message (for the comparison), or nullptr for an empty envelope.
const gp::Message* payload(const pb::Envelope& e) {
  const gp::Reflection* r = e.GetReflection();
  const gp::FieldDescriptor* f = r->GetOneofFieldDescriptor(e, e.GetDescriptor()->FindOneofByName("payload"));
  return f == nullptr ? nullptr : &r->GetMessage(e, f);
}

class Replayer {
 public:
  explicit Replayer(const ReplayOptions& o)
      : o_(o), reader_(o.file),
        compare_(o.tolerance, {"bedsim.coupling.v1.Ack.of_sequence", "bedsim.coupling.v1.Ack.what"}) {}

  int run();

 private:
  void prepare();
  void start();
  void play();
  void input(const wire::rec::Record& r, pb::Envelope& env);
  void expect(const pb::Envelope& recorded);
  /// The live side's next message other than Progress.
  const pb::Envelope& await_live(const std::string& expecting);
  std::string moved(const std::string& path, bool directory) const;
  void finish();
  std::string live_name() const { return child_ ? child_->name() : wire::role_name(live_); }

  ReplayOptions o_;
  wire::RecordingReader reader_;
  Comparison compare_;
  pb::Role live_ = pb::ROLE_DEM;
  fs::path dir_;
  LoadedCase loaded_;
  RunSettings settings_;
  std::string hash_;
  std::unique_ptr<wire::Hub> hub_;
  std::optional<ChildProcess> child_;
  std::optional<std::string> held_f2p_;  // a FluidToParticle for the DEM, sent when it is awaited
  pb::Envelope live_env_;
  std::uint64_t cells_ = 0, step_ = 0, record_index_ = 0;
  std::string last_control_ = "Hello";
  std::map<std::string, std::uint64_t> compared_;
  bool stopped_ = false;
  bool mesh_acked_ = false;
  bool late_taken_ = false;  // the frames of a live side that exited were waited for
  Clock::time_point last_note_ = Clock::now();
};

void Replayer::prepare() {
  const wire::rec::RecordingHeader& h = reader_.header();
  if (h.protocol_version() != wire::kProtocolVersion || h.schema_hash() != wire::kSchemaHash) {
    throw ReplayStop(2, fmt::format(
        "{}: recorded with protocol {} (schema {}) by {}; this build speaks protocol {} (schema "
        "{}): replay it with the bedsim that recorded it",
        o_.file, h.protocol_version(), h.schema_hash().substr(0, 12), h.software_version(),
        wire::kProtocolVersion, std::string(wire::kSchemaHash).substr(0, 12)));
  }
  if (o_.out_dir.empty()) {
    char t[] = "/tmp/bedsim-replay-XXXXXX";
    if (::mkdtemp(t) == nullptr) throw ReplayStop(3, "cannot create a directory in /tmp");
    dir_ = t;
  } else {
    dir_ = o_.out_dir;
    if (fs::exists(dir_) && !fs::is_empty(dir_)) {
      throw ReplayStop(2, fmt::format("{} exists and is not empty; nothing was changed: choose "
                                      "another --out", dir_.string()));
    }
    fs::create_directories(dir_);
  }
  fs::create_directories(dir_ / "logs");
  write_file(dir_ / "case.recorded.toml", h.case_text());
  std::vector<std::string> sets = o_.sets;
  if (o_.threads > 0) sets.push_back(fmt::format("run.threads={}", o_.threads));
  try {
    loaded_ = load_with_overrides((dir_ / "case.recorded.toml").string(), sets);
    settings_ = read_run_settings(loaded_);
  } catch (const config::CaseError& e) {
    throw ReplayStop(2, fmt::format("the case recorded in {}: {}", o_.file, e.what()));
  }
  loaded_.directory = !o_.case_dir.empty() ? o_.case_dir : h.case_directory();
  hash_ = physics_hash(loaded_);
  write_file(dir_ / "case.resolved.toml", resolved_text(loaded_));
  live_ = o_.side == "dem" ? pb::ROLE_DEM : pb::ROLE_FLUID;
}

void Replayer::start() {
  const std::string bin = executable_dir();
  std::string sock;
  try {
    sock = private_socket_dir(dir_.string());
  } catch (const std::runtime_error& e) {
    throw ReplayStop(3, e.what());
  }
  const std::string endpoint = wire::ipc_endpoint(sock, "hub");
  wire::ChannelOptions ch;
  ch.heartbeat_interval_ms = settings_.heartbeat_interval_ms;
  ch.heartbeat_timeout_ms = settings_.heartbeat_timeout_ms;
  hub_ = std::make_unique<wire::Hub>(endpoint, ch);
  if (live_ == pb::ROLE_DEM) {
    child_.emplace("bedsim-dem", dem_command(settings_, bin, dir_.string(), endpoint, hash_, ""),
                   (dir_ / "logs" / "dem.log").string());
    return;
  }
  if (settings_.backend == "none" || settings_.backend == "replay") {
    throw ReplayStop(2, fmt::format("{}: the recorded run had no fluid process (fluid.backend = "
                                    "\"{}\"): there is no fluid side to replay",
                                    o_.file, settings_.backend));
  }
  FluidLaunch l;
  try {
    l = prepare_fluid(settings_, loaded_.directory, dir_.string(), bin, endpoint, hash_, "");
  } catch (const std::runtime_error& e) {
    throw ReplayStop(3, fmt::format("{} (the case directory is {}; --case-dir points elsewhere)",
                                    e.what(), loaded_.directory));
  }
  child_.emplace(l.name, l.argv, (dir_ / "logs" / "fluid.log").string(), l.env, l.workdir);
}

std::string Replayer::moved(const std::string& path, bool directory) const {
  // RUN/checkpoints/step-N/fluid -> DIR/step-N/fluid; RUN/particles/p_1.vtp -> DIR/particles/p_1.vtp
  const fs::path p(path);
  const fs::path to = dir_ / p.parent_path().filename() / p.filename();
  fs::create_directories(directory ? to : to.parent_path());
  return to.string();
}

void Replayer::input(const wire::rec::Record& r, pb::Envelope& env) {
  if (env.payload_case() == pb::Envelope::kHello) return;  // the hub's own was sent
  if (live_ == pb::ROLE_DEM && env.payload_case() == pb::Envelope::kFluidToParticle) {
    // The hub holds FluidToParticle(k) while it asks for outputs and checkpoints, and forwards
    // it when the DEM is to step on: sent when the next ParticleToFluid is awaited.
    held_f2p_ = r.message();
    return;
  }
  if (env.payload_case() == pb::Envelope::kControl) {
    pb::Control& c = *env.mutable_control();
    last_control_ = control_name(c.kind());
    if (!c.path().empty()) {
      c.set_path(moved(c.path(), c.kind() == pb::Control::KIND_CHECKPOINT ||
                                     fs::path(c.path()).extension().empty()));
    }
    if (c.kind() == pb::Control::KIND_STOP) stopped_ = true;
    hub_->send(live_, env);
    return;
  }
  if (env.payload_case() == pb::Envelope::kMesh) {
    cells_ = env.mesh().cell_count();
    last_control_ = "the mesh";
  }
  if (env.payload_case() == pb::Envelope::kParticleToFluid) step_ = env.particle_to_fluid().step();
  hub_->send_bytes(live_, r.message());
}

const pb::Envelope& Replayer::await_live(const std::string& expecting) {
  auto deadline = Clock::now() + std::chrono::duration<double>(settings_.step_timeout);
  while (true) {
    wire::Frame frame;
    try {
      frame = hub_->receive(std::chrono::milliseconds(200));
    } catch (const wire::WireError& e) {
      if (e.kind() != wire::ErrorKind::Timeout && e.kind() != wire::ErrorKind::PeerGone) throw;
      if (const auto st = child_->poll()) {
        // What it sent just before it exited (an Error naming the bad value) goes first: its
        // frames may still be on their way when its exit is reaped. Once, half a second.
        if (!late_taken_) {
          late_taken_ = true;
          try {
            frame = hub_->receive(std::chrono::milliseconds(500));
            wire::parse_envelope(frame.bytes, live_env_);
            if (frame.from == live_ && !live_env_.has_progress()) return live_env_;
          } catch (const wire::WireError&) {
          }
        }
        throw ReplayStop(3, fmt::format("{} (pid {}) {} while the replay waited for its {} "
                                        "(record {}); its last log lines ({}):\n{}",
                                        child_->name(), child_->pid(), st->describe(), expecting,
                                        record_index_, child_->log_path(), child_->log_tail(12)));
      }
      if (Clock::now() > deadline) {
        throw ReplayStop(3, fmt::format("{} sent nothing for {} s where the recording has its {} "
                                        "(record {}); see {}",
                                        child_->name(), settings_.step_timeout, expecting,
                                        record_index_, child_->log_path()));
      }
      continue;
    }
    wire::parse_envelope(frame.bytes, live_env_);
    if (frame.from != live_) continue;  // nobody else is connected
    if (live_env_.payload_case() == pb::Envelope::kProgress) {
      deadline = Clock::now() + std::chrono::duration<double>(settings_.step_timeout);  // busy, not stuck
      if (Clock::now() - last_note_ > std::chrono::seconds(2)) {
        std::cerr << fmt::format("replay: {}: {}\n", child_->name(), live_env_.progress().message());
        last_note_ = Clock::now();
      }
      continue;
    }
    return live_env_;
  }
}

void Replayer::expect(const pb::Envelope& recorded) {
  if (recorded.payload_case() == pb::Envelope::kProgress) return;  // timing, not results
  std::string what = wire::payload_name(recorded);
  if (recorded.payload_case() == pb::Envelope::kAck) what = "Ack of " + last_control_;
  if (recorded.payload_case() == pb::Envelope::kParticleToFluid) {
    step_ = recorded.particle_to_fluid().step();
    if (held_f2p_) {
      hub_->send_bytes(live_, *held_f2p_);
      held_f2p_.reset();
    }
  }
  if (recorded.payload_case() == pb::Envelope::kFluidToParticle) step_ = recorded.fluid_to_particle().step();
  if (recorded.payload_case() == pb::Envelope::kMesh) cells_ = recorded.mesh().cell_count();
  const pb::Envelope& live = await_live(what);
  const std::string where = fmt::format("record {} (coupling step {})", record_index_, step_);
  if (live.payload_case() == pb::Envelope::kError) {
    throw ReplayStop(1, fmt::format("divergence at {}: the recording has {} from {}, the live {} "
                                    "reports an error: {}",
                                    where, what, wire::role_name(live_), live_name(),
                                    live.error().message()));
  }
  if (live.payload_case() != recorded.payload_case()) {
    throw ReplayStop(1, fmt::format("divergence at {}: the recording has {} from {}, the live {} "
                                    "sent {}",
                                    where, what, wire::role_name(live_), live_name(),
                                    wire::payload_name(live)));
  }
  if (recorded.payload_case() == pb::Envelope::kHello) {
    try {
      wire::check_hello(live.hello(), hash_, live_);
    } catch (const wire::WireError& e) {
      throw ReplayStop(3, fmt::format("{} refused at the handshake: {}", live_name(), e.what()));
    }
    pb::Envelope hello;
    wire::fill_hello(*hello.mutable_hello(), pb::ROLE_ORCHESTRATOR, "bedsim replay", hash_);
    hub_->send(live_, hello);
    return;
  }
  if (const auto d = compare_.compare(*payload(recorded), *payload(live))) {
    std::string cell;
    if (d->index >= 0) {
      const auto n = static_cast<long long>(cells_);
      // 3 values per cell for the vector fields (x y z interleaved), 1 for the scalar ones.
      const bool vector = d->field == "velocity" || d->field == "drag_coefficient_velocity" ||
                          d->field == "explicit_force" || d->field == "pressure_gradient" ||
                          d->field == "centres";
      if (vector && n > 0) {
        cell = fmt::format(", cell {} component {}", d->index / 3, "xyz"[d->index % 3]);
      } else if (n > 0 && d->field != "lattice.cell") {
        cell = fmt::format(", cell {}", d->index);
      } else {
        cell = fmt::format(", element {}", d->index);
      }
    }
    std::string diff;
    if (d->difference != 0.0) {
      diff = fmt::format(" (difference {:.3g}, relative {:.3g}; {})", d->difference, d->relative,
                         o_.tolerance == 0.0 ? "bit for bit was asked"
                                             : fmt::format("tolerance {:.3g}", o_.tolerance));
    }
    throw ReplayStop(1, fmt::format("divergence at {}: {} from {}, field {}{}: recorded {}, live {}{}",
                                    where, what, live_name(), d->field, cell, d->recorded, d->live,
                                    diff));
  }
  ++compared_[wire::payload_name(recorded)];
}

void Replayer::play() {
  wire::rec::Record r;
  pb::Envelope env;
  auto last_line = Clock::now();
  while (true) {
    try {
      if (!reader_.next(r)) break;
    } catch (const wire::WireError& e) {
      throw ReplayStop(2, fmt::format("{}: {} (the records before it were replayed)", o_.file, e.what()));
    }
    record_index_ = r.index();
    env.Clear();
    if (!env.ParseFromString(r.message())) {
      throw ReplayStop(2, fmt::format("{}: record {} holds no valid envelope", o_.file, r.index()));
    }
    if (r.sender() == live_) {
      expect(env);
    } else if (r.receiver() == live_) {
      input(r, env);
    } else if (live_ == pb::ROLE_FLUID && r.sender() == pb::ROLE_DEM && env.has_ack() && !mesh_acked_) {
      // The DEM's Ack of the mesh is addressed to bedsim, which forwards it to the fluid.
      mesh_acked_ = true;
      hub_->send_bytes(live_, r.message());
    }
    if (Clock::now() - last_line > std::chrono::seconds(5)) {
      std::cerr << fmt::format("replay: record {}, coupling step {}\n", record_index_, step_);
      last_line = Clock::now();
    }
  }
}

void Replayer::finish() {
  if (!child_) return;
  if (!stopped_ && !child_->poll()) {
    // A recording that ends before its STOP (the recorded run died): stop the live side.
    pb::Envelope env;
    env.mutable_control()->set_kind(pb::Control::KIND_STOP);
    try {
      hub_->send(live_, env);
    } catch (const wire::WireError&) {
    }
  }
  const ExitStatus st = child_->stop(30.0);
  if (st.signal != 0 || st.code != 0) {
    throw ReplayStop(3, fmt::format("{} {} at the end of the replay; see {}", child_->name(),
                                    st.describe(), child_->log_path()));
  }
}

int Replayer::run() {
  prepare();
  start();
  try {
    play();
    finish();
  } catch (...) {
    if (child_ && !child_->poll()) child_->stop(0.5);
    throw;
  }
  std::uint64_t total = 0;
  std::string counts;
  for (const auto& [name, n] : compared_) {
    total += n;
    counts += fmt::format("{}{} {}", counts.empty() ? "" : ", ", n, name);
  }
  std::cout << fmt::format(
      "replay: {} messages of {} compared with {} ({}), up to coupling step {}: {}\n", total,
      live_name(), o_.file, counts, step_,
      o_.tolerance == 0.0
          ? std::string("all bit for bit identical")
          : fmt::format("all within the relative tolerance {:.3g} (largest {:.3g}{})", o_.tolerance,
                        compare_.largest_relative(),
                        compare_.largest_where().empty() ? "" : ", in " + compare_.largest_where()));
  std::cout << fmt::format("replay: the live side's files are in {}\n", dir_.string());
  return 0;
}

/// `--list`: what a recording holds.
int list(const std::string& file) {
  wire::RecordingReader reader(file);
  const wire::rec::RecordingHeader& h = reader.header();
  std::cout << fmt::format("{}: bedsim recording format {}, protocol {}, schema {}\n", file,
                           h.format_version(), h.protocol_version(), h.schema_hash().substr(0, 16));
  std::cout << fmt::format("  written by {} at {}; case hash {}\n", h.software_version(),
                           h.created_utc(), h.case_hash().substr(0, 16));
  if (!h.case_directory().empty()) std::cout << fmt::format("  case directory {}\n", h.case_directory());
  std::map<std::string, std::pair<std::uint64_t, std::uint64_t>> kinds;  // count, bytes
  wire::rec::Record r;
  pb::Envelope env;
  std::uint64_t records = 0, bytes = 0, first_step = 0, last_step = 0, steps = 0;
  double first_time = 0.0, last_time = 0.0, wall = 0.0;
  std::size_t cells = 0;
  std::string error;
  try {
    while (reader.next(r)) {
      ++records;
      bytes += r.message().size();
      wall = r.wall_time();
      env.Clear();
      env.ParseFromString(r.message());
      const std::string key = fmt::format("{} -> {}: {}", wire::role_name(r.sender()),
                                          wire::role_name(r.receiver()), wire::payload_name(env));
      kinds[key].first += 1;
      kinds[key].second += r.message().size();
      if (env.has_mesh()) cells = env.mesh().cell_count();
      if (env.has_particle_to_fluid()) {
        if (steps++ == 0) {
          first_step = env.particle_to_fluid().step();
          first_time = env.particle_to_fluid().time();
        }
        last_step = env.particle_to_fluid().step();
        last_time = env.particle_to_fluid().time();
      }
    }
  } catch (const wire::WireError& e) {
    error = e.what();
  }
  std::cout << fmt::format("  {} records, {:.3f} MB of messages, {:.1f} s of wall time; mesh of {} cells\n",
                           records, static_cast<double>(bytes) / 1e6, wall, cells);
  if (steps > 0) {
    std::cout << fmt::format("  coupling steps {} to {} (t = {:.6g} to {:.6g} s)\n", first_step,
                             last_step, first_time, last_time);
  }
  for (const auto& [key, v] : kinds) {
    std::cout << fmt::format("  {:>7} x {} ({:.1f} kB)\n", v.first, key, static_cast<double>(v.second) / 1e3);
  }
  std::istringstream text(h.case_text());
  std::string line;
  std::cout << "  case:\n";
  int shown = 0;
  while (std::getline(text, line) && shown < 400) {
    if (line.rfind("name", 0) == 0 || line.rfind("backend", 0) == 0) {
      std::cout << "    " << line << "\n";
      ++shown;
    }
  }
  if (!error.empty()) {
    std::cerr << "bedsim replay: " << error << "\n";
    return 2;
  }
  return 0;
}

}  // namespace

int replay_command(const ReplayOptions& o) {
  try {
    if (o.list) return list(o.file);
    if (o.side != "dem" && o.side != "fluid") {
      std::cerr << "bedsim replay: give --side dem, --side fluid or --list\n";
      return 2;
    }
    if (!(o.tolerance >= 0.0)) {
      std::cerr << "bedsim replay: --tolerance must be 0 or positive\n";
      return 2;
    }
    Replayer r(o);
    return r.run();
  } catch (const ReplayStop& e) {
    (e.status == 1 ? std::cout : std::cerr) << "bedsim replay: " << e.what() << "\n";
    return e.status;
  } catch (const wire::WireError& e) {
    std::cerr << "bedsim replay: " << e.what() << "\n";
    return e.kind() == wire::ErrorKind::Io || e.kind() == wire::ErrorKind::Corrupt ||
                   e.kind() == wire::ErrorKind::VersionMismatch
               ? 2
               : 3;
  } catch (const std::exception& e) {
    std::cerr << "bedsim replay: " << e.what() << "\n";
    return 3;
  }
}

}  // namespace bedsim::orch
