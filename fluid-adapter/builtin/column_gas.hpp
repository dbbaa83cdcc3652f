// The built-in gas model: every (i, j) column of a structured box grid is an independent 1-D
// plug flow in +z (docs/fluid-builtin.md has the equations, the assumptions and where they
// stop holding).
//
//   mass      G = rho(T_in, p0) U_in, constant along the column (quasi-steady, low Mach);
//             u_k = G / (eps_k rho_k), interstitial, axial
//   momentum  0 = -dp/dz + eps rho g_z + F_z,  F_z = -Kd u + KdU_z + Fexp_z  ("model B",
//             steady, no gas inertia or viscous stress), outlet face at gauge p = 0
//   energy    eps rho cp (T^{n+1} - T^n)/dt + d(G h)/dz = Q - H T^{n+1}, implicit, upwind in
//             z, no gas conduction; h linearised about T^n so the same face flux leaves one
//             cell and enters the next: the discrete balance closes to round-off
//
// Step 0 is the initial state (the temperature of the case, the velocity and pressure of the
// first exchange fields): no time step is taken, as bedsimFoam and the prescribed backend do.
// Every later step k advances the temperature over dt = t_k - t_{k-1} with the exchange fields
// of step k, then evaluates the velocity and pressure with the new temperature.
//
// Plain data: fields as arrays over the cells (cell i + nx (j + ny k), the lattice's order),
// one bottom-to-top sweep per column, no allocation per step.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "builtin/builtin_settings.hpp"

namespace bedsim::fluid {

/// Sensible enthalpy of air, h(T) = int_298.15^T c_p dT (J/kg), the exact integral of the
/// MODEL.md section 4 polynomial (common/gas_properties.hpp). [in] T (K).
double air_enthalpy(double T);

/// Reference temperature of the enthalpy, K (as bedsimFoam's).
inline constexpr double kEnthalpyReference = 298.15;

/// The exchange fields of one step (proto ParticleToFluid), as views; an empty view (nullptr)
/// stands for its default: voidage 1, every other field 0.
struct Exchange {
  const double* voidage = nullptr;                       // 1 per cell, -
  const double* drag_coefficient = nullptr;              // Kd, 1 per cell, kg/(m^3 s)
  const double* drag_coefficient_velocity = nullptr;     // KdU, 3 per cell, N/m^3
  const double* explicit_force = nullptr;                // Fexp, 3 per cell, N/m^3
  const double* heat_coefficient = nullptr;              // H, 1 per cell, W/(m^3 K)
  const double* heat_coefficient_temperature = nullptr;  // Q, 1 per cell, W/m^3
};

/// The scalars reported with every step (names as bedsimFoam's stepDiagnostics), SI.
struct StepDiagnostics {
  double dp_inlet_outlet =
      0.0;                     // Pa: area-mean p(inlet face) - p(outlet face), hydrostatic included
  double mass_flow_in = 0.0;   // kg/s
  double mass_flow_out = 0.0;  // kg/s (equal: the gas stores no mass in this model)
  double H_in = 0.0;           // W, enthalpy flow in, h from 298.15 K
  double H_out = 0.0;          // W, enthalpy flow out (the scheme's outlet face flux)
  double T_in = 0.0;           // K, mass-flow weighted
  double T_out = 0.0;          // K, mass-flow weighted over the top cells
  double Q_particles = 0.0;    // W, heat the gas takes up, sum (Q - H T) V
  double storage_rate = 0.0;   // W, sum eps rho cp (T^{n+1} - T^n) V / dt; 0 at step 0
  double courant_max = 0.0;    // -, largest u dt / dz; 0 at step 0
  double T_gas = 0.0;          // K, volume-mean gas temperature
};

/// What the gas has exchanged since the start (s, J): sums of rate x dt over the steps.
struct Totals {
  double energy_in = 0.0;      // J, int H_in dt
  double energy_out = 0.0;     // J, int H_out dt
  double heat_gain = 0.0;      // J, int Q_particles dt
  double energy_stored = 0.0;  // J, int storage_rate dt
};

class ColumnGas {
 public:
  explicit ColumnGas(const BuiltinSettings& settings);

  const BuiltinSettings& settings() const { return s_; }
  std::size_t cell_count() const { return n_; }
  double cell_volume() const { return volume_; }

  /// Evaluates step `step` at `time` with the exchange fields `x`: step 0 (before any step)
  /// sets the initial state, a later one advances the temperature over time - last_time().
  /// [in] x: the fields, each valid for cell_count() (x3 for vectors) values or nullptr.
  /// The caller has checked the step order, the time and the ranges of the fields.
  /// Throws std::runtime_error if the solution is not finite (inputs out of any sense).
  void advance(std::uint64_t step, double time, const Exchange& x);

  bool started() const { return started_; }
  std::uint64_t last_step() const { return step_; }
  double last_time() const { return time_; }

  // The state of the last step, per cell.
  const std::vector<double>& temperature() const { return T_; }  // K
  const std::vector<double>& velocity_z() const { return u_; }   // m/s, interstitial
  const std::vector<double>& pressure() const { return p_; }     // Pa, gauge, cell centre
  const std::vector<double>& pressure_gradient_z() const { return dpdz_; }  // Pa/m
  const std::vector<double>& voidage() const { return eps_; }               // -
  const StepDiagnostics& diagnostics() const { return diag_; }
  const Totals& totals() const { return totals_; }

  /// Writes the state (temperature field, step, time, totals, last diagnostics) to `path`
  /// atomically: a temporary file, fsync, rename, fsync of the directory. Throws
  /// std::runtime_error naming the file.
  void write_state(const std::string& path) const;
  /// Reads a state written by write_state for the same grid; throws std::runtime_error naming
  /// the file and what is wrong. Velocity and pressure follow at the next step.
  void read_state(const std::string& path);

 private:
  void evaluate_flow(const Exchange& x);

  BuiltinSettings s_;
  int nx_, ny_, nz_;
  std::size_t n_, columns_;
  double dz_, area_, volume_;  // m, m^2 (one column's cross-section), m^3
  double G_;                   // superficial mass flux, kg/(m^2 s)
  double h_in_;                // J/kg, enthalpy of the inlet gas

  bool started_ = false;
  std::uint64_t step_ = 0;
  double time_ = 0.0;
  std::vector<double> T_, u_, p_, dpdz_, eps_;
  StepDiagnostics diag_;
  Totals totals_;
};

}  // namespace bedsim::fluid
