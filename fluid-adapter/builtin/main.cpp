// bedsim-fluid: the built-in fluid backend, a per-column plug-flow gas model on a structured
// box grid (docs/fluid-builtin.md), speaking the coupling protocol (docs/protocol.md) like
// bedsimFoam and bedsim-fluid-prescribed:
//
//   bedsim-fluid serve --endpoint EP --case FILE --case-hash H --out DIR [--resume P]
//                      [--heartbeat-interval-ms N] [--heartbeat-timeout-ms N] [--step-timeout-ms N]
//   bedsim-fluid check CASE          validate [fluid.builtin]; print the model and its limits
//   bedsim-fluid keys [--markdown]
//
// The protocol as this backend plays it: Hello both ways with the hub; MeshDescription to the
// DEM, which answers Ack; then, for every ParticleToFluid(k) of the DEM (k = 0, 1, ... or,
// after --resume, the checkpoint's step + 1 onwards), one FluidToParticle(k); between steps the
// hub's Control OUTPUT (fields to Control.path when given, the last step's diagnostics in the
// Ack), CHECKPOINT (state to Control.path/builtin.state, Ack) and STOP (Ack, exit 0).
// Exit status: 0 after STOP, 2 for a case error, 3 for a numerical or internal failure, 4 when
// the hub went away, 5 for any other wire error (a bad message); before 3 and 5 an Error goes
// to the hub.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "common/box_mesh.hpp"
#include "common/serve_cli.hpp"
#include "builtin/builtin_settings.hpp"
#include "builtin/column_gas.hpp"
#include "builtin/fields_vtk.hpp"
#include "builtin/validity.hpp"
#include "common/gas_properties.hpp"

namespace pb = ::bedsim::coupling::v1;
namespace wire = bedsim::wire;
using bedsim::fluid::BuiltinSettings;
using bedsim::fluid::ColumnGas;

