// Shared by the wire's tests: random message content and exact (bitwise) comparisons.
#pragma once

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <random>
#include <stdlib.h>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "bedsim/wire/view.hpp"

namespace bedsim::wire::testing {

/// Deterministic random content; doubles are arbitrary bit patterns (NaNs, infinities and
/// subnormals included), since the wire must carry every double bit for bit.
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  std::uint64_t bits() { return engine_(); }
  double any_double() {
    const std::uint64_t b = engine_();
    double d = 0.0;
    std::memcpy(&d, &b, sizeof d);
    return d;
  }
  std::vector<double> doubles(std::size_t n) {
    std::vector<double> v(n);
    for (double& d : v) d = any_double();
    return v;
  }
  std::uint64_t below(std::uint64_t n) { return engine_() % n; }
  std::string text(std::size_t max_size) {
    std::string s(below(max_size + 1), '\0');
    for (char& c : s) c = static_cast<char>(' ' + below(95));
    return s;
  }
  std::map<std::string, double> diagnostics(std::size_t count) {
    std::map<std::string, double> m;
    for (std::size_t i = 0; i < count; ++i) m["d" + std::to_string(i) + text(12)] = any_double();
    return m;
  }

 private:
  std::mt19937_64 engine_;
};

/// Two doubles with the same bits (NaN payloads and signed zeros included).
inline bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

/// Every value of a repeated field against the expected values, bit for bit.
template <typename Repeated, typename T>
::testing::AssertionResult same_bits(const Repeated& actual, const std::vector<T>& expected) {
  if (static_cast<std::size_t>(actual.size()) != expected.size()) {
    return ::testing::AssertionFailure()
           << "holds " << actual.size() << " values, expected " << expected.size();
  }
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const T a = actual.Get(static_cast<int>(i));
    if (std::memcmp(&a, &expected[i], sizeof(T)) != 0) {
      return ::testing::AssertionFailure()
             << "value " << i << " is " << a << ", expected " << expected[i];
    }
  }
  return ::testing::AssertionSuccess();
}

template <typename Map>
::testing::AssertionResult same_map(const Map& actual,
                                    const std::map<std::string, double>& expected) {
  if (actual.size() != expected.size()) {
    return ::testing::AssertionFailure()
           << "holds " << actual.size() << " entries, expected " << expected.size();
  }
  for (const auto& [key, value] : expected) {
    const auto found = actual.find(key);
    if (found == actual.end()) return ::testing::AssertionFailure() << "lacks '" << key << "'";
    if (std::memcmp(&found->second, &value, sizeof value) != 0) {
      return ::testing::AssertionFailure() << "'" << key << "' differs";
    }
  }
  return ::testing::AssertionSuccess();
}

template <typename T>
void assign(google::protobuf::RepeatedField<T>* field, const std::vector<T>& values) {
  field->Assign(values.begin(), values.end());
}

template <typename Map>
void assign(Map* field, const std::map<std::string, double>& values) {
  field->clear();
  for (const auto& [key, value] : values) (*field)[key] = value;
}

/// A ParticleToFluid for `n` cells, kept beside its message as the independent expectation.
struct StepToFluid {
  std::uint64_t step = 0;
  double time = 0;
  std::vector<double> voidage, drag_coefficient, drag_coefficient_velocity, explicit_force,
      heat_coefficient, heat_coefficient_temperature;
  std::map<std::string, double> diagnostics;

