// The stand-in exchange of the integration tests, shared by the test process and
// wire_test_peer: deterministic step content, and the FluidToParticle that the echoing fluid
// answers, a fixed function of the ParticleToFluid it received, so that a test checks what
// travelled in both directions against a value computed without the wire.
#pragma once

#include <cstdint>
#include <cstring>
#include <random>
#include <string>

#include "bedsim/wire/message.hpp"

namespace bedsim::wire::echo {

/// Step k of a deterministic exchange: 1..2000 cells, finite values in [-1e3, 1e3), the
/// explicit force left empty on every third step, two diagnostics.
inline void make_step(std::uint64_t seed, std::uint64_t k, pb::ParticleToFluid& out) {
  std::mt19937_64 engine(seed * 0x9E3779B97F4A7C15ull + k);
  std::uniform_real_distribution<double> value(-1e3, 1e3);
  const int n = 1 + static_cast<int>((k * 7919 + seed) % 2000);
  out.Clear();
  out.set_step(k);
  out.set_time(1e-4 * static_cast<double>(k));
  const auto fill = [&](google::protobuf::RepeatedField<double>* field, int count) {
    field->Resize(count, 0.0);
    for (double& v : *field) v = value(engine);
  };
  fill(out.mutable_voidage(), n);
  fill(out.mutable_drag_coefficient(), n);
  fill(out.mutable_drag_coefficient_velocity(), 3 * n);
  if (k % 3 != 0) fill(out.mutable_explicit_force(), 3 * n);
  fill(out.mutable_heat_coefficient(), n);
  fill(out.mutable_heat_coefficient_temperature(), n);
  (*out.mutable_diagnostics())["particles"] = value(engine);
  (*out.mutable_diagnostics())["kinetic_energy"] = value(engine);
}

/// The echoing fluid's answer to `in`: each array an elementwise function of one array
/// received, so a value lost or moved in either direction changes the answer.
inline void answer(const pb::ParticleToFluid& in, pb::FluidToParticle& out) {
  out.Clear();
  out.set_step(in.step());
  out.set_time(in.time() + 0.5);
  const auto map = [](const google::protobuf::RepeatedField<double>& from,
                      google::protobuf::RepeatedField<double>* to, double a, double b) {
    to->Resize(from.size(), 0.0);
    for (int i = 0; i < from.size(); ++i) to->Set(i, a * from.Get(i) + b);
  };
  map(in.drag_coefficient_velocity(), out.mutable_velocity(), 2.0, 1.0);
  map(in.heat_coefficient_temperature(), out.mutable_temperature(), 1.0, 300.0);
  map(in.drag_coefficient(), out.mutable_density(), 0.5, 0.0);
  map(in.heat_coefficient(), out.mutable_viscosity(), 1.0, -1.0);
  map(in.voidage(), out.mutable_conductivity(), -3.0, 0.25);
  map(in.voidage(), out.mutable_heat_capacity(), 7.0, 1000.0);
  map(in.explicit_force(), out.mutable_pressure_gradient(), -1.0, 0.0);
  for (const auto& [key, value] : in.diagnostics()) {
    (*out.mutable_diagnostics())["echo." + key] = value;
  }
  (*out.mutable_diagnostics())["cells"] = static_cast<double>(in.voidage_size());
}

/// Compares two FluidToParticle bit for bit; on a difference says where in `why`.
inline bool same(const pb::FluidToParticle& a, const pb::FluidToParticle& b, std::string& why) {
  const auto field = [&why](const char* name, const google::protobuf::RepeatedField<double>& x,
                            const google::protobuf::RepeatedField<double>& y) {
    if (x.size() != y.size()) {
      why = std::string(name) + " holds " + std::to_string(x.size()) + " values, expected " +
            std::to_string(y.size());
      return false;
    }
    for (int i = 0; i < x.size(); ++i) {
      const double u = x.Get(i), v = y.Get(i);
      if (std::memcmp(&u, &v, sizeof u) != 0) {
        why = std::string(name) + "[" + std::to_string(i) + "] is " + std::to_string(u) +
              ", expected " + std::to_string(v);
        return false;
      }
    }
    return true;
  };
  if (a.step() != b.step()) {
    why = "step " + std::to_string(a.step()) + ", expected " + std::to_string(b.step());
    return false;
  }
  const double ta = a.time(), tb = b.time();
  if (std::memcmp(&ta, &tb, sizeof ta) != 0) {
    why = "time differs";
    return false;
  }
  if (!field("velocity", a.velocity(), b.velocity()) ||
      !field("temperature", a.temperature(), b.temperature()) ||
      !field("density", a.density(), b.density()) ||
      !field("viscosity", a.viscosity(), b.viscosity()) ||
      !field("conductivity", a.conductivity(), b.conductivity()) ||
      !field("heat_capacity", a.heat_capacity(), b.heat_capacity()) ||
      !field("pressure_gradient", a.pressure_gradient(), b.pressure_gradient())) {
    return false;
  }
  if (a.diagnostics().size() != b.diagnostics().size()) {
    why = "diagnostics count differs";
    return false;
  }
  for (const auto& [key, value] : b.diagnostics()) {
    const auto found = a.diagnostics().find(key);
    if (found == a.diagnostics().end() || std::memcmp(&found->second, &value, sizeof value) != 0) {
      why = "diagnostic '" + key + "' differs";
      return false;
    }
  }
  return true;
}

}  // namespace bedsim::wire::echo
