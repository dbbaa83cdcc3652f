// Test support: a series CSV (series.csv, bench tables) read as columns of doubles; a number
// of a run.json.
#pragma once

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace bedsim::test {

/// A CSV file with a header row, as columns of doubles (empty or non-numeric cells: NaN).
struct Csv {
  std::vector<std::string> header;
  std::map<std::string, std::vector<double>> columns;
  std::size_t rows = 0;
  const std::vector<double>& operator[](const std::string& c) const { return columns.at(c); }
  bool has(const std::string& c) const { return columns.count(c) != 0; }
};

inline Csv read_csv(const std::filesystem::path& p) {
  Csv csv;
  std::ifstream in(p);
  std::string line;
  if (!std::getline(in, line)) return csv;
  std::stringstream hs(line);
  std::string cell;
  while (std::getline(hs, cell, ',')) csv.header.push_back(cell);
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    for (const std::string& h : csv.header) {
      if (!std::getline(ls, cell, ',')) cell.clear();
      // A cell that is not a number (a label column) reads as NaN.
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      csv.columns[h].push_back(cell.empty() || end == cell.c_str() ? std::nan("") : v);
    }
    ++csv.rows;
  }
  return csv;
}

/// The number after "key": in a JSON text such as run.json (NaN if absent). (No std::regex:
/// GCC 12 warns inside it under -Werror.)
inline double json_number(const std::string& json, const std::string& key) {
  const std::string tag = "\"" + key + "\": ";
  const std::size_t at = json.find(tag);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + tag.size(), nullptr);
}

}  // namespace bedsim::test