namespace {

constexpr const char* kProgram = "bedsim-fluid";
constexpr const char* kStateFile = "builtin.state";

using Options = bedsim::fluid::ServeOptions;

void fill_mesh(const BuiltinSettings& s, pb::MeshDescription& m) {
  bedsim::fluid::fill_box_mesh(s.lo, s.hi, s.cells, s.gravity, m);
}

template <class Map>
void fill_diagnostics(const ColumnGas& gas, Map& map) {
  const bedsim::fluid::StepDiagnostics& d = gas.diagnostics();
  map["dp_inlet_outlet"] = d.dp_inlet_outlet;
  map["mass_flow_in"] = d.mass_flow_in;
  map["mass_flow_out"] = d.mass_flow_out;
  map["H_in"] = d.H_in;
  map["H_out"] = d.H_out;
  map["T_in"] = d.T_in;
  map["T_out"] = d.T_out;
  map["Q_particles"] = d.Q_particles;
  map["storage_rate"] = d.storage_rate;
  map["courant_max"] = d.courant_max;
  map["T_gas"] = d.T_gas;
}

wire::WireError protocol_error(const std::string& message) {
  return wire::WireError(wire::ErrorKind::Protocol, message);
}

/// Checks the order and the ranges of a ParticleToFluid before the gas uses it; throws
/// a Protocol WireError that says what was found and what was expected.
void check_input(const ColumnGas& gas, const pb::ParticleToFluid& p) {
  const std::uint64_t expected = gas.started() ? gas.last_step() + 1 : 0;
  if (p.step() != expected) {
    throw protocol_error(fmt::format(
        "bedsim-fluid received ParticleToFluid for step {}, expected step {} (steps start at 0, "
        "or after a resume at the checkpoint's step + 1, and increase by 1)",
        p.step(), expected));
  }
  if (gas.started() && !(p.time() > gas.last_time())) {
    throw protocol_error(
        fmt::format("bedsim-fluid received step {} at time {:.17g} s, not after the "
                    "previous step's {:.17g} s",
                    p.step(), p.time(), gas.last_time()));
  }
  for (int c = 0; c < p.voidage_size(); ++c) {
    if (!(p.voidage(c) > 0.0 && p.voidage(c) <= 1.0)) {
      throw protocol_error(
          fmt::format("bedsim-fluid received a voidage of {} in cell {} at step {}: "
                      "expected (0, 1] (a cell is over-full or the array is garbage)",
                      p.voidage(c), c, p.step()));
    }
  }
  const auto non_negative = [&p](const auto& values, const char* name) {
    for (int c = 0; c < values.size(); ++c) {
      if (!(values[c] >= 0.0) || !std::isfinite(values[c])) {
        throw protocol_error(
            fmt::format("bedsim-fluid received {} = {} in cell {} at step {}: expected "
                        "a finite value >= 0",
                        name, values[c], c, p.step()));
      }
    }
  };
  non_negative(p.drag_coefficient(), "drag_coefficient");
  non_negative(p.heat_coefficient(), "heat_coefficient");
  const auto finite = [&p](const auto& values, const char* name) {
    for (int c = 0; c < values.size(); ++c) {
      if (!std::isfinite(values[c])) {
        throw protocol_error(
            fmt::format("bedsim-fluid received {} = {} at index {} of step {}: expected "
                        "a finite value",
                        name, values[c], c, p.step()));
      }
    }
  };
  finite(p.drag_coefficient_velocity(), "drag_coefficient_velocity");
  finite(p.explicit_force(), "explicit_force");
  finite(p.heat_coefficient_temperature(), "heat_coefficient_temperature");
}

template <class Field>
const double* view(const Field& f) {
  return f.size() ? f.data() : nullptr;
}

/// Sends an Error to the hub, best effort (the link may be what failed).
void send_error(wire::Peer* peer, pb::Error::Code code, const std::string& message) {
  if (peer == nullptr) return;
  try {
    pb::Envelope e;
    e.mutable_error()->set_code(code);
    e.mutable_error()->set_message(message);
    peer->send(e, pb::ROLE_ORCHESTRATOR);
  } catch (const std::exception&) {
    // The hub is gone too: the exit status tells.
  }
}

int serve(const Options& o) {
  BuiltinSettings s;
  try {
    s = bedsim::fluid::read_builtin(bedsim::config::load_case(o.case_file), o.case_file);
  } catch (const bedsim::config::CaseError& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
    return 2;
  }
  ColumnGas gas(s);
  if (!o.resume.empty()) {
    try {
      gas.read_state(o.resume + "/" + kStateFile);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
      return 2;
    }
    std::fprintf(stderr, "%s: resuming after step %llu, time %.17g s\n", kProgram,
                 static_cast<unsigned long long>(gas.last_step()), gas.last_time());
  }
  const std::size_t n = gas.cell_count();
  wire::ChannelOptions ch;
  ch.heartbeat_interval_ms = o.heartbeat_interval_ms;
  ch.heartbeat_timeout_ms = o.heartbeat_timeout_ms;
  std::unique_ptr<wire::Peer> peer;
  try {
    peer = std::make_unique<wire::Peer>(o.endpoint, pb::ROLE_FLUID, ch);
    pb::Envelope control_out, step_out, in;
    wire::fill_hello(*control_out.mutable_hello(), pb::ROLE_FLUID, kProgram, o.case_hash);
    control_out.mutable_hello()->add_capabilities("checkpoint");
    control_out.mutable_hello()->add_capabilities("pressure_gradient");
    peer->send(control_out, pb::ROLE_ORCHESTRATOR);
    const auto wait = std::chrono::milliseconds(3600 * 1000);
    peer->receive(in, wait);
    if (in.payload_case() != pb::Envelope::kHello) {
      throw protocol_error(
          std::string("bedsim-fluid sent its Hello and expected the hub's, got a '") +
          wire::payload_name(in) + "' message");
    }
    wire::check_hello(in.hello(), o.case_hash, pb::ROLE_ORCHESTRATOR);
    control_out.Clear();
    fill_mesh(s, *control_out.mutable_mesh());
    peer->send(control_out, pb::ROLE_DEM);
    peer->receive(in, wait);
    if (in.payload_case() != pb::Envelope::kAck) {
      throw protocol_error(std::string("bedsim-fluid sent its MeshDescription and expected an Ack "
                                       "from the DEM, got a '") +
                           wire::payload_name(in) + "' message");
    }
    // The answer is built in place each step: its arrays keep their memory.
    pb::FluidToParticle& f = *step_out.mutable_fluid_to_particle();
    const int ni = static_cast<int>(n);
    f.mutable_velocity()->Resize(3 * ni, 0.0);
    for (auto* field : {f.mutable_temperature(), f.mutable_density(), f.mutable_viscosity(),
                        f.mutable_conductivity(), f.mutable_heat_capacity()}) {
      field->Resize(ni, 0.0);
    }
    f.mutable_pressure_gradient()->Resize(3 * ni, 0.0);
    const auto step_wait = std::chrono::milliseconds(o.step_timeout_ms);
    for (bool first = true;; first = false) {
      peer->receive(in, first ? bedsim::fluid::kFirstStepWait : step_wait);
      if (in.payload_case() == pb::Envelope::kParticleToFluid) {
        wire::check_arrays(in, n);
        const pb::ParticleToFluid& p = in.particle_to_fluid();
        check_input(gas, p);
        bedsim::fluid::Exchange x;
        x.voidage = view(p.voidage());
        x.drag_coefficient = view(p.drag_coefficient());
        x.drag_coefficient_velocity = view(p.drag_coefficient_velocity());
        x.explicit_force = view(p.explicit_force());
        x.heat_coefficient = view(p.heat_coefficient());
        x.heat_coefficient_temperature = view(p.heat_coefficient_temperature());
        gas.advance(p.step(), p.time(), x);
        f.set_step(p.step());
        f.set_time(p.time());
        double* u = f.mutable_velocity()->mutable_data();
        double* gradp = f.mutable_pressure_gradient()->mutable_data();
        for (std::size_t c = 0; c < n; ++c) {
          const double T = gas.temperature()[c];
          const int ci = static_cast<int>(c);
          u[3 * c + 2] = gas.velocity_z()[c];
          gradp[3 * c + 2] = gas.pressure_gradient_z()[c];
          f.set_temperature(ci, T);
          f.set_density(ci, bedsim::fluid::ideal_gas_density(s.pressure, T));
          f.set_viscosity(ci, bedsim::fluid::air_viscosity(T));
          f.set_conductivity(ci, bedsim::fluid::air_conductivity(T));
          f.set_heat_capacity(ci, bedsim::fluid::air_heat_capacity(T));
        }
        fill_diagnostics(gas, *f.mutable_diagnostics());
        peer->send(step_out, pb::ROLE_DEM);
      } else if (in.payload_case() == pb::Envelope::kControl) {
        const pb::Control& c = in.control();
        const std::uint64_t seq = in.sequence();
        control_out.Clear();
        pb::Ack& a = *control_out.mutable_ack();
        a.set_of_sequence(seq);
        if (c.kind() == pb::Control::KIND_OUTPUT) {
          // Always the last step's diagnostics (the run's series) and the totals since the
          // start; with a path, the fields too.
          fill_diagnostics(gas, *a.mutable_diagnostics());
          auto& d = *a.mutable_diagnostics();
          d["energy_in"] = gas.totals().energy_in;
          d["energy_out"] = gas.totals().energy_out;
          d["heat_gain"] = gas.totals().heat_gain;
          d["energy_stored"] = gas.totals().energy_stored;
          a.set_what(c.path().empty()
                         ? fmt::format("diagnostics of step {}", gas.last_step())
                         : "fields written to " + bedsim::fluid::write_fields_vtk(gas, c.path()));
        } else if (c.kind() == pb::Control::KIND_CHECKPOINT) {
          if (c.path().empty()) {
            throw protocol_error(
                "CHECKPOINT without a path: the Control message must name the "
                "directory to write the checkpoint into");
          }
          const std::string path = c.path() + "/" + kStateFile;
          gas.write_state(path);
          a.set_what("checkpoint " + path);
        } else if (c.kind() == pb::Control::KIND_STOP) {
          a.set_what("stopping");
          peer->send(control_out, pb::ROLE_ORCHESTRATOR);
          return 0;
        } else {
          throw protocol_error("bedsim-fluid does not handle Control kind " +
                               pb::Control::Kind_Name(c.kind()) +
                               " (it handles STOP, OUTPUT and CHECKPOINT; resume by relaunching "
                               "with --resume)");
        }
        peer->send(control_out, pb::ROLE_ORCHESTRATOR);
      } else {
        throw protocol_error(
            std::string("bedsim-fluid expected ParticleToFluid or Control, got a '") +
            wire::payload_name(in) + "' message");
      }
    }
  } catch (const wire::WireError& e) {
    std::fprintf(stderr, "%s: wire error (%s): %s\n", kProgram, wire::to_string(e.kind()),
                 e.what());
    if (e.kind() == wire::ErrorKind::PeerGone) return 4;
    if (e.kind() != wire::ErrorKind::Remote) send_error(peer.get(), wire::error_code(e.kind()), e.what());
    return 5;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
    send_error(peer.get(), pb::Error::CODE_NUMERICAL, e.what());
    return 3;
  }
}

/// The command line (main() turns an exception that escapes into exit status 3).
int run(int argc, char** argv) {
  CLI::App app{"bedsim-fluid: the built-in column gas model over the coupling protocol"};
  bedsim::fluid::BackendCli cli;
  cli.add_to(app, "Validate [fluid.builtin]; print the model and its limits");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (*cli.serve_cmd) return serve(cli.serve);
  if (*cli.check_cmd) {
    try {
      const toml::table root = bedsim::config::load_case(cli.check_case);
      const BuiltinSettings s = bedsim::fluid::read_builtin(root, cli.check_case);
      std::cout << bedsim::fluid::validity_report(s, root).text;
      return 0;
    } catch (const bedsim::config::CaseError& e) {
      std::cerr << e.what() << "\n";
      return 2;
    }
  }
  if (*cli.keys_cmd) {
    std::cout << bedsim::config::markdown(bedsim::fluid::builtin_keys(),
                                          "Built-in gas keys (bedsim-fluid)");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
  } catch (...) {
    std::fprintf(stderr, "%s: unknown exception\n", kProgram);
  }
  return 3;
}
