// The benchmark scenes: a case file's DEM part and its settled bed, cached as a checkpoint by
// dem_scene_bench (docs/performance.md, "DEM").
#pragma once

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bedsim/config/reader.hpp"
#include "io/case_config.hpp"

namespace bedsim::bench {

/// A case file's DEM part; count > 0 replaces the particle count.
inline dem::DemCase load_case_file(const std::string& file, std::size_t count = 0) {
  auto consumed = std::make_shared<config::Consumed>();
  dem::DemCase c = dem::read_dem_case(config::load_case(file), file, consumed);
  if (count > 0) c.insertions.at(0).count = count;
  return c;
}

/// cases/<scene>/<scene>.toml's DEM part.
inline dem::DemCase load_scene(const std::string& scene, std::size_t count = 0) {
  return load_case_file(std::string(BEDSIM_SOURCE_DIR) + "/cases/" + scene + "/" + scene + ".toml",
                        count);
}

/// The particles of one snapshot of a LAMMPS/LIGGGHTS custom dump, in the order of their ids.
struct DumpBed {
  long long timestep = 0;
  std::vector<dem::Vec3> x, v, omega;  // m, m/s, rad/s
};

/// Reads the first snapshot of a custom dump ("ITEM: ATOMS id x y z vx vy vz omegax omegay
/// omegaz ...", the columns in any order, others ignored). Throws std::runtime_error naming
/// the file, the line and what was expected.
inline DumpBed read_lammps_dump(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot be read");
  auto fail = [&](std::size_t line, const std::string& what) {
    return std::runtime_error(fmt::format("{}:{}: {}", path, line, what));
  };
  DumpBed bed;
  std::string text;
  std::size_t line = 0, atoms = 0;
  bool have_atoms = false;
  while (std::getline(in, text)) {
    ++line;
    if (text.rfind("ITEM: TIMESTEP", 0) == 0) {
      if (!(in >> bed.timestep)) throw fail(line + 1, "expected the timestep");
      std::getline(in, text);
      ++line;
    } else if (text.rfind("ITEM: NUMBER OF ATOMS", 0) == 0) {
      if (!(in >> atoms) || atoms == 0) throw fail(line + 1, "expected a positive atom count");
      std::getline(in, text);
      ++line;
      have_atoms = true;
    } else if (text.rfind("ITEM: ATOMS", 0) == 0) {
      if (!have_atoms) throw fail(line, "ITEM: ATOMS before ITEM: NUMBER OF ATOMS");
      std::istringstream head(text.substr(11));
      std::vector<std::string> cols;
      for (std::string c; head >> c;) cols.push_back(c);
      const std::vector<std::string> want = {"id", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz"};
      std::vector<std::size_t> at;
      for (const std::string& w : want) {
        const auto it = std::find(cols.begin(), cols.end(), w);
        if (it == cols.end()) throw fail(line, "expected a column '" + w + "' in " + text);
        at.push_back(static_cast<std::size_t>(it - cols.begin()));
      }
      std::vector<std::pair<long long, std::size_t>> ids;
      std::vector<double> row(cols.size());
      for (std::size_t k = 0; k < atoms; ++k) {
        ++line;
        if (!std::getline(in, text)) throw fail(line, fmt::format("expected {} atom rows, found {}", atoms, k));
        std::istringstream r(text);
        for (double& value : row) {
          if (!(r >> value)) throw fail(line, fmt::format("expected {} numbers", cols.size()));
        }
        ids.emplace_back(static_cast<long long>(row[at[0]]), k);
        bed.x.emplace_back(row[at[1]], row[at[2]], row[at[3]]);
        bed.v.emplace_back(row[at[4]], row[at[5]], row[at[6]]);
        bed.omega.emplace_back(row[at[7]], row[at[8]], row[at[9]]);
      }
      std::sort(ids.begin(), ids.end());
      DumpBed sorted{bed.timestep, {}, {}, {}};
      for (const auto& id : ids) {
        sorted.x.push_back(bed.x[id.second]);
        sorted.v.push_back(bed.v[id.second]);
        sorted.omega.push_back(bed.omega[id.second]);
      }
      return sorted;
    }
  }
  throw fail(line, "no ITEM: ATOMS section");
}

/// The settled bed's checkpoint in `cache` and the tag it is written with.
inline std::string settled_file(const std::string& cache, const std::string& scene, std::size_t n) {
  return fmt::format("{}/{}-{}.state", cache, scene, n);
}
inline std::string settled_tag(const std::string& scene, std::size_t n) {
  return fmt::format("bench {} {}", scene, n);
}

}  // namespace bedsim::bench
