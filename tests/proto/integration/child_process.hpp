// A child process for the integration tests: started with fork/exec, optionally with its
// standard output on a pipe, and killed and reaped on destruction so that no test leaves a
// process behind, whatever it asserted.
#pragma once

#include <chrono>
#include <cstdlib>
#include <fcntl.h>
#include <optional>
#include <poll.h>
#include <signal.h>
#include <string>
#include <sys/types.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

namespace bedsim::wire::testing {

/// The stand-in peer built beside the tests.
inline std::string peer_program() {
  return std::string(BEDSIM_BIN_DIR) + "/wire_test_peer";
}

class Child {
 public:
  explicit Child(const std::vector<std::string>& args, bool capture_stdout = false) {
    int out[2] = {-1, -1};
    if (capture_stdout && ::pipe2(out, O_CLOEXEC) != 0) std::abort();
    pid_ = ::fork();
    if (pid_ == 0) {
      if (capture_stdout) ::dup2(out[1], STDOUT_FILENO);
      std::vector<char*> argv;
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    if (capture_stdout) {
      ::close(out[1]);
      stdout_ = out[0];
    }
  }
  ~Child() {
    if (running()) {
      ::kill(pid_, SIGCONT);
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (stdout_ >= 0) ::close(stdout_);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const { return pid_; }
  void signal(int sig) const { ::kill(pid_, sig); }

  /// The exit status once it exits within `timeout`; 128 + signal if a signal ended it;
  /// nothing if it still runs.
  std::optional<int> wait(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        reaped_ = true;
        if (WIFEXITED(status)) return WEXITSTATUS(status);
        return 128 + WTERMSIG(status);
      }
      if (std::chrono::steady_clock::now() >= deadline) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }

  /// One line of its standard output (without the newline), empty after `timeout`.
  std::string read_line(std::chrono::milliseconds timeout) {
    std::string line;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{stdout_, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      char c = 0;
      if (::read(stdout_, &c, 1) != 1) break;
      if (c == '\n') return line;
      line += c;
    }
    return std::string();
  }

 private:
  bool running() const { return pid_ > 0 && !reaped_; }

  pid_t pid_ = -1;
  int stdout_ = -1;
  bool reaped_ = false;
};

}  // namespace bedsim::wire::testing
