// Issue 11's machinery through the real commands: a sweep of the contact model's multi-sphere
// count on a short pour of the fixed bed, charted as error against cost (bedsim sweep
// --measures, bedsim plot --measures/--reference/--reference-value). The chart's numbers are
// recomputed here from the points' own series.csv and run.json.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "support/csv.hpp"
#include "support/process_runner.hpp"

namespace bedsim::test {
namespace {

namespace fs = std::filesystem;

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

struct Row {
  double wall = 0.0;
  std::map<std::string, double> value, error;
  std::map<std::string, int> pareto;
};

// speed_accuracy.csv: run, wall_seconds, measures..., error_..., pareto_...
std::map<std::string, Row> read_chart(const fs::path& p) {
  std::ifstream in(p);
  std::string line, cell;
  std::getline(in, line);
  std::vector<std::string> header;
  for (std::stringstream hs(line); std::getline(hs, cell, ',');) header.push_back(cell);
  if (!header.empty() && !header.back().empty() && header.back().back() == '\r') header.back().pop_back();
  std::map<std::string, Row> rows;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::string label;
    std::getline(ls, label, ',');
    Row r;
    for (std::size_t k = 1; k < header.size() && std::getline(ls, cell, ','); ++k) {
      const double v = std::strtod(cell.c_str(), nullptr);
      const std::string& h = header[k];
      if (h == "wall_seconds") r.wall = v;
      else if (h.rfind("error_", 0) == 0) r.error[h.substr(6)] = v;
      else if (h.rfind("pareto_", 0) == 0) r.pareto[h.substr(7)] = static_cast<int>(v);
      else r.value[h] = v;
    }
    rows[label] = r;
  }
  return rows;
}

double wall_of(const fs::path& run) {
  const std::string j = read_file(run / "run.json");
  const std::size_t at = j.find("\"wall_seconds\": ");
  return at == std::string::npos ? std::nan("") : std::strtod(j.c_str() + at + 16, nullptr);
}

double last(const fs::path& run, const std::string& col) {
  const Csv s = read_csv(run / "series.csv");
  return s[col][s.rows - 1];
}

// Pareto: no other point is at least as good in both cost and error and better in one.
void expect_pareto_consistent(const std::map<std::string, Row>& rows, const std::string& m,
                              const std::string& excluded) {
  for (const auto& [name, r] : rows) {
    if (name == excluded) continue;
    bool dominated = false;
    for (const auto& [other, o] : rows) {
      if (other == name || other == excluded) continue;
      const double eo = o.error.at(m), er = r.error.at(m);
      if (o.wall <= r.wall && eo <= er && (o.wall < r.wall || eo < er)) dominated = true;
    }
    EXPECT_EQ(r.pareto.at(m), dominated ? 0 : 1) << name << " " << m;
  }
}

// Scenario: `bedsim sweep` of 150 pins poured into the fixed-bed box (no gas, no settling,
// 0.08 s) with the multi-sphere contact model at 1, 3 (the case with the sets: `base`) and 6
// spheres, measures
// packing_fraction and coordination_number. Expectations:
// - every point ran with its clump (bedsim's model line names the count);
// - speed_accuracy.csv has each point's wall time (run.json's) and last-row measures (its
//   series.csv's), the errors |m - m_ref| / |m_ref| against the costliest point by default,
//   and Pareto flags that follow the definition; speed_accuracy.png is a PNG;
// - `bedsim plot` of the sweep with --reference spheres=1 and --reference-value
//   coordination_number=4 takes those references instead;
// - a measure that is not a column, and --reference-value without --measures, are refused
//   naming what is wrong.
TEST(SpeedAccuracy, SweepOfTheSphereCountChartsErrorAgainstCost) {
  TempDir tmp;
  const fs::path out = tmp.path() / "sweep";
  const std::vector<std::string> argv = {
      bin("bedsim"), "sweep", source("cases/fixed-bed/fixed-bed.toml"), "--out", out.string(),
      "--fluid", "none", "--vary", "particles.pins.spheres=1,3,6",
      "--set", "particles.pins.contact_model=\"multisphere\"", "--set", "particles.pins.spheres=3",
      "--set", "particles.pins.count=150",
      "--set", "particles.pins.insertion.hi=[0.05, 0.05, 0.04]", "--set", "settle.enabled=false",
      "--set", "run.end_time=0.08", "--set", "run.output_interval=0.02", "--set", "run.threads=1",
      "--measures", "packing_fraction,coordination_number"};
  const ProcessResult r = run_process(argv, 600);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // The case with the sets has 3 spheres: that point is the shared run `base`.
  const std::vector<std::string> points = {"spheres=1", "base", "spheres=6"};
  std::map<std::string, double> wall, pf, cn;
  std::string costliest;
  for (const std::string& p : points) {
    ASSERT_TRUE(fs::exists(out / p / "series.csv")) << p << "\n" << r.output;
    const std::string n = p == "base" ? "3" : p.substr(8);
    EXPECT_TRUE(contains(read_file(out / p / "run.json"), "multi-sphere, " + n + " sphere")) << p;
    wall[p] = wall_of(out / p);
    pf[p] = last(out / p, "packing_fraction");
    cn[p] = last(out / p, "coordination_number");
    if (costliest.empty() || wall[p] > wall[costliest]) costliest = p;
  }
  const fs::path chart = out / "plots" / "speed_accuracy.csv";
  ASSERT_TRUE(fs::exists(chart)) << r.output;
  const std::string png = read_file(out / "plots" / "speed_accuracy.png").substr(0, 8);
  EXPECT_EQ(png, std::string("\x89PNG\r\n\x1a\n", 8));
  std::map<std::string, Row> rows = read_chart(chart);
  ASSERT_EQ(rows.size(), points.size());
  for (const std::string& p : points) {
    const Row& row = rows.at(p);
    EXPECT_NEAR(row.wall, wall[p], 1e-5 * wall[p]) << p;
    EXPECT_NEAR(row.value.at("packing_fraction"), pf[p], 1e-9) << p;
    EXPECT_NEAR(row.value.at("coordination_number"), cn[p], 1e-9) << p;
    EXPECT_NEAR(row.error.at("packing_fraction"), std::fabs(pf[p] - pf[costliest]) / pf[costliest], 1e-5) << p;
    EXPECT_NEAR(row.error.at("coordination_number"), std::fabs(cn[p] - cn[costliest]) / cn[costliest], 1e-5) << p;
  }
  expect_pareto_consistent(rows, "packing_fraction", costliest);

  const ProcessResult again = run_process(
      {bin("bedsim"), "plot", out.string(), "--measures", "packing_fraction,coordination_number",
       "--reference", "spheres=1", "--reference-value", "coordination_number=4"},
      300);
  ASSERT_EQ(again.exit_code, 0) << again.output;
  rows = read_chart(chart);
  for (const std::string& p : points) {
    EXPECT_NEAR(rows.at(p).error.at("packing_fraction"), std::fabs(pf[p] - pf["spheres=1"]) / pf["spheres=1"], 1e-5) << p;
    EXPECT_NEAR(rows.at(p).error.at("coordination_number"), std::fabs(cn[p] - 4.0) / 4.0, 1e-5) << p;
  }
  expect_pareto_consistent(rows, "coordination_number", "");

  // bed_height:rise: the error against the reference's change of bed height over its run (the
  // pour falls from its insertion height), not against the height itself.
  const ProcessResult rise = run_process(
      {bin("bedsim"), "plot", out.string(), "--measures", "bed_height:rise,bed_height"}, 300);
  ASSERT_EQ(rise.exit_code, 0) << rise.output;
  rows = read_chart(chart);
  const Csv ref_series = read_csv(out / costliest / "series.csv");
  const double h_ref = ref_series["bed_height"][ref_series.rows - 1];
  const double fall = std::fabs(h_ref - ref_series["bed_height"][0]);
  ASSERT_GT(fall, 1e-3);
  for (const std::string& p : points) {
    const double h = last(out / p, "bed_height");
    EXPECT_NEAR(rows.at(p).error.at("bed_height:rise"), std::fabs(h - h_ref) / fall, 1e-5) << p;
    EXPECT_NEAR(rows.at(p).error.at("bed_height"), std::fabs(h - h_ref) / h_ref, 1e-5) << p;
  }

  const ProcessResult bad = run_process({bin("bedsim"), "plot", out.string(), "--measures", "packing"}, 120);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_TRUE(contains(bad.output, "no column packing")) << bad.output;
  const ProcessResult lone = run_process({bin("bedsim"), "plot", out.string(), "--reference-value", "x=1"}, 120);
  EXPECT_NE(lone.exit_code, 0);
  EXPECT_TRUE(contains(lone.output, "--measures")) << lone.output;
}

}  // namespace
}  // namespace bedsim::test
