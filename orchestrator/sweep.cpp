#include "sweep.hpp"

#include <signal.h>

#include <fmt/format.h>
#include <toml++/toml.h>

#include <atomic>
#include <cctype>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "bedsim/wire/recording.hpp"
#include "process.hpp"

namespace bedsim::orch {

namespace fs = std::filesystem;

namespace {

std::string trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

/// Splits at commas outside quotes and brackets ([], {}).
std::vector<std::string> split_values(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  int depth = 0;
  char quote = 0;
  for (char c : s) {
    if (quote != 0) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '[' || c == '{') {
      ++depth;
    } else if (c == ']' || c == '}') {
      --depth;
    } else if (c == ',' && depth == 0) {
      out.push_back(trim(cur));
      cur.clear();
      continue;
    }
    cur += c;
  }
  out.push_back(trim(cur));
  return out;
}

std::string leaf(const std::string& key) {
  const std::size_t dot = key.rfind('.');
  return dot == std::string::npos ? key : key.substr(dot + 1);
}

std::string unquoted(const std::string& v) {
  if (v.size() >= 2 && (v.front() == '"' || v.front() == '\'') && v.back() == v.front()) {
    return v.substr(1, v.size() - 2);
  }
  return v;
}

struct Point {
  std::string dir;    // under the sweep directory
  std::string label;  // for the user and the plots
  std::vector<std::string> sets;  // the --set of this point (after the base's)
  std::string resolved;
};

struct Group {
  std::string name;
  std::vector<std::string> keys;
  std::vector<std::pair<std::size_t, std::string>> members;  // point index, label in the group
};

/// Whether every key of `sets` ("KEY=VALUE") has its VALUE in the case `base` already:
/// numbers by value (5 and 5.0 are the same conductivity), other values by their TOML text.
bool is_case_value(const toml::table& base, const std::vector<std::string>& sets) {
  for (const std::string& set : sets) {
    const std::size_t eq = set.find('=');
    const toml::node* have = base.at_path(set.substr(0, eq)).node();
    if (have == nullptr) return false;
    try {
      const toml::table given = toml::parse("v = " + set.substr(eq + 1));
      const toml::node* want = given.get("v");
      if (want == nullptr) return false;
      if (have->is_number() && want->is_number()) {
        if (have->value<double>() != want->value<double>()) return false;
        continue;
      }
      std::ostringstream a, b;
      have->visit([&a](const auto& v) { a << v; });
      want->visit([&b](const auto& v) { b << v; });
      if (a.str() != b.str()) return false;
    } catch (const std::exception&) {
      return false;
    }
  }
  return true;
}

std::atomic<int> g_signal{0};
void on_sweep_signal(int sig) { g_signal = sig; }

/// Runs argv as a child (ChildProcess: its own process group, so a Ctrl-C reaches the sweep,
/// which passes it on once; told SIGTERM if the sweep dies) writing where the sweep writes.
/// Returns its exit status (128 + signal if killed), or -1 if it could not start.
int run_child(const std::vector<std::string>& argv) {
  std::optional<ChildProcess> child;
  try {
    child.emplace(argv[0], argv, "");
  } catch (const std::exception&) {
    return -1;
  }
  bool passed_on = false;
  for (;;) {
    if (const std::optional<ExitStatus> st = child->poll()) return st->signal != 0 ? 128 + st->signal : st->code;
    if (g_signal != 0 && !passed_on) {
      child->signal(g_signal == SIGINT ? SIGINT : SIGTERM);
      passed_on = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

std::string json_list(const std::vector<std::string>& items) {
  std::string s = "[";
  for (std::size_t i = 0; i < items.size(); ++i) s += (i ? ", " : "") + json_quoted(items[i]);
  return s + "]";
}

}  // namespace

Variation parse_variation(const std::string& text) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw std::invalid_argument(fmt::format(
        "--vary {}: expected KEY=V1,V2,... (a case key, or keys joined by '+' that take the same "
        "values, e.g. fluid.openfoam.inlet_temperature+walls.bottom.temperature=373.15,423.15)",
        text));
  }
  Variation v;
  std::string keys = text.substr(0, eq);
  for (std::size_t start = 0;;) {
    const std::size_t plus = keys.find('+', start);
    const std::string key = trim(keys.substr(start, plus == std::string::npos ? std::string::npos : plus - start));
    bool ok = !key.empty() && key.front() != '.' && key.back() != '.';
    for (char c : key) ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-');
    if (!ok) {
      throw std::invalid_argument(fmt::format(
          "--vary {}: '{}' is not a case key (dotted names of letters, digits, '_' and '-', as "
          "in `bedsim keys` and docs/case-format.md)",
          text, key));
    }
    v.keys.push_back(key);
    if (plus == std::string::npos) break;
    start = plus + 1;
  }
  v.values = split_values(text.substr(eq + 1));
  std::set<std::string> seen;
  for (const std::string& value : v.values) {
    if (value.empty()) {
      throw std::invalid_argument(fmt::format("--vary {}: an empty value (expected V1,V2,... as "
                                              "TOML values, strings in quotes)",
                                              text));
    }
    if (!seen.insert(value).second) {
      throw std::invalid_argument(fmt::format("--vary {}: the value {} is given twice", text, value));
    }
  }
  return v;
}

std::string value_slug(const std::string& value) {
  std::string s;
  for (char c : unquoted(value)) {
    const bool keep = std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '+';
    s += keep ? c : '_';
  }
  return s.empty() ? std::string("_") : s;
}

int sweep_command(const SweepOptions& o) {
  // 1. The points, each checked as `bedsim run` would check it, before anything runs.
  std::vector<Variation> vars;
  try {
    for (const std::string& text : o.varies) vars.push_back(parse_variation(text));
  } catch (const std::invalid_argument& e) {
    std::cerr << "bedsim sweep: " << e.what() << "\n";
    return 2;
  }
  if (vars.empty()) {
    std::cerr << "bedsim sweep: give at least one --vary KEY=V1,V2,...\n";
    return 2;
  }
  // Group names: the keys' last parts, or whole keys where two groups would share one.
  std::map<std::string, int> leaf_count;
  for (const Variation& v : vars) ++leaf_count[leaf(v.keys[0])];
  std::vector<std::string> names;
  for (const Variation& v : vars) {
    names.push_back(leaf_count[leaf(v.keys[0])] > 1 ? v.keys[0] : leaf(v.keys[0]));
  }

  std::vector<Point> points;
  std::vector<Group> groups;
  const auto add_sets = [](Point& p, const Variation& v, const std::string& value) {
    for (const std::string& k : v.keys) p.sets.push_back(k + "=" + value);
  };
  if (o.grid) {
    Group g{"grid", {}, {}};
    for (const Variation& v : vars) g.keys.insert(g.keys.end(), v.keys.begin(), v.keys.end());
    std::vector<std::size_t> idx(vars.size(), 0);
    for (bool more = true; more;) {
      Point p;
      for (std::size_t i = 0; i < vars.size(); ++i) {
        const std::string& value = vars[i].values[idx[i]];
        add_sets(p, vars[i], value);
        p.dir += (i ? "," : "") + names[i] + "=" + value_slug(value);
        p.label += (i ? ", " : "") + names[i] + "=" + unquoted(value);
      }
      g.members.emplace_back(points.size(), p.label);
      points.push_back(p);
      more = false;
      for (std::size_t i = vars.size(); i-- > 0;) {
        if (++idx[i] < vars[i].values.size()) {
          more = true;
          break;
        }
        idx[i] = 0;
      }
    }
    groups.push_back(g);
  } else {
    for (std::size_t i = 0; i < vars.size(); ++i) {
      Group g{names[i], vars[i].keys, {}};
      for (const std::string& value : vars[i].values) {
        Point p;
        add_sets(p, vars[i], value);
        p.dir = names[i] + "=" + value_slug(value);
        p.label = names[i] + "=" + unquoted(value);
        g.members.emplace_back(points.size(), p.label);
        points.push_back(p);
      }
      groups.push_back(g);
    }
  }

  const std::string bin = executable_dir();
  std::string case_name, base_resolved;
  try {
    const CheckedCase base = check_case(o.base);
    case_name = base.name;
    base_resolved = base.resolved;
    for (Point& p : points) {
      RunOptions r = o.base;
      r.sets.insert(r.sets.end(), p.sets.begin(), p.sets.end());
      p.resolved = check_case(r).resolved;
    }
  } catch (const CaseProblem& e) {
    std::cerr << "bedsim sweep: " << e.what() << "\nbedsim sweep: nothing was run\n";
    return e.exit_status;
  }
  // One at a time, the case itself is a point of every key: one shared run, DIR/base.
  std::vector<std::size_t> unique;  // points to run, in order
  std::map<std::string, std::size_t> by_resolved, by_dir;
  std::vector<std::size_t> same_as(points.size());
  toml::table base_table;
  try {
    base_table = toml::parse(base_resolved);
  } catch (const std::exception& e) {
    std::cerr << "bedsim sweep: the resolved case does not parse: " << e.what() << "\n";
    return 3;
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!o.grid && (points[i].resolved == base_resolved || is_case_value(base_table, points[i].sets))) {
      points[i].dir = "base";
      points[i].resolved = base_resolved;
    }
    const auto [it, fresh] = by_resolved.emplace(points[i].resolved, i);
    if (!fresh && points[it->second].dir != points[i].dir) {
      std::cerr << fmt::format("bedsim sweep: {} and {} are the same run (the same resolved "
                               "case); nothing was run\n",
                               points[it->second].label, points[i].label);
      return 2;
    }
    same_as[i] = it->second;
    if (!fresh) continue;
    if (!by_dir.emplace(points[i].dir, i).second) {
      std::cerr << fmt::format("bedsim sweep: {} and {} would share the directory {}: give "
                               "values that differ in more than quotes and punctuation; nothing "
                               "was run\n",
                               points[by_dir[points[i].dir]].label, points[i].label, points[i].dir);
      return 2;
    }
    unique.push_back(i);
  }

