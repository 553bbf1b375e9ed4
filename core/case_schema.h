// The schema of a case file: every key a run accepts, with its type, default, valid range
// and documentation. Modules declare their own keys (fluid_fem declares [fluid], contact_nscd
// declares [grains], ...); the case runner chosen by `case.kind` assembles the schema it
// needs, and Case::load validates a TOML file against it.
//
// Paths are dot-separated. A segment "*" matches any table key or array index, so
// "boundary.*.kind" covers `[boundary.inlet] kind = ...` and "probes.*.x" covers
// `[[probes]] x = [...]`. A key may apply only when a sibling key has given values
// (`when("kind", {"wall"})`): e.g. a penalty only for walls.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace sortflow {

enum class ValueKind {
  real,          ///< floating point (integers accepted)
  integer,       ///< integer
  boolean,       ///< true / false
  string,        ///< text, optionally restricted to `choices`
  expression,    ///< a number or a muParser expression of x, y, z, t
  real_array,    ///< array of numbers, optionally of fixed length(s)
  string_array,  ///< array of strings
  expression_array,  ///< array of expressions (e.g. a velocity vector)
  table,         ///< a (possibly empty) table whose keys are declared separately
};

const char* to_string(ValueKind kind);

struct KeySpec {
  std::string path;
  ValueKind kind = ValueKind::real;
  std::string doc;
  std::string unit;
  bool required = false;
  std::optional<std::string> default_toml;  ///< default value as TOML text, e.g. "1e-3"
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false, max_open = false;
  std::vector<std::string> choices;
  std::vector<int> lengths;  ///< allowed array lengths (empty: any)
  std::string when_key;      ///< sibling key that gates this one
  std::vector<std::string> when_values;
};

/// Fluent builder returned by CaseSchema::add.
class KeyBuilder {
 public:
  explicit KeyBuilder(KeySpec& s) : s_(s) {}
  KeyBuilder& real() { return kind(ValueKind::real); }
  KeyBuilder& integer() { return kind(ValueKind::integer); }
  KeyBuilder& boolean() { return kind(ValueKind::boolean); }
  KeyBuilder& string() { return kind(ValueKind::string); }
  KeyBuilder& expression() { return kind(ValueKind::expression); }
  KeyBuilder& reals() { return kind(ValueKind::real_array); }
  KeyBuilder& strings() { return kind(ValueKind::string_array); }
  KeyBuilder& expressions() { return kind(ValueKind::expression_array); }
  KeyBuilder& table() { return kind(ValueKind::table); }
  KeyBuilder& kind(ValueKind k) {
    s_.kind = k;
    return *this;
  }
  KeyBuilder& required() {
    s_.required = true;
    return *this;
  }
  /// Default as TOML text: def("1e-3"), def("\"wall\""), def("[0.0, -9.81, 0.0]").
  KeyBuilder& def(const std::string& toml_text) {
    s_.default_toml = toml_text;
    return *this;
  }
  KeyBuilder& def(double v);
  KeyBuilder& def_int(long v) { return def(std::to_string(v)); }
  KeyBuilder& def_bool(bool v) { return def(v ? "true" : "false"); }
  KeyBuilder& def_str(const std::string& v) { return def("\"" + v + "\""); }
  KeyBuilder& min(double v, bool open = false) {
    s_.min = v;
    s_.min_open = open;
    return *this;
  }
  KeyBuilder& max(double v, bool open = false) {
    s_.max = v;
    s_.max_open = open;
    return *this;
  }
  KeyBuilder& positive() { return min(0.0, true); }
  KeyBuilder& non_negative() { return min(0.0); }
  KeyBuilder& range(double lo, double hi) { return min(lo).max(hi); }
  KeyBuilder& choices(std::vector<std::string> c) {
    s_.choices = std::move(c);
    return *this;
  }
  KeyBuilder& lengths(std::vector<int> l) {
    s_.lengths = std::move(l);
    return *this;
  }
  KeyBuilder& when(const std::string& sibling, std::vector<std::string> values) {
    s_.when_key = sibling;
    s_.when_values = std::move(values);
    return *this;
  }
  KeyBuilder& doc(const std::string& d) {
    s_.doc = d;
    return *this;
  }
  KeyBuilder& unit(const std::string& u) {
    s_.unit = u;
    return *this;
  }

 private:
  KeySpec& s_;
};

class CaseSchema {
 public:
  /// Declare a key (re-declaring the same path replaces the earlier spec).
  KeyBuilder add(const std::string& path);
  const std::vector<KeySpec>& keys() const { return keys_; }
  /// The spec matching a concrete path ("boundary.inlet.kind"), or nullptr.
  const KeySpec* find(const std::string& concrete_path) const;
  /// True if some declared key lies below this concrete table path.
  bool is_table_prefix(const std::string& concrete_path) const;
  /// Human-readable reference of all keys (used by `sortflow check --keys`).
  std::string reference() const;

 private:
  std::vector<KeySpec> keys_;
};

/// "a.b.c" -> {"a", "b", "c"}.
std::vector<std::string> split_path(const std::string& path);
/// Does the pattern "a.*.c" match the concrete path "a.b.c"?
bool path_matches(const std::string& pattern, const std::string& path);
/// Levenshtein edit distance (for "did you mean" suggestions).
int edit_distance(const std::string& a, const std::string& b);

}  // namespace sortflow
