// Test support: run the project's programs as real processes, with a time limit, and read
// what they write (CSV series, files). Header-only; used by the integration tests.
#pragma once

#include <dirent.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "csv.hpp"

namespace bedsim::test {

struct ProcessResult {
  int exit_code = -1;   // exit status, or 128 + signal
  std::string output;   // stdout and stderr
  double seconds = 0.0;
  bool timed_out = false;
};

inline std::string bin(const std::string& program) { return std::string(BEDSIM_BIN_DIR) + "/" + program; }
inline std::string source(const std::string& path) { return std::string(BEDSIM_SOURCE_DIR) + "/" + path; }

/// Runs argv with stdout+stderr captured, killing it (its process group) after `timeout_s`.
inline ProcessResult run_process(const std::vector<std::string>& argv, double timeout_s,
                                 const std::string& workdir = "") {
  ProcessResult r;
  int pipefd[2];
  if (::pipe(pipefd) != 0) return r;
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setpgid(0, 0);
    ::dup2(pipefd[1], 1);
    ::dup2(pipefd[1], 2);
    ::close(pipefd[0]);
    ::close(pipefd[1]);
    if (!workdir.empty() && ::chdir(workdir.c_str()) != 0) ::_exit(126);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execvp(args[0], args.data());
    ::_exit(127);
  }
  ::close(pipefd[1]);
  std::thread reader([&] {
    char buf[4096];
    ssize_t n;
    while ((n = ::read(pipefd[0], buf, sizeof(buf))) > 0) r.output.append(buf, static_cast<std::size_t>(n));
  });
  int status = 0;
  while (true) {
    const pid_t w = ::waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (elapsed > timeout_s) {
      r.timed_out = true;
      ::kill(-pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(-pid, SIGKILL);  // whatever is left of the group
  reader.join();
  ::close(pipefd[0]);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

/// A fresh temporary directory, removed with the object.
class TempDir {
 public:
  explicit TempDir(const std::string& tag = "bedsim-test") {
    std::string t = "/tmp/" + tag + "-XXXXXX";
    path_ = ::mkdtemp(t.data());
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::string str(const std::string& sub = "") const { return (path_ / sub).string(); }

 private:
  std::filesystem::path path_;
};

inline std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void write_file(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}

/// Pids of the processes whose command line (arguments joined by spaces) contains `needle`.
inline std::vector<pid_t> pids_of(const std::string& needle) {
  std::vector<pid_t> out;
  DIR* d = ::opendir("/proc");
  if (d == nullptr) return out;
  while (dirent* e = ::readdir(d)) {
    const pid_t pid = static_cast<pid_t>(std::atoi(e->d_name));
    if (pid <= 0) continue;
    std::string cmd = read_file(std::filesystem::path("/proc") / e->d_name / "cmdline");
    for (char& c : cmd) {
      if (c == '\0') c = ' ';
    }
    if (cmd.find(needle) != std::string::npos) out.push_back(pid);
  }
  ::closedir(d);
  return out;
}

/// The state letter of /proc/PID/stat ('R', 'S', 'T' stopped, 'Z' zombie), or 0 if gone.
inline char process_state(pid_t pid) {
  const std::string stat = read_file("/proc/" + std::to_string(pid) + "/stat");
  const std::size_t close = stat.rfind(')');
  return close != std::string::npos && close + 2 < stat.size() ? stat[close + 2] : '\0';
}

/// True while `pid` exists and is not a zombie.
inline bool process_alive(pid_t pid) {
  const char s = process_state(pid);
  return s != '\0' && s != 'Z' && s != 'X';
}

}  // namespace bedsim::test
