// Test support: a series CSV (series.csv, bench tables) read as columns of doubles.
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

}  // namespace bedsim::test