  static StepToFluid random(Random& rng, std::size_t n, bool with_explicit_force) {
    StepToFluid s;
    s.step = rng.bits();
    s.time = rng.any_double();
    s.voidage = rng.doubles(n);
    s.drag_coefficient = rng.doubles(n);
    s.drag_coefficient_velocity = rng.doubles(3 * n);
    if (with_explicit_force) s.explicit_force = rng.doubles(3 * n);
    s.heat_coefficient = rng.doubles(n);
    s.heat_coefficient_temperature = rng.doubles(n);
    s.diagnostics = rng.diagnostics(rng.below(6));
    return s;
  }
  void fill(pb::ParticleToFluid& m) const {
    m.set_step(step);
    m.set_time(time);
    assign(m.mutable_voidage(), voidage);
    assign(m.mutable_drag_coefficient(), drag_coefficient);
    assign(m.mutable_drag_coefficient_velocity(), drag_coefficient_velocity);
    assign(m.mutable_explicit_force(), explicit_force);
    assign(m.mutable_heat_coefficient(), heat_coefficient);
    assign(m.mutable_heat_coefficient_temperature(), heat_coefficient_temperature);
    assign(m.mutable_diagnostics(), diagnostics);
  }
  void expect_in(const pb::ParticleToFluid& m) const {
    EXPECT_EQ(m.step(), step);
    EXPECT_TRUE(same_bits(m.time(), time));
    EXPECT_TRUE(same_bits(m.voidage(), voidage)) << "voidage";
    EXPECT_TRUE(same_bits(m.drag_coefficient(), drag_coefficient)) << "drag_coefficient";
    EXPECT_TRUE(same_bits(m.drag_coefficient_velocity(), drag_coefficient_velocity))
        << "drag_coefficient_velocity";
    EXPECT_TRUE(same_bits(m.explicit_force(), explicit_force)) << "explicit_force";
    EXPECT_TRUE(same_bits(m.heat_coefficient(), heat_coefficient)) << "heat_coefficient";
    EXPECT_TRUE(same_bits(m.heat_coefficient_temperature(), heat_coefficient_temperature))
        << "heat_coefficient_temperature";
    EXPECT_TRUE(same_map(m.diagnostics(), diagnostics)) << "diagnostics";
  }
  /// The same through a view: the arrays where they lie, everything else in its envelope,
  /// whose own arrays stay empty (nothing copied).
  void expect_in(const EnvelopeView& v) const {
    using M = pb::ParticleToFluid;
    ASSERT_TRUE(v.envelope().has_particle_to_fluid());
    const M& m = v.envelope().particle_to_fluid();
    EXPECT_EQ(m.step(), step);
    EXPECT_TRUE(same_bits(m.time(), time));
    EXPECT_TRUE(same_bits(v.array(M::kVoidageFieldNumber), voidage)) << "voidage";
    EXPECT_TRUE(same_bits(v.array(M::kDragCoefficientFieldNumber), drag_coefficient));
    EXPECT_TRUE(
        same_bits(v.array(M::kDragCoefficientVelocityFieldNumber), drag_coefficient_velocity));
    EXPECT_TRUE(same_bits(v.array(M::kExplicitForceFieldNumber), explicit_force));
    EXPECT_TRUE(same_bits(v.array(M::kHeatCoefficientFieldNumber), heat_coefficient));
    EXPECT_TRUE(same_bits(v.array(M::kHeatCoefficientTemperatureFieldNumber),
                          heat_coefficient_temperature));
    EXPECT_TRUE(same_map(m.diagnostics(), diagnostics)) << "diagnostics";
    EXPECT_EQ(m.voidage_size() + m.drag_coefficient_size() + m.drag_coefficient_velocity_size() +
                  m.explicit_force_size() + m.heat_coefficient_size() +
                  m.heat_coefficient_temperature_size(),
              0);
  }
};

/// A FluidToParticle for `n` cells beside its expectation.
struct StepToParticles {
  std::uint64_t step = 0;
  double time = 0;
  std::vector<double> velocity, temperature, density, viscosity, conductivity, heat_capacity,
      pressure_gradient;
  std::map<std::string, double> diagnostics;

