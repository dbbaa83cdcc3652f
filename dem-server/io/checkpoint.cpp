#include "io/checkpoint.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <type_traits>

namespace bedsim::dem {

namespace {

// Stored as raw bytes: plain values and Eigen's fixed-size types (dense doubles, no pointers;
// not "trivially copyable" in the standard's sense because Eigen declares copy constructors).
template <class T>
constexpr bool kRawStorable = std::is_trivially_destructible_v<T> && std::is_standard_layout_v<T>;

constexpr char kMagic[8] = {'B', 'S', 'D', 'E', 'M', 'C', 'K', '1'};

std::uint64_t fnv1a(const std::string& bytes) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

class Out {
 public:
  template <class T>
  void pod(const T& v) {
    static_assert(kRawStorable<T>);
    buf_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    static_assert(kRawStorable<T>);
    pod<std::uint64_t>(v.size());
    if (!v.empty()) buf_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void str(const std::string& s) {
    pod<std::uint64_t>(s.size());
    buf_.append(s);
  }
  std::string& bytes() { return buf_; }

 private:
  std::string buf_;
};

class In {
 public:
  In(const std::string& bytes, std::string path) : buf_(bytes), path_(std::move(path)) {}
  template <class T>
  void pod(T& v) {
    need(sizeof(T));
    std::memcpy(&v, buf_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
  }
  template <class T>
  void vec(std::vector<T>& v) {
    std::uint64_t n = 0;
    pod(n);
    if (n > (buf_.size() - pos_) / sizeof(T)) fail("an array is longer than the file");
    v.resize(n);
    if (n > 0) std::memcpy(static_cast<void*>(v.data()), buf_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
  }
  void str(std::string& s) {
    std::uint64_t n = 0;
    pod(n);
    need(n);
    s.assign(buf_.data() + pos_, n);
    pos_ += n;
  }
  bool at_end() const { return pos_ == buf_.size(); }
  [[noreturn]] void fail(const std::string& what) const {
    throw CheckpointError(fmt::format("checkpoint {}: {} (the file is truncated or not a bedsim "
                                      "DEM checkpoint)", path_, what));
  }

 private:
  void need(std::size_t n) const {
    if (buf_.size() - pos_ < n) fail("unexpected end of file");
  }
  const std::string& buf_;
  std::string path_;
  std::size_t pos_ = 0;
};

template <class Stream, class State>
void fields(Stream& s, State& st) {
  s.pod(st.clock_steps);
  s.pod(st.steps);
  s.pod(st.next_id);
  s.pod(st.forces_ready);
  auto& p = st.particles;
  s.vec(p.id); s.vec(p.type); s.vec(p.x); s.vec(p.v); s.vec(p.L); s.vec(p.q); s.vec(p.R);
  s.vec(p.omega); s.vec(p.F); s.vec(p.T); s.vec(p.temperature); s.vec(p.shell); s.vec(p.beta); s.vec(p.beta_v);
  s.vec(p.buoyancy); s.vec(p.hA); s.vec(p.q_total); s.vec(p.q_wall); s.vec(p.q_conv);
  s.vec(p.q_pp); s.vec(p.e_wall); s.vec(p.e_conv); s.vec(p.e_pp);
  s.vec(st.list_offset);
  s.vec(st.list_second);
  s.vec(st.list_reference);
  s.pod(st.list_skin);
  s.pod(st.list_builds);
  s.vec(st.pair_state);
  s.vec(st.wall_state);
  auto& f = st.fluid;
  s.pod(f.active); s.pod(f.drag); s.pod(f.buoyancy); s.pod(f.drag_area); s.pod(f.nusselt);
  s.vec(f.velocity); s.vec(f.temperature); s.vec(f.density); s.vec(f.viscosity);
  s.vec(f.conductivity); s.vec(f.heat_capacity); s.vec(f.voidage);
  auto& e = st.exchange;
  s.pod(e.elapsed); s.vec(e.beta); s.vec(e.beta_v); s.vec(e.buoyancy); s.vec(e.hA);
  s.vec(e.hA_Tp);
  s.vec(st.shells_on);
  s.pod(st.frozen);
  s.vec(st.pair_touching);
  s.vec(st.frozen_pair_conductance);
  s.vec(st.frozen_wall_conductance);
  // Multi-sphere springs, a trailing section (checkpoints written before it end here and
  // mean: none), led by the size of a spring record so that another layout is refused.
  if constexpr (std::is_same_v<Stream, In>) {
    if (s.at_end()) return;
  }
  std::uint32_t record = sizeof(Engine::SubSpring);
  s.pod(record);
  if (record != sizeof(Engine::SubSpring)) {
    throw CheckpointError("checkpoint: its multi-sphere spring records are of " +
                          std::to_string(record) + " bytes, this build's of " +
                          std::to_string(sizeof(Engine::SubSpring)) + "; rerun the case from its start");
  }
  s.vec(st.sub_offset);
  s.vec(st.sub_spring);
  s.vec(st.wall_sub_xi);
}

// The sizes of the raw records (pair and wall contact states) a checkpoint stores byte for
// byte: a build whose records differ refuses the file instead of misreading it.
std::uint32_t record_layout() {
  return static_cast<std::uint32_t>((sizeof(Engine::PairState) << 16) | sizeof(Engine::WallState));
}

}  // namespace

void write_checkpoint(const std::string& path, const Engine::State& state,
                      const CheckpointExtras& extras, const std::string& case_hash) {
  Out out;
  out.bytes().append(kMagic, sizeof(kMagic));
  out.pod(kCheckpointFormat);
  out.pod(record_layout());
  out.str(case_hash);
  out.pod<std::uint64_t>(extras.size());
  for (const auto& [k, v] : extras) {
    out.str(k);
    out.pod(v);
  }
  fields(out, const_cast<Engine::State&>(state));
  const std::uint64_t sum = fnv1a(out.bytes());
  out.pod(sum);
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) {
    throw CheckpointError(fmt::format("cannot create {}: {}", tmp, std::strerror(errno)));
  }
  const std::string& b = out.bytes();
  std::size_t written = 0;
  while (written < b.size()) {
    const ssize_t n = ::write(fd, b.data() + written, b.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string err = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      throw CheckpointError(fmt::format("cannot write {}: {} (the previous checkpoint is kept)",
                                        tmp, err));
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmp.c_str());
    throw CheckpointError(fmt::format("cannot flush {}: {}", tmp, std::strerror(errno)));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    throw CheckpointError(fmt::format("cannot rename {} to {}: {}", tmp, path,
                                      std::strerror(errno)));
  }
}

Engine::State read_checkpoint(const std::string& path, const std::string& case_hash,
                              CheckpointExtras& extras) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw CheckpointError(fmt::format("checkpoint {}: cannot open", path));
  std::ostringstream ss;
  ss << f.rdbuf();
  const std::string bytes = ss.str();
  In in(bytes, path);
  if (bytes.size() < sizeof(kMagic) + 8 || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    in.fail("wrong magic");
  }
  const std::string body = bytes.substr(0, bytes.size() - 8);
  std::uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  if (fnv1a(body) != stored) in.fail("checksum mismatch");
  In reader(body, path);
  char magic[8];
  for (char& c : magic) reader.pod(c);
  std::uint32_t format = 0;
  reader.pod(format);
  if (format != kCheckpointFormat) {
    throw CheckpointError(fmt::format("checkpoint {}: format {} (this build reads {})", path,
                                      format, kCheckpointFormat));
  }
  std::uint32_t layout = 0;
  reader.pod(layout);
  if (layout != record_layout()) {
    throw CheckpointError(fmt::format(
        "checkpoint {}: written by a build whose contact records differ from this one's (layout "
        "{:#x}, this build {:#x}); rerun the case from its start",
        path, layout, record_layout()));
  }
  std::string hash;
  reader.str(hash);
  if (hash != case_hash) {
    throw CheckpointError(fmt::format(
        "checkpoint {} belongs to case {} but this run's case is {}: resume with the same case "
        "and settings", path, hash.substr(0, 12), case_hash.substr(0, 12)));
  }
  std::uint64_t n_extras = 0;
  reader.pod(n_extras);
  extras.clear();
  for (std::uint64_t e = 0; e < n_extras; ++e) {
    std::string key;
    double value = 0.0;
    reader.str(key);
    reader.pod(value);
    extras[key] = value;
  }
  Engine::State state;
  fields(reader, state);
  return state;
}

}  // namespace bedsim::dem
