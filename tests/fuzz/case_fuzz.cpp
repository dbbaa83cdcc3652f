// Fuzz target: a case file as bedsim and bedsim-dem read it: TOML, then bedsim's own sections
// ([case] [run] [fluid], read_run_settings) and the DEM's (read_dem_case: materials, particles
// with their shapes and insertion regions, walls, DEM, heat, coupling, settling). Only a TOML
// parse error or a config::CaseError (naming the file, the key and what was expected) may come
// out.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "bedsim/config/reader.hpp"
#include "case_file.hpp"
#include "io/case_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  toml::table root;
  try {
    root = toml::parse(text, std::string_view("fuzz.toml"));
  } catch (const toml::parse_error&) {
    return 0;
  }
  try {
    bedsim::orch::LoadedCase loaded;
    loaded.file = "fuzz.toml";
    loaded.directory = "/tmp";
    loaded.table = root;
    (void)bedsim::orch::read_run_settings(loaded);
  } catch (const bedsim::config::CaseError&) {
  }
  try {
    (void)bedsim::dem::read_dem_case(root, "fuzz.toml",
                                     std::make_shared<bedsim::config::Consumed>());
  } catch (const bedsim::config::CaseError&) {
  }
  return 0;
}