  // 2. sweep.json: what the sweep is (not how far it got: each point's run.json says that).
  std::string j = "{\n";
  j += fmt::format("  \"bedsim_sweep\": 1,\n  \"case\": {},\n  \"case_name\": {},\n",
                   json_quoted(fs::absolute(o.base.case_file).lexically_normal().string()),
                   json_quoted(case_name));
  j += fmt::format("  \"mode\": {},\n  \"base_sets\": {},\n  \"fluid\": {},\n  \"end_time\": {},\n"
                   "  \"threads\": {},\n",
                   json_quoted(o.grid ? "grid" : "one-at-a-time"), json_list(o.base.sets),
                   json_quoted(o.base.fluid), o.base.end_time > 0 ? fmt::format("{}", o.base.end_time) : "null",
                   o.base.threads);
  if (!o.base.from.empty()) {
    j += fmt::format("  \"from\": {},\n", json_quoted(fs::absolute(o.base.from).lexically_normal().string()));
  }
  j += "  \"groups\": [\n";
  for (std::size_t g = 0; g < groups.size(); ++g) {
    j += fmt::format("    {{\"name\": {}, \"keys\": {}, \"points\": [", json_quoted(groups[g].name),
                     json_list(groups[g].keys));
    for (std::size_t m = 0; m < groups[g].members.size(); ++m) {
      const Point& p = points[same_as[groups[g].members[m].first]];
      j += fmt::format("{}{{\"dir\": {}, \"label\": {}}}", m ? ", " : "", json_quoted(p.dir),
                       json_quoted(groups[g].members[m].second + (p.dir == "base" ? " (the case)" : "")));
    }
    j += fmt::format("]}}{}\n", g + 1 < groups.size() ? "," : "");
  }
  j += "  ],\n  \"points\": [\n";
  for (std::size_t u = 0; u < unique.size(); ++u) {
    const Point& p = points[unique[u]];
    j += fmt::format("    {{\"dir\": {}, \"sets\": {}, \"resolved_crc32\": {}}}{}\n", json_quoted(p.dir),
                     json_list(p.dir == "base" ? std::vector<std::string>{} : p.sets),
                     wire::crc32(p.resolved), u + 1 < unique.size() ? "," : "");
  }
  j += "  ]\n}\n";

