#include "process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <cstdlib>
#include <chrono>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

extern "C" char** environ;

namespace bedsim::orch {

std::string ExitStatus::describe() const {
  if (!exited) return "still running";
  if (signal != 0) {
    const char* name = sigabbrev_np(signal);
    return fmt::format("killed by signal {} (SIG{})", signal, name ? name : "?");
  }
  return fmt::format("exited with status {}", code);
}

ChildProcess::ChildProcess(std::string name, const std::vector<std::string>& argv,
                           const std::string& log_path, const std::vector<std::string>& env,
                           const std::string& workdir)
    : name_(std::move(name)), log_(log_path) {
  if (argv.empty()) throw std::runtime_error("ChildProcess: empty command");
  const int log_fd =
      log_path.empty() ? -1 : ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (!log_path.empty() && log_fd < 0) {
    throw std::runtime_error(fmt::format("cannot open log {}: {}", log_path, std::strerror(errno)));
  }
  // Everything the child needs is prepared before fork(): after it, a multithreaded parent's
  // child may only make async-signal-safe calls (no allocation, no locks).
  std::string program = argv[0];
  if (program.find('/') == std::string::npos) {
    const char* path = std::getenv("PATH");
    std::string dirs = path ? path : "/usr/bin:/bin";
    std::size_t start = 0;
    while (start <= dirs.size()) {
      const std::size_t colon = dirs.find(':', start);
      const std::string dir = dirs.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
      const std::string candidate = (dir.empty() ? "." : dir) + "/" + program;
      if (::access(candidate.c_str(), X_OK) == 0) {
        program = candidate;
        break;
      }
      if (colon == std::string::npos) break;
      start = colon + 1;
    }
  }
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) env_strings.emplace_back(*e);
  for (const std::string& e : env) env_strings.push_back(e);
  std::vector<char*> envp;
  for (std::string& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<std::string> arg_strings(argv);
  std::vector<char*> args;
  for (std::string& a : arg_strings) args.push_back(a.data());
  args.push_back(nullptr);
  const std::string exec_error = fmt::format("bedsim: cannot execute {}\n", program);
  const std::string chdir_error = fmt::format("bedsim: cannot enter {}\n", workdir);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    if (log_fd >= 0) ::close(log_fd);
    throw std::runtime_error(fmt::format("cannot start {}: fork: {}", name_, std::strerror(errno)));
  }
  if (pid == 0) {
    // Child: own process group, told to terminate when bedsim dies, output to the log (or
    // bedsim's own output without one).
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    if (log_fd >= 0) {
      ::dup2(log_fd, STDOUT_FILENO);
      ::dup2(log_fd, STDERR_FILENO);
    }
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
    if (!workdir.empty() && ::chdir(workdir.c_str()) != 0) {
      (void)!::write(STDERR_FILENO, chdir_error.data(), chdir_error.size());
      ::_exit(126);
    }
    ::execve(program.c_str(), args.data(), envp.data());
    (void)!::write(STDERR_FILENO, exec_error.data(), exec_error.size());
    ::_exit(127);
  }
  ::setpgid(pid, pid);
  if (log_fd >= 0) ::close(log_fd);
  pid_ = pid;
}

ChildProcess::ChildProcess(ChildProcess&& o) noexcept
    : name_(std::move(o.name_)), log_(std::move(o.log_)), pid_(o.pid_), status_(o.status_) {
  o.pid_ = -1;
}

ChildProcess& ChildProcess::operator=(ChildProcess&& o) noexcept {
  if (this != &o) {
    if (pid_ > 0 && !status_) stop(2.0);
    name_ = std::move(o.name_);
    log_ = std::move(o.log_);
    pid_ = o.pid_;
    status_ = o.status_;
    o.pid_ = -1;
  }
  return *this;
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !status_) stop(2.0);
}

std::optional<ExitStatus> ChildProcess::poll() {
  if (status_ || pid_ <= 0) return status_;
  int st = 0;
  const pid_t r = ::waitpid(pid_, &st, WNOHANG);
  if (r == pid_) {
    ExitStatus s;
    s.exited = true;
    if (WIFEXITED(st)) s.code = WEXITSTATUS(st);
    if (WIFSIGNALED(st)) s.signal = WTERMSIG(st);
    status_ = s;
    // Reap what is left of its process group (e.g. MPI ranks under mpirun).
    ::kill(-pid_, SIGKILL);
  }
  return status_;
}

void ChildProcess::signal(int sig) const {
  if (pid_ <= 0 || status_) return;
  ::kill(-pid_, sig);
  // A stopped process (SIGSTOP, Ctrl-Z, a debugger's stop) holds a SIGTERM until continued.
  if (sig == SIGTERM) ::kill(-pid_, SIGCONT);
}

char ChildProcess::state() const {
  if (pid_ <= 0 || status_) return 'X';
  std::ifstream in("/proc/" + std::to_string(pid_) + "/stat");
  std::string stat;
  std::getline(in, stat);
  const std::size_t close = stat.rfind(')');
  return close != std::string::npos && close + 2 < stat.size() ? stat[close + 2] : '?';
}

ExitStatus ChildProcess::stop(double seconds) {
  using Clock = std::chrono::steady_clock;
  auto wait_for = [&](double s) {
    const auto end = Clock::now() + std::chrono::duration<double>(s);
    while (Clock::now() < end) {
      if (poll()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return static_cast<bool>(poll());
  };
  if (pid_ <= 0) return ExitStatus{};
  if (wait_for(seconds)) return *status_;
  signal(SIGTERM);
  if (wait_for(3.0)) return *status_;
  signal(SIGKILL);
  wait_for(5.0);
  return status_.value_or(ExitStatus{});
}

std::string ChildProcess::log_tail(int lines) const {
  std::ifstream in(log_);
  std::deque<std::string> tail;
  std::string line;
  while (std::getline(in, line)) {
    tail.push_back(line);
    if (static_cast<int>(tail.size()) > lines) tail.pop_front();
  }
  std::string out;
  for (const std::string& l : tail) out += "    " + l + "\n";
  return out;
}

std::string executable_dir() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return ".";
  return p.parent_path().string();
}

}  // namespace bedsim::orch
