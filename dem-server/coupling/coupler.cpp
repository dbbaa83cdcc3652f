#include "coupling/coupler.hpp"

#include <algorithm>
#include <stdexcept>

namespace bedsim::dem {

void ExchangeFields::resize(std::size_t cells) {
  voidage.assign(cells, 1.0);
  drag_coefficient.assign(cells, 0.0);
  drag_coefficient_velocity.assign(3 * cells, 0.0);
  explicit_force.assign(3 * cells, 0.0);
  heat_coefficient.assign(cells, 0.0);
  heat_coefficient_temperature.assign(cells, 0.0);
}

Coupler::Coupler(FluidMesh mesh, const Engine& engine) : mesh_(std::move(mesh)) {
  const std::string problem = mesh_.validate();
  if (!problem.empty()) throw std::invalid_argument("fluid mesh: " + problem);
  voidage_volumes_ = mesh_.voidage_volumes();
  for (const ParticleType& t : engine.types()) {
    subparticles_.push_back(t.shape.subparticles(t.subparticles));
  }
}

void Coupler::map(const Engine& engine) {
  const ParticleArrays& p = engine.particles();
  const std::size_t n = p.size();
  offset_.assign(n + 1, 0);
  cell_.clear();
  weight_.clear();
  inside_fraction_.assign(n, 0.0);
  stats_ = CouplerStats{};
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 axis = p.R[i].col(2);
    double inside = 0.0;
    for (const SubParticle& s : subparticles_[p.type[i]]) {
      const std::int32_t c = mesh_.cell_of(p.x[i] + s.z * axis);
      if (c < 0) {
        ++stats_.subparticles_outside;
        continue;
      }
      cell_.push_back(c);
      weight_.push_back(s.volume_fraction);
      inside += s.volume_fraction;
    }
    offset_[i + 1] = cell_.size();
    inside_fraction_[i] = inside;
    if (inside == 0.0) ++stats_.particles_outside;
  }
}

void Coupler::gas_to_particles(const GasFields& gas, const std::vector<double>& eps,
                               Engine& engine) const {
  FluidForcing& f = engine.fluid();
  const std::size_t n = engine.size();
  f.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double s = inside_fraction_[i];
    Vec3 u = Vec3::Zero();
    double T = 0, rho = 0, mu = 0, k = 0, cp = 0, e = 0;
    if (s > 0.0) {
      for (std::size_t w = offset_[i]; w < offset_[i + 1]; ++w) {
        const std::size_t c = static_cast<std::size_t>(cell_[w]);
        const double a = weight_[w] / s;
        u += a * Vec3(gas.velocity[3 * c], gas.velocity[3 * c + 1], gas.velocity[3 * c + 2]);
        T += a * gas.temperature[c];
        rho += a * gas.density[c];
        mu += a * gas.viscosity[c];
        k += a * gas.conductivity[c];
        cp += a * gas.heat_capacity[c];
        e += a * eps[c];
      }
    }
    f.velocity[i] = u;
    f.temperature[i] = T;
    f.density[i] = rho;
    f.viscosity[i] = mu;
    f.conductivity[i] = k;
    f.heat_capacity[i] = cp;
    f.voidage[i] = e;
  }
}

void Coupler::deposit_exchange(const Engine& engine, ExchangeFields& out) const {
  const std::size_t cells = mesh_.cell_count;
  out.resize(cells);
  const ExchangeIntegrals& x = engine.exchange();
  const std::size_t n = engine.size();
  if (!(x.elapsed > 0.0) || x.beta.size() != n) return;
  const double inv_t = 1.0 / x.elapsed;
  for (std::size_t i = 0; i < n; ++i) {
    const double s = inside_fraction_[i];
    if (s == 0.0) continue;
    for (std::size_t w = offset_[i]; w < offset_[i + 1]; ++w) {
      const std::size_t c = static_cast<std::size_t>(cell_[w]);
      const double a = weight_[w] / s * inv_t;
      out.drag_coefficient[c] += a * x.beta[i];
      for (int d = 0; d < 3; ++d) {
        out.drag_coefficient_velocity[3 * c + d] += a * x.beta_v[i][d];
        out.explicit_force[3 * c + d] -= a * x.buoyancy[i][d];
      }
      out.heat_coefficient[c] += a * x.hA[i];
      out.heat_coefficient_temperature[c] += a * x.hA_Tp[i];
    }
  }
  for (std::size_t c = 0; c < cells; ++c) {
    const double inv_v = 1.0 / mesh_.volumes[c];
    out.drag_coefficient[c] *= inv_v;
    out.heat_coefficient[c] *= inv_v;
    out.heat_coefficient_temperature[c] *= inv_v;
    for (int d = 0; d < 3; ++d) {
      out.drag_coefficient_velocity[3 * c + d] *= inv_v;
      out.explicit_force[3 * c + d] *= inv_v;
    }
  }
}

void Coupler::deposit_voidage(const Engine& engine, ExchangeFields& out) const {
  const std::size_t cells = mesh_.cell_count;
  std::vector<double> solid(cells, 0.0);
  const ParticleArrays& p = engine.particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double volume = engine.types()[p.type[i]].shape.volume();
    for (std::size_t w = offset_[i]; w < offset_[i + 1]; ++w) {
      solid[static_cast<std::size_t>(cell_[w])] += weight_[w] * volume;
    }
  }
  out.voidage.resize(cells);
  out.min_voidage = 1.0;
  out.min_voidage_cell = 0;
  for (std::size_t c = 0; c < cells; ++c) {
    out.voidage[c] = 1.0 - solid[c] / voidage_volumes_[c];
    if (out.voidage[c] < out.min_voidage) {
      out.min_voidage = out.voidage[c];
      out.min_voidage_cell = c;
    }
  }
}

}  // namespace bedsim::dem