  const fs::path out = o.base.out_dir.empty() ? fs::path("runs") / (case_name + "-sweep") : fs::path(o.base.out_dir);
  const fs::path index = out / "sweep.json";
  bool continuing = false;
  if (fs::exists(out) && !fs::is_empty(out)) {
    std::string old;
    if (fs::exists(index)) {
      std::ifstream in(index, std::ios::binary);
      std::ostringstream s;
      s << in.rdbuf();
      old = s.str();
    }
    if (old == j) {
      continuing = true;
    } else if (o.force) {
      fs::remove_all(out);
    } else {
      std::cerr << fmt::format(
          "bedsim sweep: {} holds {}; nothing was changed. Run the same command as before to "
          "continue that sweep, choose another --out, or --force to replace it\n",
          out.string(),
          old.empty() ? "something else (no sweep.json)"
                      : "another sweep (its sweep.json differs: another case, other values, or "
                        "other options)");
      return 2;
    }
  }
  try {
    fs::create_directories(out);
    if (!continuing) write_file_atomically(index.string(), j);
  } catch (const std::exception& e) {
    std::cerr << "bedsim sweep: " << e.what() << "\n";
    return 3;
  }
  std::cerr << fmt::format("bedsim sweep: {} runs of {} ({}) into {}{}\n", unique.size(), case_name,
                           o.grid ? "every combination" : "one key at a time", out.string(),
                           continuing ? ", continuing the sweep there" : "");

