// The benchmark scenes: a case file's DEM part and its settled bed, cached as a checkpoint by
// dem_scene_bench (docs/performance.md, "DEM").
#pragma once

#include <fmt/format.h>

#include <memory>
#include <string>

#include "bedsim/config/reader.hpp"
#include "io/case_config.hpp"

namespace bedsim::bench {

/// cases/<scene>/<scene>.toml's DEM part; count > 0 replaces the particle count.
inline dem::DemCase load_scene(const std::string& scene, std::size_t count = 0) {
  const std::string file = std::string(BEDSIM_SOURCE_DIR) + "/cases/" + scene + "/" + scene + ".toml";
  auto consumed = std::make_shared<config::Consumed>();
  dem::DemCase c = dem::read_dem_case(config::load_case(file), file, consumed);
  if (count > 0) c.insertions.at(0).count = count;
  return c;
}

/// The settled bed's checkpoint in `cache` and the tag it is written with.
inline std::string settled_file(const std::string& cache, const std::string& scene, std::size_t n) {
  return fmt::format("{}/{}-{}.state", cache, scene, n);
}
inline std::string settled_tag(const std::string& scene, std::size_t n) {
  return fmt::format("bench {} {}", scene, n);
}

}  // namespace bedsim::bench
