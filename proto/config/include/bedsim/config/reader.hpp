// Reading a case file (TOML) against a table of documented keys.
//
// Every key a program reads must be listed in its KeySpec table (the one source of truth of
// docs/case-format.md, which is generated from these tables); reading a key that is not listed
// is a programming error (std::logic_error), and a key in the file that no reader consumed is a
// user error (CaseError: "unknown key"). Errors name the file, the line, the full key, what was
// found and what was expected.
#pragma once

#include <array>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

namespace bedsim::config {

/// One documented key. `path` uses <name> for a user-chosen table name, e.g.
/// "particles.<name>.material".
struct KeySpec {
  std::string_view path;
  std::string_view type;           // "number", "integer", "string", "bool", "vector3", "table"...
  std::string_view unit;           // SI unit, or "-"
  std::string_view default_value;  // "required" when there is none
  std::string_view description;
};

/// A user error in a case file.
class CaseError : public std::runtime_error {
 public:
  CaseError(const std::string& file, const std::string& key, const std::string& message);
  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }

 private:
  std::string file_, key_;
};

/// Parses TOML text; a syntax error becomes a CaseError naming the file and line.
toml::table parse_case(const std::string& text, const std::string& file);
/// Reads and parses a file; a missing or unreadable file is a CaseError.
toml::table load_case(const std::string& path);
/// Applies KEY=VALUE (VALUE in TOML syntax; a bare word is taken as a string) to the table,
/// creating intermediate tables. Returns the key. Throws CaseError("--set") on bad syntax.
std::string apply_override(toml::table& root, const std::string& assignment);
/// TOML text of a table (stable order: keys sorted), for the resolved case and its hash.
std::string to_toml(const toml::table& root);

/// Tracks which keys were consumed, across all readers of one file.
class Consumed {
 public:
  void mark(const std::string& key) { keys_.insert(key); }
  bool has(const std::string& key) const { return keys_.count(key) != 0; }

 private:
  std::set<std::string> keys_;
};

/// Reads the keys of one table. Obtain the root reader with Reader::root.
class Reader {
 public:
  static Reader root(const toml::table& table, std::string file,
                     const std::vector<KeySpec>& specs, std::shared_ptr<Consumed> consumed);

  /// The dotted path of this table ("" for the root).
  const std::string& prefix() const { return prefix_; }
  const std::string& file() const { return file_; }
  bool has(std::string_view key) const;

  double number(std::string_view key, double default_value) const;
  double number(std::string_view key) const;  // required
  std::int64_t integer(std::string_view key, std::int64_t default_value) const;
  bool flag(std::string_view key, bool default_value) const;
  std::string text(std::string_view key, const std::string& default_value) const;
  std::string text(std::string_view key) const;  // required
  /// A string that must be one of `choices`.
  std::string choice(std::string_view key, const std::string& default_value,
                     const std::vector<std::string>& choices) const;
  std::array<double, 3> vector3(std::string_view key, const std::array<double, 3>& d) const;
  std::array<double, 3> vector3(std::string_view key) const;  // required
  std::vector<double> numbers(std::string_view key) const;     // required array of numbers

  /// A sub-table; `required` false returns an empty table reader when missing.
  Reader table(std::string_view key, bool required = false) const;
  /// Names of the sub-tables of this table (for user-named tables such as particles.<name>).
  std::vector<std::string> table_names() const;
  /// A user-named sub-table: its specs are looked up under "<prefix>.<name>.".
  Reader named_table(const std::string& name) const;

  /// Throws CaseError for the first key of this table (and, recursively, of its sub-tables)
  /// that was not consumed, naming the accepted keys.
  void finish() const;
  /// Throws CaseError for `key` with `message` (for range checks done by the caller).
  [[noreturn]] void fail(std::string_view key, const std::string& message) const;
  /// Range helpers: throw CaseError naming the key and the value.
  double positive(std::string_view key, double value) const;
  double non_negative(std::string_view key, double value) const;
  double in_range(std::string_view key, double value, double lo, double hi,
                  bool lo_open = false) const;

 private:
  Reader(const toml::table* table, std::string file, std::string prefix, std::string spec_prefix,
         const std::vector<KeySpec>* specs, std::shared_ptr<Consumed> consumed);
  const KeySpec& spec(std::string_view key) const;
  const toml::node* node(std::string_view key) const;
  std::string full(std::string_view key) const;
  std::string where(std::string_view key) const;  // "file:line" of the key if known
  double to_number(const toml::node& n, std::string_view key) const;

  const toml::table* table_;
  std::string file_, prefix_, spec_prefix_;
  const std::vector<KeySpec>* specs_;
  std::shared_ptr<Consumed> consumed_;
};

/// The key table as a Markdown table (for docs/case-format.md).
std::string markdown(const std::vector<KeySpec>& specs, const std::string& title);

}  // namespace bedsim::config