  // 3. The points, one after the other.
  struct sigaction sa {};
  sa.sa_handler = on_sweep_signal;
  ::sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  std::vector<std::string> failed;
  const auto started = std::chrono::steady_clock::now();
  for (std::size_t u = 0; u < unique.size(); ++u) {
    const Point& p = points[unique[u]];
    const fs::path dir = out / p.dir;
    const std::string status = run_json_field(dir.string(), "status");
    const std::string head = fmt::format("bedsim sweep: point {} of {}, {}", u + 1, unique.size(),
                                         p.dir == "base" ? "the case itself" : p.label);
    if (status == "done") {
      std::cerr << head << ": done already, kept (" << dir.string() << ")\n";
      continue;
    }
    std::vector<std::string> argv;
    if (fs::exists(dir / "checkpoints" / "latest")) {
      std::cerr << head << ": resuming " << dir.string() << " from its checkpoint\n";
      argv = {bin + "/bedsim", "resume", dir.string()};
    } else {
      if (fs::exists(dir)) {
        // A start that ended before its first checkpoint: kept aside, not overwritten.
        fs::path aside;
        for (int n = 1; fs::exists(aside = fs::path(dir.string() + fmt::format(".attempt-{}", n))); ++n) {
        }
        fs::rename(dir, aside);
        std::cerr << fmt::format("{}: an earlier start ended before its first checkpoint ({}); "
                                 "kept as {}\n",
                                 head, status.empty() ? "no run.json" : status, aside.string());
      }
      std::cerr << head << ": running into " << dir.string() << "\n";
      argv = {bin + "/bedsim", "run", o.base.case_file, "--out", dir.string()};
      for (const std::string& s : o.base.sets) argv.insert(argv.end(), {"--set", s});
      for (const std::string& s : p.sets) argv.insert(argv.end(), {"--set", s});
      if (!o.base.fluid.empty()) argv.insert(argv.end(), {"--fluid", o.base.fluid});
      if (o.base.end_time > 0) argv.insert(argv.end(), {"--end-time", fmt::format("{:.17g}", o.base.end_time)});
      if (o.base.threads > 0) argv.insert(argv.end(), {"--threads", std::to_string(o.base.threads)});
      if (!o.base.from.empty()) argv.insert(argv.end(), {"--from", o.base.from});
    }
    const int rc = run_child(argv);
    if (g_signal != 0 || rc == 130) {
      std::cerr << fmt::format("bedsim sweep: interrupted during point {} of {} ({}); run the same "
                               "command again to continue: finished points are kept, this one "
                               "resumes from its last checkpoint\n",
                               u + 1, unique.size(), dir.string());
      return 130;
    }
    if (rc != 0) {
      failed.push_back(fmt::format("{} (exit {}{})", dir.string(), rc,
                                   rc == -1 ? ": could not start " + argv[0] : std::string()));
      std::cerr << fmt::format("{}: failed with exit status {}; going on with the next point\n", head, rc);
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  // 4. The plots, overlaid per varied key.
  if (o.plot && failed.size() < unique.size()) {
    std::vector<std::string> plot = {"/usr/bin/python3", bin + "/bedsim_plot.py", out.string()};
    plot.insert(plot.end(), o.plot_args.begin(), o.plot_args.end());
    const int rc = run_child(plot);
    if (rc != 0) {
      std::cerr << fmt::format("bedsim sweep: the plots failed (exit {}); the runs are complete: "
                               "`bedsim plot {}` tries again\n",
                               rc, out.string());
    }
  }
  if (!failed.empty()) {
    std::cerr << fmt::format("bedsim sweep: {} of {} points failed (their logs/ and run.json say "
                             "why):\n",
                             failed.size(), unique.size());
    for (const std::string& f : failed) std::cerr << "  " << f << "\n";
    return 3;
  }
  std::cerr << fmt::format("bedsim sweep: {} points done ({:.0f} s this sitting); results in {}, "
                           "plots in {}\n",
                           unique.size(), wall, out.string(), (out / "plots").string());
  return 0;
}

}  // namespace bedsim::orch
