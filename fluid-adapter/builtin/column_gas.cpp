#include "builtin/column_gas.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <unistd.h>

#include <fmt/format.h>

#include "common/gas_properties.hpp"

namespace bedsim::fluid {

namespace {

// The antiderivative of c_p,f of MODEL.md section 4 (common/gas_properties.hpp):
// c_p = c0 + c1 T + c2 T^2 + c3 T^3 + c4 T^4  ->  P(T) = c0 T + c1 T^2/2 + ... + c4 T^5/5.
double cp_antiderivative(double T) {
  constexpr double c0 = 1002.47, c1 = 0.0483, c2 = 4.49e-4, c3 = -3.18e-7, c4 = 6.53e-11;
  return T * (c0 + T * (c1 / 2.0 + T * (c2 / 3.0 + T * (c3 / 4.0 + T * (c4 / 5.0)))));
}

const char* const kStateMagic = "bedsim-fluid-state 1";

}  // namespace

double air_enthalpy(double T) {
  return cp_antiderivative(T) - cp_antiderivative(kEnthalpyReference);
}

ColumnGas::ColumnGas(const BuiltinSettings& settings)
    : s_(settings),
      nx_(settings.cells[0]),
      ny_(settings.cells[1]),
      nz_(settings.cells[2]),
      n_(settings.cell_count()),
      columns_(static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_)),
      dz_(settings.spacing(2)),
      area_(settings.spacing(0) * settings.spacing(1)),
      volume_(area_ * dz_),
      G_(ideal_gas_density(settings.pressure, settings.inlet_temperature) *
         settings.inlet_velocity),
      h_in_(air_enthalpy(settings.inlet_temperature)),
      T_(n_, settings.initial_temperature),
      u_(n_, 0.0),
      p_(n_, 0.0),
      dpdz_(n_, 0.0),
      eps_(n_, 1.0) {}

void ColumnGas::advance(std::uint64_t step, double time, const Exchange& x) {
  const bool time_step = started_;
  const double dt = time_step ? time - time_ : 0.0;
  for (std::size_t c = 0; c < n_; ++c) eps_[c] = x.voidage ? x.voidage[c] : 1.0;

  double storage = 0.0;         // W, the gas's enthalpy storage rate
  double q_particles = 0.0;     // W, heat taken up from the particles
  double h_out = 0.0;           // W, enthalpy flow through the outlet faces
  double T_out = 0.0;           // K kg/s, mass-flow weighted outlet temperature (summed)
  const double F = G_ * area_;  // mass flow of one column, kg/s
  for (std::size_t col = 0; col < columns_; ++col) {
    // The enthalpy flux through the face below the cell (per unit mass flow): the inlet's,
    // then the one the cell below sends up.
    double h_face = h_in_;
    for (int k = 0; k < nz_; ++k) {
      const std::size_t c = col + columns_ * static_cast<std::size_t>(k);
      const double H = x.heat_coefficient ? x.heat_coefficient[c] : 0.0;
      const double Q = x.heat_coefficient_temperature ? x.heat_coefficient_temperature[c] : 0.0;
      if (time_step) {
        // Implicit Euler, upwind: a (T - Tn) + F (h_up(T) - h_face) = (Q - H T) V with the
        // upwind face enthalpy h_up(T) = h(Tn) + cp(Tn) (T - Tn), linear in T.
        const double Tn = T_[c];
        const double cpn = air_heat_capacity(Tn);
        const double hn = air_enthalpy(Tn);
        const double a = eps_[c] * ideal_gas_density(s_.pressure, Tn) * cpn * volume_ / dt;
        const double T =
            (a * Tn + F * (h_face - hn + cpn * Tn) + Q * volume_) / (a + F * cpn + H * volume_);
        if (!std::isfinite(T) || !(T > 0.0)) {
          throw std::runtime_error(fmt::format(
              "the gas temperature of cell {} at step {} is {} K (voidage {}, heat coefficient "
              "{} W/(m^3 K), heat source {} W/m^3, dt {} s): the exchange fields are out of range",
              c, step, T, eps_[c], H, Q, dt));
        }
        T_[c] = T;
        h_face = hn + cpn * (T - Tn);
        storage += a * (T - Tn);
      } else {
        h_face = air_enthalpy(T_[c]);
      }
      q_particles += (Q - H * T_[c]) * volume_;
    }
    h_out += F * h_face;
    T_out += F * T_[col + columns_ * static_cast<std::size_t>(nz_ - 1)];
  }

  started_ = true;
  step_ = step;
  time_ = time;
  evaluate_flow(x);

  double T_sum = 0.0, courant = 0.0;
  for (std::size_t c = 0; c < n_; ++c) {
    T_sum += T_[c];
    courant = std::max(courant, u_[c] * dt / dz_);
  }
  StepDiagnostics& d = diag_;
  d.mass_flow_in = F * static_cast<double>(columns_);
  d.mass_flow_out = d.mass_flow_in;
  d.H_in = d.mass_flow_in * h_in_;
  d.H_out = h_out;
  d.T_in = s_.inlet_temperature;
  d.T_out = T_out / d.mass_flow_in;
  d.Q_particles = q_particles;
  d.storage_rate = storage;  // 0 at step 0 (no time step)
  d.courant_max = courant;
  d.T_gas = T_sum / static_cast<double>(n_);
  if (time_step) {
    totals_.energy_in += d.H_in * dt;
    totals_.energy_out += d.H_out * dt;
    totals_.heat_gain += d.Q_particles * dt;
    totals_.energy_stored += storage * dt;
  }
}

