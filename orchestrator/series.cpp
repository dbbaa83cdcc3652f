#include "series.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace bedsim::orch {

const std::vector<std::string>& SeriesWriter::leading_columns() {
  static const std::vector<std::string> c = {
      "time",          "step",          "T_mean",      "T_std",          "T_min",
      "T_max",         "T_surface_mean", "T_surface_max", "Q_conduction_wall", "Q_convection",
      "orient_0_30",   "orient_30_60",  "orient_60_90"};
  return c;
}

SeriesWriter::SeriesWriter(std::string path, std::size_t keep_rows, bool resume)
    : path_(std::move(path)) {
  if (resume) {
    std::ifstream in(path_);
    std::string header, line;
    std::vector<std::string> kept;
    if (std::getline(in, header)) {
      std::stringstream hs(header);
      std::string col;
      while (std::getline(hs, col, ',')) columns_.push_back(col);
      while (kept.size() < keep_rows && std::getline(in, line)) kept.push_back(line);
    }
    if (kept.size() != keep_rows) {
      throw std::runtime_error(fmt::format("{}: holds {} rows, the checkpoint expects {}", path_,
                                           kept.size(), keep_rows));
    }
    // The rows past the checkpoint go; written aside and renamed, so that a failure here (a
    // full disk) leaves the file as it was.
    const std::string tmp = path_ + ".tmp";
    {
      std::ofstream rewrite(tmp, std::ios::trunc);
      if (!header.empty()) rewrite << header << '\n';
      for (const std::string& l : kept) rewrite << l << '\n';
      rewrite.flush();
      if (!rewrite) {
        std::remove(tmp.c_str());
        throw std::runtime_error(fmt::format("cannot write {} (disk full?); {} is unchanged", tmp, path_));
      }
    }
    if (std::rename(tmp.c_str(), path_.c_str()) != 0) {
      throw std::runtime_error(fmt::format("cannot rename {} to {}", tmp, path_));
    }
    rows_ = keep_rows;
  }
  out_.open(path_, resume ? std::ios::app : std::ios::trunc);
  if (!out_) throw std::runtime_error("cannot write " + path_);
}

void SeriesWriter::add(double time, std::uint64_t step, const std::map<std::string, double>& dem,
                       const std::map<std::string, double>& fluid) {
  std::map<std::string, double> all = dem;
  for (const auto& [k, v] : fluid) all["fluid_" + k] = v;
  all["time"] = time;
  all["step"] = static_cast<double>(step);
  if (columns_.empty()) {
    for (const std::string& c : leading_columns()) columns_.push_back(c);
    for (const auto& [k, v] : all) {
      if (std::find(columns_.begin(), columns_.end(), k) == columns_.end()) columns_.push_back(k);
    }
    out_ << fmt::format("{}\n", fmt::join(columns_, ","));
  }
  std::string line;
  for (std::size_t i = 0; i < columns_.size(); ++i) {
    if (i) line += ',';
    const auto it = all.find(columns_[i]);
    if (it != all.end()) line += fmt::format("{:.12g}", it->second);
  }
  out_ << line << '\n';
  out_.flush();
  if (!out_) throw std::runtime_error("write failed for " + path_ + " (disk full?)");
  ++rows_;
}

}  // namespace bedsim::orch
