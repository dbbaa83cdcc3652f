// Child processes of a run (bedsim-dem, the fluid backend): started in their own process
// group (a Ctrl-C reaches only bedsim, which then stops them in order) with
// PR_SET_PDEATHSIG, so they are told to exit if bedsim itself dies; stdout and stderr go to a
// log file in the run directory.
#pragma once

#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace bedsim::orch {

/// How a child ended.
struct ExitStatus {
  bool exited = false;  // normal exit (code) or killed (signal)
  int code = 0;
  int signal = 0;
  /// "exited with status 3" or "killed by signal 9 (SIGKILL)".
  std::string describe() const;
};

class ChildProcess {
 public:
  ChildProcess() = default;
  /// Starts argv[0] (a path) with the arguments; output appended to log_path (empty: the
  /// child writes where bedsim writes); environment
  /// variables `env` added ("NAME=value"). Throws std::runtime_error if it cannot start.
  ChildProcess(std::string name, const std::vector<std::string>& argv, const std::string& log_path,
               const std::vector<std::string>& env = {}, const std::string& workdir = "");
  ChildProcess(ChildProcess&& other) noexcept;
  ChildProcess& operator=(ChildProcess&& other) noexcept;
  ~ChildProcess();

  const std::string& name() const { return name_; }
  pid_t pid() const { return pid_; }
  const std::string& log_path() const { return log_; }

  /// Non-blocking: the exit status if the child has ended (reaped once, then remembered).
  std::optional<ExitStatus> poll();
  /// Waits up to `seconds` for the child to end; then SIGTERM, and SIGKILL after a grace.
  ExitStatus stop(double seconds);
  /// Sends a signal to the child's process group (SIGTERM with a SIGCONT, so that a stopped
  /// child acts on it).
  void signal(int sig) const;
  /// The state letter of /proc/PID/stat ('R' running, 'S' sleeping, 'T' stopped, ...), 'X'
  /// once reaped, '?' if unknown.
  char state() const;
  /// The last lines of its log (for error messages).
  std::string log_tail(int lines) const;

 private:
  std::string name_;
  std::string log_;
  pid_t pid_ = -1;
  std::optional<ExitStatus> status_;
};

/// The directory of the running executable (children are found next to it).
std::string executable_dir();

}  // namespace bedsim::orch
