// bedsim-dem: the DEM heat-transfer server of bedsim, and a shape calculator.
//
//   bedsim-dem serve --endpoint EP --case FILE --case-hash H --out DIR [--threads N]
//                    [--resume CHECKPOINT]        the DEM side of a coupled run
//   bedsim-dem shape --a A --b B --c C [--s1 S1] [--s2 S2]   shape properties as JSON (SI)
//   bedsim-dem check CASE [--json]               validate the DEM sections, report limits
//   bedsim-dem keys [--markdown]                 the DEM's case keys
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <iostream>

#include "io/case_config.hpp"
#include "server/dem_check.hpp"
#include "server/dem_server.hpp"
#include "shape/superellipsoid.hpp"

namespace {

int shape_command(double a, double b, double c, double s1, double s2) {
  using bedsim::dem::Shape;
  using bedsim::dem::Vec3;
  try {
    const Shape shape({a, b, c, s1, s2});
    const Vec3 I = shape.inertia_per_density();
    fmt::print(
        "{{\n  \"a\": {:.17g}, \"b\": {:.17g}, \"c\": {:.17g}, \"s1\": {:.17g}, \"s2\": {:.17g},\n"
        "  \"volume\": {:.10g},\n  \"surface_area\": {:.10g},\n"
        "  \"inertia_per_density\": [{:.10g}, {:.10g}, {:.10g}],\n"
        "  \"equivalent_diameter\": {:.10g},\n  \"sphericity\": {:.10g},\n"
        "  \"crosswise_sphericity_flow_along_axis\": {:.10g},\n"
        "  \"crosswise_sphericity_flow_across_axis\": {:.10g},\n"
        "  \"projected_area_along_axis\": {:.10g},\n  \"projected_area_across_axis\": {:.10g},\n"
        "  \"bounding_radius\": {:.10g},\n  \"units\": \"SI: m, m^2, m^3, m^5\"\n}}\n",
        a, b, c, s1, s2, shape.volume(), shape.surface_area(), I.x(), I.y(), I.z(),
        shape.equivalent_diameter(), shape.sphericity(), shape.crosswise_sphericity(Vec3::UnitZ()),
        shape.crosswise_sphericity(Vec3::UnitX()), shape.projected_area(Vec3::UnitZ()),
        shape.projected_area(Vec3::UnitX()), shape.bounding_radius());
    return 0;
  } catch (const std::invalid_argument& e) {
    fmt::print(stderr, "bedsim-dem shape: {}\n", e.what());
    return 2;
  }
}

}  // namespace

int main(int argc, char** argv) {
  auto logger = spdlog::stderr_color_st("bedsim-dem");
  logger->set_pattern("[bedsim-dem %L] %v");
  spdlog::set_default_logger(logger);

  CLI::App app{"bedsim-dem: the DEM heat-transfer server of bedsim"};
  app.require_subcommand(1);

  bedsim::dem::ServeOptions serve;
  CLI::App* serve_cmd = app.add_subcommand("serve", "Run the DEM side of a coupled run");
  serve_cmd->add_option("--endpoint", serve.endpoint, "Hub endpoint (ipc:// or tcp://)")->required();
  serve_cmd->add_option("--case", serve.case_file, "Resolved case file (TOML)")->required();
  serve_cmd->add_option("--case-hash", serve.case_hash, "SHA-256 of the resolved case")->required();
  serve_cmd->add_option("--out", serve.output_dir, "Run directory")->required();
  serve_cmd->add_option("--threads", serve.threads, "OpenMP threads")->check(CLI::PositiveNumber);
  serve_cmd->add_option("--resume", serve.resume_from, "Checkpoint file to resume from");
  serve_cmd->add_option("--start-hash", serve.start_hash,
                        "The --resume checkpoint is another run's, of this case hash: start this "
                        "case from its particles, the contacts afresh (bedsim run --from)")
      ->needs("--resume");
  serve_cmd->add_option("--start-time", serve.start_time,
                        "With --start-hash: the checkpoint's simulated time, s (the clock restarts "
                        "there at this case's dem.dt)")
      ->needs("--start-hash");
  serve_cmd->add_option("--heartbeat-interval-ms", serve.heartbeat_interval_ms);
  serve_cmd->add_option("--heartbeat-timeout-ms", serve.heartbeat_timeout_ms);
  serve_cmd->add_option("--step-timeout-ms", serve.step_timeout_ms);
  serve_cmd->add_flag("--force-limits", serve.force_limits,
                      "Hard coupling limits at run start are warnings (bedsim run --force)");

  double a = 0, b = 0, c = 0, s1 = 2, s2 = 2;
  CLI::App* shape_cmd = app.add_subcommand("shape", "Print the properties of a super-ellipsoid (SI) as JSON");
  shape_cmd->add_option("--a", a, "Semi-axis along x, m")->required();
  shape_cmd->add_option("--b", b, "Semi-axis along y, m")->required();
  shape_cmd->add_option("--c", c, "Semi-axis along z (axis), m")->required();
  shape_cmd->add_option("--s1", s1, "Axial blockiness (>= 2)");
  shape_cmd->add_option("--s2", s2, "Cross-section blockiness (>= 2)");

  std::string check_case;
  bool check_json = false;
  CLI::App* check_cmd = app.add_subcommand("check", "Validate the DEM sections of a case and report limits");
  check_cmd->add_option("case", check_case, "Case file")->required();
  check_cmd->add_flag("--json", check_json, "Machine-readable report");
  bool check_force = false;
  check_cmd->add_flag("--force", check_force, "Hard limits are warnings (bedsim run --force)");

  bool markdown = false;
  CLI::App* keys_cmd = app.add_subcommand("keys", "List the DEM's case keys");
  keys_cmd->add_flag("--markdown", markdown, "As a Markdown table");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (*shape_cmd) return shape_command(a, b, c, s1, s2);
  if (*keys_cmd) {
    if (markdown) {
      std::cout << bedsim::config::markdown(bedsim::dem::dem_keys(), "DEM keys (bedsim-dem)");
    } else {
      for (const auto& k : bedsim::dem::dem_keys()) {
        std::cout << k.path << "  [" << k.type << ", " << k.unit << ", default " << k.default_value
                  << "]  " << k.description << "\n";
      }
    }
    return 0;
  }
  if (*check_cmd) return bedsim::dem::check_command(check_case, check_json, check_force);
  return bedsim::dem::serve(serve);
}