void ColumnGas::evaluate_flow(const Exchange& x) {
  const double g_z = s_.gravity[2];
  double p_inlet = 0.0;
  for (std::size_t col = 0; col < columns_; ++col) {
    // From the outlet face (gauge 0) down: p_centre = p_face_above - (dp/dz) dz/2.
    double p_face = 0.0;
    for (int k = nz_ - 1; k >= 0; --k) {
      const std::size_t c = col + columns_ * static_cast<std::size_t>(k);
      const double rho = ideal_gas_density(s_.pressure, T_[c]);
      const double u = G_ / (rho * eps_[c]);
      const double Kd = x.drag_coefficient ? x.drag_coefficient[c] : 0.0;
      const double KdU = x.drag_coefficient_velocity ? x.drag_coefficient_velocity[3 * c + 2] : 0.0;
      const double Fexp = x.explicit_force ? x.explicit_force[3 * c + 2] : 0.0;
      // 0 = -dp/dz + eps rho g_z + F_z (model B, UEqn.H without inertia and stress).
      const double dpdz = eps_[c] * rho * g_z - Kd * u + KdU + Fexp;
      u_[c] = u;
      dpdz_[c] = dpdz;
      p_[c] = p_face - 0.5 * dpdz * dz_;
      p_face -= dpdz * dz_;
    }
    p_inlet += p_face;
  }
  diag_.dp_inlet_outlet = p_inlet / static_cast<double>(columns_);
}

void ColumnGas::write_state(const std::string& path) const {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "w");
  if (f == nullptr) {
    throw std::runtime_error(
        fmt::format("cannot write the checkpoint {}: {}", tmp, std::strerror(errno)));
  }
  std::string text;
  text.reserve(n_ * 5 * 26 + 1024);
  text += fmt::format("{}\ncells {} {} {}\nstep {}\ntime {:.17g}\nstarted {}\n", kStateMagic, nx_,
                      ny_, nz_, step_, time_, started_ ? 1 : 0);
  text += fmt::format("totals {:.17g} {:.17g} {:.17g} {:.17g}\n", totals_.energy_in,
                      totals_.energy_out, totals_.heat_gain, totals_.energy_stored);
  const StepDiagnostics& d = diag_;
  text += fmt::format(
      "diagnostics {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} "
      "{:.17g} {:.17g}\n",
      d.dp_inlet_outlet, d.mass_flow_in, d.mass_flow_out, d.H_in, d.H_out, d.T_in, d.T_out,
      d.Q_particles, d.storage_rate, d.courant_max, d.T_gas);
  text += "cell T u p dpdz eps\n";
  for (std::size_t c = 0; c < n_; ++c) {
    text += fmt::format("{:.17g} {:.17g} {:.17g} {:.17g} {:.17g}\n", T_[c], u_[c], p_[c], dpdz_[c],
                        eps_[c]);
  }
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const bool flushed = std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  const bool closed = std::fclose(f) == 0;
  if (!written || !flushed || !closed || std::rename(tmp.c_str(), path.c_str()) != 0) {
    throw std::runtime_error(
        fmt::format("cannot write the checkpoint {}: {}", path, std::strerror(errno)));
  }
  // The rename itself is durable once the directory is synced.
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

void ColumnGas::read_state(const std::string& path) {
  std::ifstream in(path);
  if (!in)
    throw std::runtime_error(fmt::format("cannot read the checkpoint {} (does it exist?)", path));
  const auto bad = [&path](const std::string& what) {
    return std::runtime_error(
        fmt::format("{}: not a bedsim-fluid checkpoint of this case: {}", path, what));
  };
  std::string line, word;
  std::getline(in, line);
  if (line != kStateMagic)
    throw bad(fmt::format("first line '{}', expected '{}'", line, kStateMagic));
  int nx = 0, ny = 0, nz = 0, started = 0;
  if (!(in >> word >> nx >> ny >> nz) || word != "cells") throw bad("no 'cells' line");
  if (nx != nx_ || ny != ny_ || nz != nz_) {
    throw bad(fmt::format("it has {} x {} x {} cells, [fluid.builtin] {} x {} x {}", nx, ny, nz,
                          nx_, ny_, nz_));
  }
  if (!(in >> word >> step_) || word != "step") throw bad("no 'step' line");
  if (!(in >> word >> time_) || word != "time") throw bad("no 'time' line");
  if (!(in >> word >> started) || word != "started") throw bad("no 'started' line");
  started_ = started != 0;
  if (!(in >> word >> totals_.energy_in >> totals_.energy_out >> totals_.heat_gain >>
        totals_.energy_stored) ||
      word != "totals") {
    throw bad("no 'totals' line");
  }
  StepDiagnostics& d = diag_;
  if (!(in >> word >> d.dp_inlet_outlet >> d.mass_flow_in >> d.mass_flow_out >> d.H_in >> d.H_out >>
        d.T_in >> d.T_out >> d.Q_particles >> d.storage_rate >> d.courant_max >> d.T_gas) ||
      word != "diagnostics") {
    throw bad("no 'diagnostics' line");
  }
  std::getline(in, line);
  std::getline(in, line);
  if (line.rfind("cell", 0) != 0) throw bad("no cell table");
  for (std::size_t c = 0; c < n_; ++c) {
    if (!(in >> T_[c] >> u_[c] >> p_[c] >> dpdz_[c] >> eps_[c])) {
      throw bad(fmt::format("the cell table ends at cell {} of {}", c, n_));
    }
  }
}

}  // namespace bedsim::fluid
