// Progress of a long run: on a terminal one line, rewritten in place (simulated time, share
// done, coupling steps per second, time left); otherwise a log line every 30 s (or
// BEDSIM_PROGRESS_SECONDS).
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>

namespace bedsim::orch {

class Progress {
 public:
  Progress();
  /// A message from a peer (insertion, settling, mesh accepted): a line of its own.
  void note(const std::string& who, const std::string& message);
  /// The run reached simulated time t of `end` at coupling step `step`.
  void update(double t, double end, std::uint64_t step, const std::map<std::string, double>& dem);
  /// Ends the in-place line.
  void finish(double t, double end);
  /// The simulated time the run's own span starts from (a run --from another's cut): the
  /// percentage done counts from there (default 0).
  void set_origin(double t0) { origin_ = t0; }

 private:
  using Clock = std::chrono::steady_clock;
  bool tty_ = false;
  bool line_open_ = false;
  double interval_ = 30.0;
  Clock::time_point start_ = Clock::now(), last_ = Clock::now();
  double t_start_ = -1.0;
  double origin_ = 0.0;
  std::uint64_t step_start_ = 0;
};

}  // namespace bedsim::orch
