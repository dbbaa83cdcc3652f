#include "progress.hpp"

#include <unistd.h>

#include <fmt/format.h>

#include <cstdio>
#include <cstdlib>

namespace bedsim::orch {

namespace {
std::string hms(double s) {
  if (!(s >= 0.0) || s > 1e8) return "--:--:--";
  const long t = static_cast<long>(s + 0.5);
  return fmt::format("{}:{:02d}:{:02d}", t / 3600, (t / 60) % 60, t % 60);
}
}  // namespace

Progress::Progress() : tty_(::isatty(STDERR_FILENO) != 0) {
  if (const char* e = std::getenv("BEDSIM_PROGRESS_SECONDS")) interval_ = std::atof(e);
  if (tty_) interval_ = 0.25;
}

void Progress::note(const std::string& who, const std::string& message) {
  if (line_open_) std::fputs("\n", stderr);
  line_open_ = false;
  std::fprintf(stderr, "bedsim: [%s] %s\n", who.c_str(), message.c_str());
}

void Progress::update(double t, double end, std::uint64_t step,
                      const std::map<std::string, double>& dem) {
  const auto now = Clock::now();
  if (t_start_ < 0.0) {
    t_start_ = t;
    step_start_ = step;
    start_ = now;
  }
  if (std::chrono::duration<double>(now - last_).count() < interval_ && t < end) return;
  last_ = now;
  const double wall = std::chrono::duration<double>(now - start_).count();
  const double rate = wall > 0.0 ? (t - t_start_) / wall : 0.0;
  const double steps = wall > 0.0 ? static_cast<double>(step - step_start_) / wall : 0.0;
  const double left = rate > 0.0 ? (end - t) / rate : -1.0;
  std::string extra;
  if (const auto it = dem.find("T_mean"); it != dem.end()) extra = fmt::format(" | T_mean {:.2f} K", it->second);
  const std::string line = fmt::format("bedsim: t = {:.4g} / {:.4g} s ({:5.1f} %) | {:.1f} steps/s | "
                                       "{:.3g} s/s | left {}{}",
                                       t, end, end > origin_ ? 100.0 * (t - origin_) / (end - origin_) : 100.0, steps, rate, hms(left), extra);
  if (tty_) {
    std::fprintf(stderr, "\r%s\033[K", line.c_str());
    line_open_ = true;
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

void Progress::finish(double, double) {
  if (line_open_) std::fputs("\n", stderr);
  line_open_ = false;
}

}  // namespace bedsim::orch
