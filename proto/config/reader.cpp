#include "bedsim/config/reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace bedsim::config {

CaseError::CaseError(const std::string& file, const std::string& key, const std::string& message)
    : std::runtime_error(key.empty() ? fmt::format("{}: {}", file, message)
                                     : fmt::format("{}: key '{}': {}", file, key, message)),
      file_(file),
      key_(key) {}

toml::table parse_case(const std::string& text, const std::string& file) {
  try {
    return toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    throw CaseError(file, "",
                    fmt::format("line {}, column {}: TOML syntax error: {}",
                                e.source().begin.line, e.source().begin.column, e.description()));
  }
}

toml::table load_case(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CaseError(path, "", "cannot open the case file (does it exist and is it readable?)");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_case(text.str(), path);
}

std::string apply_override(toml::table& root, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw CaseError("--set", assignment, "expected KEY=VALUE, e.g. --set dem.dt=1e-5");
  }
  std::string key = assignment.substr(0, eq);
  std::string value = assignment.substr(eq + 1);
  key.erase(std::remove_if(key.begin(), key.end(), ::isspace), key.end());
  toml::table parsed;
  try {
    parsed = toml::parse(std::string_view("v = " + value), std::string_view("--set"));
  } catch (const toml::parse_error&) {
    // A bare word (e.g. --set fluid.backend=builtin) is a string.
    toml::table t;
    t.insert("v", value);
    parsed = std::move(t);
  }
  toml::table* table = &root;
  std::size_t start = 0;
  while (true) {
    const auto dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos
                                                                         : dot - start);
    if (part.empty()) throw CaseError("--set", key, "empty component in the key");
    if (dot == std::string::npos) {
      table->insert_or_assign(part, *parsed.get("v"));
      break;
    }
    toml::node* next = table->get(part);
    if (next == nullptr) {
      table->insert(part, toml::table{});
      next = table->get(part);
    }
    if (!next->is_table()) {
      throw CaseError("--set", key, fmt::format("'{}' is a value, not a table", part));
    }
    table = next->as_table();
    start = dot + 1;
  }
  return key;
}

std::string to_toml(const toml::table& root) {
  std::ostringstream out;
  out << root << '\n';
  return out.str();
}

Reader Reader::root(const toml::table& table, std::string file, const std::vector<KeySpec>& specs,
                    std::shared_ptr<Consumed> consumed) {
  return Reader(&table, std::move(file), "", "", &specs, std::move(consumed));
}

Reader::Reader(const toml::table* table, std::string file, std::string prefix,
               std::string spec_prefix, const std::vector<KeySpec>* specs,
               std::shared_ptr<Consumed> consumed)
    : table_(table),
      file_(std::move(file)),
      prefix_(std::move(prefix)),
      spec_prefix_(std::move(spec_prefix)),
      specs_(specs),
      consumed_(std::move(consumed)) {}

std::string Reader::full(std::string_view key) const {
  if (key.empty()) return prefix_;
  return prefix_.empty() ? std::string(key) : prefix_ + "." + std::string(key);
}

const KeySpec& Reader::spec(std::string_view key) const {
  const std::string path = spec_prefix_.empty() ? std::string(key)
                                                : spec_prefix_ + "." + std::string(key);
  for (const KeySpec& s : *specs_) {
    if (s.path == path) return s;
  }
  throw std::logic_error("case key '" + path + "' is read but not documented in the key table");
}

const toml::node* Reader::node(std::string_view key) const {
  spec(key);
  if (table_ == nullptr) return nullptr;
  const toml::node* n = table_->get(key);
  if (n != nullptr) consumed_->mark(full(key));
  return n;
}

std::string Reader::where(std::string_view key) const {
  const toml::node* n = table_ ? table_->get(key) : nullptr;
  if (n != nullptr && n->source().begin.line > 0) {
    return fmt::format("{}:{}", file_, n->source().begin.line);
  }
  return file_;
}

void Reader::fail(std::string_view key, const std::string& message) const {
  throw CaseError(where(key), full(key), message);
}

bool Reader::has(std::string_view key) const {
  spec(key);
  return table_ != nullptr && table_->get(key) != nullptr;
}

double Reader::to_number(const toml::node& n, std::string_view key) const {
  if (n.is_floating_point()) return n.as_floating_point()->get();
  if (n.is_integer()) return static_cast<double>(n.as_integer()->get());
  std::ostringstream found;
  found << n.type();
  fail(key, fmt::format("expected a number ({}), found a {}", spec(key).unit, found.str()));
}

double Reader::number(std::string_view key, double default_value) const {
  const toml::node* n = node(key);
  if (n == nullptr) return default_value;
  const double v = to_number(*n, key);
  if (!std::isfinite(v)) fail(key, "expected a finite number, found " + std::to_string(v));
  return v;
}

double Reader::number(std::string_view key) const {
  if (!has(key)) fail(key, fmt::format("required key is missing: {} ({})", spec(key).description, spec(key).unit));
  return number(key, 0.0);
}

std::int64_t Reader::integer(std::string_view key, std::int64_t default_value) const {
  const toml::node* n = node(key);
  if (n == nullptr) return default_value;
  if (!n->is_integer()) fail(key, "expected an integer");
  return n->as_integer()->get();
}

bool Reader::flag(std::string_view key, bool default_value) const {
  const toml::node* n = node(key);
  if (n == nullptr) return default_value;
  if (!n->is_boolean()) fail(key, "expected true or false");
  return n->as_boolean()->get();
}

std::string Reader::text(std::string_view key, const std::string& default_value) const {
  const toml::node* n = node(key);
  if (n == nullptr) return default_value;
  if (!n->is_string()) fail(key, "expected a string in quotes");
  return n->as_string()->get();
}