  static StepToParticles random(Random& rng, std::size_t n, bool with_pressure_gradient) {
    StepToParticles s;
    s.step = rng.bits();
    s.time = rng.any_double();
    s.velocity = rng.doubles(3 * n);
    s.temperature = rng.doubles(n);
    s.density = rng.doubles(n);
    s.viscosity = rng.doubles(n);
    s.conductivity = rng.doubles(n);
    s.heat_capacity = rng.doubles(n);
    if (with_pressure_gradient) s.pressure_gradient = rng.doubles(3 * n);
    s.diagnostics = rng.diagnostics(rng.below(6));
    return s;
  }
  void fill(pb::FluidToParticle& m) const {
    m.set_step(step);
    m.set_time(time);
    assign(m.mutable_velocity(), velocity);
    assign(m.mutable_temperature(), temperature);
    assign(m.mutable_density(), density);
    assign(m.mutable_viscosity(), viscosity);
    assign(m.mutable_conductivity(), conductivity);
    assign(m.mutable_heat_capacity(), heat_capacity);
    assign(m.mutable_pressure_gradient(), pressure_gradient);
    assign(m.mutable_diagnostics(), diagnostics);
  }
  void expect_in(const pb::FluidToParticle& m) const {
    EXPECT_EQ(m.step(), step);
    EXPECT_TRUE(same_bits(m.time(), time));
    EXPECT_TRUE(same_bits(m.velocity(), velocity)) << "velocity";
    EXPECT_TRUE(same_bits(m.temperature(), temperature)) << "temperature";
    EXPECT_TRUE(same_bits(m.density(), density)) << "density";
    EXPECT_TRUE(same_bits(m.viscosity(), viscosity)) << "viscosity";
    EXPECT_TRUE(same_bits(m.conductivity(), conductivity)) << "conductivity";
    EXPECT_TRUE(same_bits(m.heat_capacity(), heat_capacity)) << "heat_capacity";
    EXPECT_TRUE(same_bits(m.pressure_gradient(), pressure_gradient)) << "pressure_gradient";
    EXPECT_TRUE(same_map(m.diagnostics(), diagnostics)) << "diagnostics";
  }
  /// The same through a view (as StepToFluid's).
  void expect_in(const EnvelopeView& v) const {
    using M = pb::FluidToParticle;
    ASSERT_TRUE(v.envelope().has_fluid_to_particle());
    const M& m = v.envelope().fluid_to_particle();
    EXPECT_EQ(m.step(), step);
    EXPECT_TRUE(same_bits(m.time(), time));
    EXPECT_TRUE(same_bits(v.array(M::kVelocityFieldNumber), velocity)) << "velocity";
    EXPECT_TRUE(same_bits(v.array(M::kTemperatureFieldNumber), temperature));
    EXPECT_TRUE(same_bits(v.array(M::kDensityFieldNumber), density));
    EXPECT_TRUE(same_bits(v.array(M::kViscosityFieldNumber), viscosity));
    EXPECT_TRUE(same_bits(v.array(M::kConductivityFieldNumber), conductivity));
    EXPECT_TRUE(same_bits(v.array(M::kHeatCapacityFieldNumber), heat_capacity));
    EXPECT_TRUE(same_bits(v.array(M::kPressureGradientFieldNumber), pressure_gradient));
    EXPECT_TRUE(same_map(m.diagnostics(), diagnostics)) << "diagnostics";
    EXPECT_EQ(m.velocity_size() + m.temperature_size() + m.density_size() + m.viscosity_size() +
                  m.conductivity_size() + m.heat_capacity_size() + m.pressure_gradient_size(),
              0);
  }
};

/// A MeshDescription for `n` cells with a lattice of about n voxels.
struct Mesh {
  std::uint64_t cell_count = 0;
  std::vector<double> centres, volumes, bounds_min, bounds_max, gravity, origin, spacing;
  std::vector<std::uint32_t> dimensions;
  std::vector<std::int32_t> cell;
  struct PatchValues {
    std::string name, kind;
    double area;
    std::uint64_t face_count;
  };
  std::vector<PatchValues> patches;

