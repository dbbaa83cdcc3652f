// bedsim-fluid-prescribed: a fluid backend that serves a prescribed gas state over the coupling
// protocol (docs/protocol.md), on a structured box mesh.
//
//   bedsim-fluid-prescribed serve --endpoint EP --case FILE --case-hash H --out DIR [--resume P]
//   bedsim-fluid-prescribed check CASE
//   bedsim-fluid-prescribed keys [--markdown]
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/message.hpp"
#include "common/box_mesh.hpp"
#include "common/serve_cli.hpp"
#include "prescribed/prescribed_gas.hpp"

namespace pb = ::bedsim::coupling::v1;
using bedsim::fluid::PrescribedGas;
namespace wire = bedsim::wire;

namespace {

using Options = bedsim::fluid::ServeOptions;

void fill_mesh(const PrescribedGas& g, pb::MeshDescription& m) {
  bedsim::fluid::fill_box_mesh(g.lo, g.hi, g.cells, {0.0, 0.0, -9.81}, m);
}

struct Totals {
  double time = 0.0;  // of the last FluidToParticle sent
  std::uint64_t step = 0;
  double momentum[3] = {0, 0, 0};  // gained by the gas since the start, N s
  double heat = 0.0;               // gained by the gas since the start, J
};

int serve(const Options& o) {
  PrescribedGas g;
  try {
    g = bedsim::fluid::read_prescribed(bedsim::config::load_case(o.case_file), o.case_file);
  } catch (const bedsim::config::CaseError& e) {
    std::fprintf(stderr, "bedsim-fluid-prescribed: %s\n", e.what());
    return 2;
  }
  Totals tot;
  if (!o.resume.empty()) {
    std::ifstream in(o.resume + "/prescribed.state");
    if (!(in >> tot.time >> tot.step >> tot.momentum[0] >> tot.momentum[1] >> tot.momentum[2] >> tot.heat)) {
      std::fprintf(stderr, "bedsim-fluid-prescribed: cannot read %s/prescribed.state\n", o.resume.c_str());
      return 2;
    }
  }
  wire::ChannelOptions ch;
  ch.heartbeat_interval_ms = o.heartbeat_interval_ms;
  ch.heartbeat_timeout_ms = o.heartbeat_timeout_ms;
  try {
    wire::Peer peer(o.endpoint, pb::ROLE_FLUID, ch);
    pb::Envelope out, in;
    wire::fill_hello(*out.mutable_hello(), pb::ROLE_FLUID, "bedsim-fluid-prescribed", o.case_hash);
    peer.send(out, pb::ROLE_ORCHESTRATOR);
    const auto wait = std::chrono::milliseconds(3600 * 1000);
    peer.receive(in, wait);
    if (in.payload_case() != pb::Envelope::kHello) throw std::runtime_error("expected the hub's Hello");
    wire::check_hello(in.hello(), o.case_hash, pb::ROLE_ORCHESTRATOR);
    out.Clear();
    fill_mesh(g, *out.mutable_mesh());
    const std::size_t n = out.mesh().cell_count();
    std::vector<double> volumes(out.mesh().volumes().begin(), out.mesh().volumes().end());
    peer.send(out, pb::ROLE_DEM);
    peer.receive(in, wait);
    if (in.payload_case() != pb::Envelope::kAck) {
      throw std::runtime_error(std::string("the DEM did not accept the mesh: ") + wire::payload_name(in));
    }
    const auto step_wait = std::chrono::milliseconds(o.step_timeout_ms);
    for (bool first = true;; first = false) {
      peer.receive(in, first ? bedsim::fluid::kFirstStepWait : step_wait);
      if (in.payload_case() == pb::Envelope::kParticleToFluid) {
        wire::check_arrays(in, n);
        const pb::ParticleToFluid& p = in.particle_to_fluid();
        // What the gas gains over the interval that ended at this step, with the state the
        // particles saw (the one sent for the previous step).
        std::array<double, 3> u;
        double T, rho, mu, k, cp;
        g.at(tot.time, u, T, rho, mu, k, cp);
        const double dt = p.step() == 0 ? 0.0 : p.time() - tot.time;
        double gain[3] = {0, 0, 0}, q = 0.0;
        for (std::size_t c = 0; c < n && dt > 0.0; ++c) {
          const int ci = static_cast<int>(c);
          for (int d = 0; d < 3; ++d) {
            gain[d] += volumes[c] * (-p.drag_coefficient(ci) * u[d] +
                                     p.drag_coefficient_velocity(3 * ci + d) +
                                     (p.explicit_force_size() ? p.explicit_force(3 * ci + d) : 0.0));
          }
          q += volumes[c] * (p.heat_coefficient_temperature(ci) - p.heat_coefficient(ci) * T);
        }
        for (int d = 0; d < 3; ++d) tot.momentum[d] += gain[d] * dt;
        tot.heat += q * dt;
        tot.step = p.step();
        tot.time = p.time();
        out.Clear();
        pb::FluidToParticle& f = *out.mutable_fluid_to_particle();
        f.set_step(p.step());
        f.set_time(p.time());
        g.at(p.time(), u, T, rho, mu, k, cp);
        for (std::size_t c = 0; c < n; ++c) {
          for (int d = 0; d < 3; ++d) f.add_velocity(u[d]);
          f.add_temperature(T);
          f.add_density(rho);
          f.add_viscosity(mu);
          f.add_conductivity(k);
          f.add_heat_capacity(cp);
        }
        auto& diag = *f.mutable_diagnostics();
        diag["gas_force_x"] = gain[0];
        diag["gas_force_y"] = gain[1];
        diag["gas_force_z"] = gain[2];
        diag["gas_heat_rate"] = q;
        peer.send(out, pb::ROLE_DEM);
      } else if (in.payload_case() == pb::Envelope::kControl) {
        const pb::Control& c = in.control();
        const std::uint64_t seq = in.sequence();
        out.Clear();
        pb::Ack& a = *out.mutable_ack();
        a.set_of_sequence(seq);
        if (c.kind() == pb::Control::KIND_OUTPUT) {
          std::array<double, 3> u;
          double T, rho, mu, k, cp;
          g.at(tot.time, u, T, rho, mu, k, cp);
          auto& d = *a.mutable_diagnostics();
          d["T_gas"] = T;
          d["u_gas_z"] = u[2];
          d["momentum_gain_x"] = tot.momentum[0];
          d["momentum_gain_y"] = tot.momentum[1];
          d["momentum_gain_z"] = tot.momentum[2];
          d["heat_gain"] = tot.heat;
          a.set_what("output");
        } else if (c.kind() == pb::Control::KIND_CHECKPOINT) {
          const std::string path = c.path() + "/prescribed.state";
          std::ofstream s(path + ".tmp");
          s << fmt::format("{:.17g} {} {:.17g} {:.17g} {:.17g} {:.17g}\n", tot.time, tot.step,
                           tot.momentum[0], tot.momentum[1], tot.momentum[2], tot.heat);
          s.close();
          if (!s || std::rename((path + ".tmp").c_str(), path.c_str()) != 0) {
            throw std::runtime_error("cannot write " + path);
          }
          a.set_what("checkpoint " + path);
        } else if (c.kind() == pb::Control::KIND_STOP) {
          a.set_what("stopping");
          peer.send(out, pb::ROLE_ORCHESTRATOR);
          return 0;
        }
        peer.send(out, pb::ROLE_ORCHESTRATOR);
      } else {
        throw std::runtime_error(std::string("unexpected message ") + wire::payload_name(in));
      }
    }
  } catch (const wire::WireError& e) {
    std::fprintf(stderr, "bedsim-fluid-prescribed: %s\n", e.what());
    return e.kind() == wire::ErrorKind::PeerGone ? 4 : 5;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bedsim-fluid-prescribed: %s\n", e.what());
    return 3;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bedsim-fluid-prescribed: a prescribed gas state over the coupling protocol"};
  bedsim::fluid::BackendCli cli;
  cli.add_to(app, "Validate [fluid.prescribed]");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (*cli.serve_cmd) return serve(cli.serve);
  if (*cli.check_cmd) {
    try {
      const PrescribedGas g = bedsim::fluid::read_prescribed(bedsim::config::load_case(cli.check_case), cli.check_case);
      std::cout << fmt::format("prescribed gas: {} x {} x {} cells, T = {} K, u = ({}, {}, {}) m/s, "
                               "properties {}{}\n",
                               g.cells[0], g.cells[1], g.cells[2], g.temperature, g.velocity[0],
                               g.velocity[1], g.velocity[2], g.air ? "of air (MODEL.md 4)" : "constant",
                               g.table_time.empty() ? "" : ", tabulated in time");
      return 0;
    } catch (const bedsim::config::CaseError& e) {
      std::cerr << e.what() << "\n";
      return 2;
    }
  }
  if (*cli.keys_cmd) {
    std::cout << bedsim::config::markdown(bedsim::fluid::prescribed_keys(), "Prescribed gas keys (bedsim-fluid-prescribed)");
  }
  return 0;
}