std::string Reader::text(std::string_view key) const {
  if (!has(key)) fail(key, fmt::format("required key is missing: {}", spec(key).description));
  return text(key, "");
}

std::string Reader::choice(std::string_view key, const std::string& default_value,
                           const std::vector<std::string>& choices) const {
  const std::string v = text(key, default_value);
  if (std::find(choices.begin(), choices.end(), v) == choices.end()) {
    fail(key, fmt::format("'{}' is not one of: {}", v, fmt::join(choices, ", ")));
  }
  return v;
}

std::vector<double> Reader::numbers(std::string_view key) const {
  const toml::node* n = node(key);
  if (n == nullptr) fail(key, fmt::format("required key is missing: {}", spec(key).description));
  if (!n->is_array()) fail(key, "expected an array of numbers, e.g. [0.0, 1.0]");
  std::vector<double> out;
  for (const toml::node& e : *n->as_array()) {
    if (!(e.is_floating_point() || e.is_integer())) fail(key, "expected only numbers in the array");
    out.push_back(e.is_integer() ? static_cast<double>(e.as_integer()->get())
                                 : e.as_floating_point()->get());
    if (!std::isfinite(out.back())) fail(key, "expected finite numbers");
  }
  return out;
}

std::array<double, 3> Reader::vector3(std::string_view key,
                                      const std::array<double, 3>& d) const {
  if (!has(key)) {
    node(key);
    return d;
  }
  const std::vector<double> v = numbers(key);
  if (v.size() != 3) {
    fail(key, fmt::format("expected 3 numbers [x, y, z] ({}), found {}", spec(key).unit, v.size()));
  }
  return {v[0], v[1], v[2]};
}

std::array<double, 3> Reader::vector3(std::string_view key) const {
  if (!has(key)) fail(key, fmt::format("required key is missing: {}", spec(key).description));
  return vector3(key, {0.0, 0.0, 0.0});
}

Reader Reader::table(std::string_view key, bool required) const {
  const toml::node* n = node(key);
  const std::string sp = spec_prefix_.empty() ? std::string(key)
                                              : spec_prefix_ + "." + std::string(key);
  if (n == nullptr) {
    if (required) fail(key, fmt::format("required table [{}] is missing", full(key)));
    return Reader(nullptr, file_, full(key), sp, specs_, consumed_);
  }
  if (!n->is_table()) fail(key, fmt::format("expected a table [{}]", full(key)));
  return Reader(n->as_table(), file_, full(key), sp, specs_, consumed_);
}

std::vector<std::string> Reader::table_names() const {
  std::vector<std::string> names;
  if (table_ == nullptr) return names;
  for (const auto& [k, v] : *table_) {
    if (v.is_table()) names.emplace_back(k.str());
  }
  return names;
}

Reader Reader::named_table(const std::string& name) const {
  const toml::node* n = table_ ? table_->get(name) : nullptr;
  if (n == nullptr || !n->is_table()) {
    throw CaseError(file_, full(name), "expected a table");
  }
  consumed_->mark(full(name));
  return Reader(n->as_table(), file_, full(name), spec_prefix_ + ".<name>", specs_, consumed_);
}

void Reader::finish() const {
  if (table_ == nullptr) return;
  for (const auto& [k, v] : *table_) {
    const std::string key = full(k.str());
    if (!consumed_->has(key)) {
      std::vector<std::string> accepted;
      const std::string sp = spec_prefix_.empty() ? "" : spec_prefix_ + ".";
      for (const KeySpec& s : *specs_) {
        const std::string path(s.path);
        if (path.rfind(sp, 0) == 0 && path.find('.', sp.size()) == std::string::npos) {
          accepted.push_back(path.substr(sp.size()));
        }
      }
      throw CaseError(where(k.str()), key,
                      fmt::format("unknown key; [{}] accepts: {}",
                                  prefix_.empty() ? "top level" : prefix_,
                                  accepted.empty() ? std::string("no keys")
                                                   : fmt::format("{}", fmt::join(accepted, ", "))));
    }
    if (v.is_table()) {
      const std::string name(k.str());  // (a structured binding is not captured in C++17)
      const std::string sub_spec = [&] {
        const std::string direct = (spec_prefix_.empty() ? "" : spec_prefix_ + ".") + name;
        for (const KeySpec& s : *specs_) {
          if (s.path == direct) return direct;
        }
        return (spec_prefix_.empty() ? "" : spec_prefix_ + ".") + std::string("<name>");
      }();
      Reader(v.as_table(), file_, key, sub_spec, specs_, consumed_).finish();
    }
  }
}

double Reader::positive(std::string_view key, double value) const {
  if (!(value > 0.0)) fail(key, fmt::format("expected a positive value ({}), found {}", spec(key).unit, value));
  return value;
}

double Reader::non_negative(std::string_view key, double value) const {
  if (!(value >= 0.0)) fail(key, fmt::format("expected a value >= 0 ({}), found {}", spec(key).unit, value));
  return value;
}

double Reader::in_range(std::string_view key, double value, double lo, double hi,
                        bool lo_open) const {
  const bool ok = (lo_open ? value > lo : value >= lo) && value <= hi;
  if (!ok) {
    fail(key, fmt::format("expected a value in {}{}, {}], found {}", lo_open ? "(" : "[", lo, hi,
                          value));
  }
  return value;
}

std::string markdown(const std::vector<KeySpec>& specs, const std::string& title) {
  std::string out = "### " + title + "\n\n" + "| key | type | unit | default | meaning |\n|---|---|---|---|---|\n";
  for (const KeySpec& s : specs) {
    out += fmt::format("| `{}` | {} | {} | {} | {} |\n", s.path, s.type, s.unit, s.default_value,
                       s.description);
  }
  return out + "\n";
}

}  // namespace bedsim::config
