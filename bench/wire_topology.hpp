// The coupled run's topology for benchmarks: a Hub that forwards frames between a DEM Peer (the
// benchmark's thread) and a fluid Peer, each of the two in a thread of its own, as the
// orchestrator and a fluid backend do (bench/wire_bench.cpp "Forward", bench/coupling_bench.cpp).
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <string>
#include <thread>

#include "bedsim/wire/channel.hpp"
#include "bedsim/wire/error.hpp"
#include "bedsim/wire/message.hpp"

namespace bedsim::bench {

namespace pb = wire::pb;

/// A Hub at `endpoint` with a connected DEM and fluid Peer (both with `peer_options`). The hub
/// thread forwards every frame to the other peer; the fluid thread answers every envelope `in` it
/// receives by sending `answer(in)` to the DEM (in itself, or an envelope of the caller's). Stops
/// and joins both threads on destruction.
class ForwardingTopology {
 public:
  using Answer = std::function<pb::Envelope&(pb::Envelope& in)>;

  ForwardingTopology(const std::string& endpoint, const std::string& program, Answer answer,
                     const wire::ChannelOptions& peer_options = {})
      : hub_(endpoint),
        dem_(hub_.endpoint(), pb::ROLE_DEM, peer_options),
        fluid_(hub_.endpoint(), pb::ROLE_FLUID, peer_options) {
    hello(dem_, program);
    hello(fluid_, program);
    hub_.receive(kDeadline);
    hub_.receive(kDeadline);
    hub_thread_ = std::thread([this] {
      wire::Frame frame;
      while (receive([&] { hub_.receive(frame, kSlice); })) {
        hub_.send_bytes(frame.from == pb::ROLE_DEM ? pb::ROLE_FLUID : pb::ROLE_DEM, frame.bytes);
      }
    });
    fluid_thread_ = std::thread([this, answer = std::move(answer)] {
      pb::Envelope in;
      while (receive([&] { fluid_.receive(in, kSlice); })) fluid_.send(answer(in), pb::ROLE_DEM);
    });
  }
  ~ForwardingTopology() {
    stop_ = true;
    hub_thread_.join();
    fluid_thread_.join();
  }
  ForwardingTopology(const ForwardingTopology&) = delete;
  ForwardingTopology& operator=(const ForwardingTopology&) = delete;

  /// The DEM's peer (used from the constructing thread only).
  wire::Peer& dem() { return dem_; }

  static constexpr std::chrono::milliseconds kDeadline{30000};

 private:
  static constexpr std::chrono::milliseconds kSlice{100};

  static void hello(wire::Peer& peer, const std::string& program) {
    pb::Envelope e;
    wire::fill_hello(*e.mutable_hello(), peer.role(), program, "");
    peer.send(e, pb::ROLE_ORCHESTRATOR);
  }

  // Runs one receive; false once stop is set. Time-outs (the slices) are retried.
  template <class F>
  bool receive(F&& f) {
    while (!stop_.load()) {
      try {
        f();
        return true;
      } catch (const wire::WireError& error) {
        if (error.kind() != wire::ErrorKind::Timeout) throw;
      }
    }
    return false;
  }

  wire::Hub hub_;
  wire::Peer dem_, fluid_;
  std::atomic<bool> stop_{false};
  std::thread hub_thread_, fluid_thread_;
};

}  // namespace bedsim::bench
