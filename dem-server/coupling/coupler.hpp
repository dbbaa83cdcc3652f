// Particle <-> cell exchange (MODEL.md Eq. 7, section 6; docs/coupling.md).
//
// Each particle is split into sub-particles (slabs along its axis, Shape::subparticles) whose
// volumes go to the cells holding their centroids (voidage, Eq. 7). The same weights w_ik
// (sub-particle volume fraction of particle i in cell k) are used both ways:
//   - gas at a particle: phi_i = sum_k w_ik phi_k     (velocity, temperature, properties,
//     voidage), the "sub-particle average" (with one sub-particle: the centroid's cell value);
//   - exchange to the gas: particle i's drag coefficient, drag coefficient x velocity,
//     buoyancy and heat coefficients deposited as w_ik times its value into cell k.
// Because sampling and deposition are adjoint, what the gas gains equals what the particles
// lose to round-off: sum_k V_k (K_k u_k - (Kv)_k) = sum_i beta_i (u_i - v_i) and the same for
// heat. Weights are computed once per coupling step, at its start; deposits of that step use
// them too. Deposits run over particles in index order (deterministic).
#pragma once

#include <cstdint>
#include <vector>

#include "coupling/fluid_mesh.hpp"
#include "engine/engine.hpp"

namespace bedsim::dem {

/// Gas state per fluid cell (SI), as received.
struct GasFields {
  const double* velocity = nullptr;  // 3 per cell
  const double* temperature = nullptr;
  const double* density = nullptr;
  const double* viscosity = nullptr;
  const double* conductivity = nullptr;
  const double* heat_capacity = nullptr;
};

/// Exchange fields per fluid cell (per unit cell volume, SI), to be sent.
struct ExchangeFields {
  std::vector<double> voidage;
  std::vector<double> drag_coefficient;           // K, kg/(m^3 s)
  std::vector<double> drag_coefficient_velocity;  // K v, 3 per cell, N/m^3
  std::vector<double> explicit_force;             // -F_b / V, 3 per cell, N/m^3
  std::vector<double> heat_coefficient;           // sum hA / V, W/(m^3 K)
  std::vector<double> heat_coefficient_temperature;  // sum hA T_p / V, W/m^3
  double min_voidage = 1.0;  // smallest cell voidage (1 - solid volume / cell volume)
  std::size_t min_voidage_cell = 0;  // the cell that has it
  void resize(std::size_t cells);
};

struct CouplerStats {
  std::size_t particles_outside = 0;     // particles with no sub-particle in the mesh
  std::size_t subparticles_outside = 0;  // sub-particles whose centroid is outside the mesh
};

class Coupler {
 public:
  Coupler(FluidMesh mesh, const Engine& engine);

  const FluidMesh& mesh() const { return mesh_; }

  /// Maps every particle's sub-particles to cells (weights for this coupling step).
  void map(const Engine& engine);

  /// Sets engine.fluid(): gas state at each particle from the cell fields with the weights.
  /// Particles outside the mesh see no gas (no drag, no convection).
  void gas_to_particles(const GasFields& gas, const std::vector<double>& eps, Engine& engine) const;

  /// Exchange fields (all but the voidage) from the engine's integrals over the coupling step,
  /// divided by their elapsed time and by the cell volumes, with the current weights (those
  /// the gas was sampled with: call before map() moves them).
  void deposit_exchange(const Engine& engine, ExchangeFields& out) const;

  /// Voidage per cell (Eq. 7) from the current weights; out.min_voidage is its minimum. The
  /// solid of a cell is set against the volume of the lattice region that places sub-particles
  /// in it (FluidMesh::voidage_volumes), so that the voidage is the solid fraction of that
  /// region, unbiased where the voxels do not tile the cell; the exchange fields divide by the
  /// cells' own volumes (the gas integrates them over those: conservation).
  void deposit_voidage(const Engine& engine, ExchangeFields& out) const;

  /// The volumes the voidage divides by, per cell.
  const std::vector<double>& voidage_volumes() const { return voidage_volumes_; }

  const CouplerStats& stats() const { return stats_; }

  /// Weights of particle i: cells and fractions (for tests and diagnostics).
  std::size_t weights_begin(std::size_t i) const { return offset_[i]; }
  std::size_t weights_end(std::size_t i) const { return offset_[i + 1]; }
  std::int32_t weight_cell(std::size_t w) const { return cell_[w]; }
  double weight(std::size_t w) const { return weight_[w]; }

 private:
  FluidMesh mesh_;
  std::vector<std::vector<SubParticle>> subparticles_;  // per particle type
  std::vector<std::size_t> offset_;
  std::vector<std::int32_t> cell_;
  std::vector<double> weight_;
  std::vector<double> inside_fraction_;  // sum of weights inside the mesh, per particle
  std::vector<double> voidage_volumes_;  // FluidMesh::voidage_volumes(), per cell
  CouplerStats stats_;
};

}  // namespace bedsim::dem