  static Mesh random(Random& rng, std::size_t n) {
    Mesh s;
    s.cell_count = n;
    s.centres = rng.doubles(3 * n);
    s.volumes = rng.doubles(n);
    s.bounds_min = rng.doubles(3);
    s.bounds_max = rng.doubles(3);
    s.gravity = rng.doubles(3);
    s.origin = rng.doubles(3);
    s.spacing = rng.doubles(3);
    const auto nx = static_cast<std::uint32_t>(1 + rng.below(100));
    const auto ny = static_cast<std::uint32_t>(1 + rng.below(100));
    const auto nz = static_cast<std::uint32_t>(1 + n / (std::size_t{nx} * ny));
    s.dimensions = {nx, ny, nz};
    s.cell.resize(std::size_t{nx} * ny * nz);
    for (std::int32_t& c : s.cell) {
      c = n == 0 ? -1 : static_cast<std::int32_t>(rng.below(n + 1)) - 1;
    }
    for (std::uint64_t i = 0, count = rng.below(5); i < count; ++i) {
      s.patches.push_back({rng.text(20), rng.text(8), rng.any_double(), rng.bits()});
    }
    return s;
  }
  void fill(pb::MeshDescription& m) const {
    m.set_cell_count(cell_count);
    assign(m.mutable_centres(), centres);
    assign(m.mutable_volumes(), volumes);
    assign(m.mutable_bounds_min(), bounds_min);
    assign(m.mutable_bounds_max(), bounds_max);
    assign(m.mutable_gravity(), gravity);
    pb::Lattice& l = *m.mutable_lattice();
    assign(l.mutable_origin(), origin);
    assign(l.mutable_spacing(), spacing);
    assign(l.mutable_dimensions(), dimensions);
    assign(l.mutable_cell(), cell);
    m.clear_patches();
    for (const PatchValues& p : patches) {
      pb::Patch& patch = *m.add_patches();
      patch.set_name(p.name);
      patch.set_kind(p.kind);
      patch.set_area(p.area);
      patch.set_face_count(p.face_count);
    }
  }
  void expect_in(const pb::MeshDescription& m) const {
    EXPECT_EQ(m.cell_count(), cell_count);
    EXPECT_TRUE(same_bits(m.centres(), centres)) << "centres";
    EXPECT_TRUE(same_bits(m.volumes(), volumes)) << "volumes";
    EXPECT_TRUE(same_bits(m.bounds_min(), bounds_min)) << "bounds_min";
    EXPECT_TRUE(same_bits(m.bounds_max(), bounds_max)) << "bounds_max";
    EXPECT_TRUE(same_bits(m.gravity(), gravity)) << "gravity";
    EXPECT_TRUE(same_bits(m.lattice().origin(), origin)) << "lattice.origin";
    EXPECT_TRUE(same_bits(m.lattice().spacing(), spacing)) << "lattice.spacing";
    EXPECT_TRUE(same_bits(m.lattice().dimensions(), dimensions)) << "lattice.dimensions";
    EXPECT_TRUE(same_bits(m.lattice().cell(), cell)) << "lattice.cell";
    ASSERT_EQ(static_cast<std::size_t>(m.patches_size()), patches.size());
    for (std::size_t i = 0; i < patches.size(); ++i) {
      const pb::Patch& p = m.patches(static_cast<int>(i));
      EXPECT_EQ(p.name(), patches[i].name);
      EXPECT_EQ(p.kind(), patches[i].kind);
      EXPECT_TRUE(same_bits(p.area(), patches[i].area));
      EXPECT_EQ(p.face_count(), patches[i].face_count);
    }
  }
};

/// Channel options with messages through shared memory.
inline ChannelOptions with_shared_memory() {
  ChannelOptions o;
  o.shared_memory = true;
  return o;
}

/// The Hello a peer sends first, naming `program`.
inline void send_hello(Peer& peer, const std::string& program,
                       const std::string& case_hash = "case") {
  pb::Envelope e;
  fill_hello(*e.mutable_hello(), peer.role(), program, case_hash);
  peer.send(e, pb::ROLE_ORCHESTRATOR);
}

/// A fresh private directory under /tmp (mode 0700, as mkdtemp creates it), removed with
/// everything in it at the end of the test. Short, so ipc paths stay far below 107 bytes.
class TempDir {
 public:
  TempDir() {
    char pattern[] = "/tmp/bedsim-wire-XXXXXX";
    const char* made = ::mkdtemp(pattern);
    EXPECT_NE(made, nullptr);
    path_ = made != nullptr ? made : "";
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// A test parameter "ipc", "tcp", "ipc_shm" or "tcp_shm": the transport, and whether the
/// peers send through shared memory. With shared memory, BEDSIM_SHARED_MEMORY=1 is set for the
/// scope, so that this process's Peers and the processes it starts use it; the variable is
/// removed again at the end.
class TransportParam {
 public:
  explicit TransportParam(const std::string& param)
      : transport_(param.substr(0, param.find('_'))),
        shared_(param.find("_shm") != std::string::npos) {
    if (shared_) ::setenv("BEDSIM_SHARED_MEMORY", "1", 1);
  }
  ~TransportParam() {
    if (shared_) ::unsetenv("BEDSIM_SHARED_MEMORY");
  }
  TransportParam(const TransportParam&) = delete;
  TransportParam& operator=(const TransportParam&) = delete;
  const std::string& transport() const { return transport_; }
  bool shared() const { return shared_; }

 private:
  std::string transport_;
  bool shared_;
};

/// Serializes an envelope the way a sender does.
inline std::string serialize(const pb::Envelope& envelope) {
  std::string bytes;
  EXPECT_TRUE(envelope.SerializeToString(&bytes));
  return bytes;
}

/// A valid envelope header (what Peer::send stamps).
inline void stamp_header(pb::Envelope& e, pb::Role sender, pb::Role receiver,
                         std::uint64_t sequence) {
  e.set_protocol_version(kProtocolVersion);
  e.set_sender(sender);
  e.set_receiver(receiver);
  e.set_sequence(sequence);
}

}  // namespace bedsim::wire::testing
