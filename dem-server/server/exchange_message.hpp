// The coupling step's messages on the DEM side: the gas fields of a FluidToParticle as the
// coupler reads them, and the exchange fields written into a ParticleToFluid. Used by
// bedsim-dem (server/dem_server.cpp) and by the coupling benchmark, which times exactly this.
#pragma once

#include <algorithm>
#include <vector>

#include "bedsim/wire/message.hpp"
#include "coupling/coupler.hpp"

namespace bedsim::dem {

/// Views of the arrays of `m` (valid while m lives; lengths checked by wire::check_arrays).
inline GasFields gas_fields(const wire::pb::FluidToParticle& m) {
  GasFields g;
  g.velocity = m.velocity().data();
  g.temperature = m.temperature().data();
  g.density = m.density().data();
  g.viscosity = m.viscosity().data();
  g.conductivity = m.conductivity().data();
  g.heat_capacity = m.heat_capacity().data();
  return g;
}

/// Copies the exchange fields (voidage, drag, heat) into `p`, reusing its arrays' storage.
inline void write_exchange(const ExchangeFields& f, wire::pb::ParticleToFluid& p) {
  auto put = [](google::protobuf::RepeatedField<double>* dst, const std::vector<double>& src) {
    dst->Resize(static_cast<int>(src.size()), 0.0);
    std::copy(src.begin(), src.end(), dst->mutable_data());
  };
  put(p.mutable_voidage(), f.voidage);
  put(p.mutable_drag_coefficient(), f.drag_coefficient);
  put(p.mutable_drag_coefficient_velocity(), f.drag_coefficient_velocity);
  put(p.mutable_explicit_force(), f.explicit_force);
  put(p.mutable_heat_coefficient(), f.heat_coefficient);
  put(p.mutable_heat_coefficient_temperature(), f.heat_coefficient_temperature);
}

}  // namespace bedsim::dem
