#include "core/case_schema.h"

#include <charconv>

#include <algorithm>
#include <sstream>

namespace sortflow {

const char* to_string(ValueKind kind) {
  switch (kind) {
    case ValueKind::real: return "a number";
    case ValueKind::integer: return "an integer";
    case ValueKind::boolean: return "a boolean (true/false)";
    case ValueKind::string: return "a string";
    case ValueKind::expression: return "a number or an expression string";
    case ValueKind::real_array: return "an array of numbers";
    case ValueKind::string_array: return "an array of strings";
    case ValueKind::expression_array: return "an array of numbers or expression strings";
    case ValueKind::table: return "a table";
  }
  return "?";
}

KeyBuilder& KeyBuilder::def(double v) {
  // The shortest text that reads back to the same double (0.2, 1e-06, not
  // 0.20000000000000001), so `sortflow check --keys` prints defaults as written.
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, res.ptr);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // keep it a TOML float
  return def(s);
}

KeyBuilder CaseSchema::add(const std::string& path) {
  for (auto& k : keys_)
    if (k.path == path) {
      k = KeySpec{};
      k.path = path;
      return KeyBuilder(k);
    }
  keys_.push_back(KeySpec{});
  keys_.back().path = path;
  return KeyBuilder(keys_.back());
}

std::vector<std::string> split_path(const std::string& p) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : p) {
    if (c == '.') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

bool path_matches(const std::string& pattern, const std::string& path) {
  auto a = split_path(pattern), b = split_path(path);
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i] != "*" && a[i] != b[i]) return false;
  return true;
}

const KeySpec* CaseSchema::find(const std::string& path) const {
  // Prefer the most specific match (fewest wildcards).
  const KeySpec* best = nullptr;
  long best_wild = 1 << 20;
  for (const auto& k : keys_) {
    if (!path_matches(k.path, path)) continue;
    long wild = std::count(k.path.begin(), k.path.end(), '*');
    if (wild < best_wild) {
      best = &k;
      best_wild = wild;
    }
  }
  return best;
}

bool CaseSchema::is_table_prefix(const std::string& path) const {
  auto b = split_path(path);
  for (const auto& k : keys_) {
    auto a = split_path(k.path);
    if (a.size() <= b.size()) continue;
    bool ok = true;
    for (std::size_t i = 0; i < b.size() && ok; ++i) ok = (a[i] == "*" || a[i] == b[i]);
    if (ok) return true;
  }
  return false;
}

std::string CaseSchema::reference() const {
  std::vector<const KeySpec*> sorted;
  for (const auto& k : keys_) sorted.push_back(&k);
  std::sort(sorted.begin(), sorted.end(),
            [](const KeySpec* a, const KeySpec* b) { return a->path < b->path; });
  std::ostringstream os;
  for (const auto* k : sorted) {
    if (k->kind == ValueKind::table) continue;
    os << k->path << "  (" << to_string(k->kind);
    if (!k->unit.empty()) os << ", " << k->unit;
    os << ")";
    if (k->required) os << "  required";
    if (k->default_toml) os << "  default " << *k->default_toml;
    if (!k->choices.empty()) {
      os << "  one of:";
      for (const auto& c : k->choices) os << " " << c;
    }
    if (!k->when_key.empty()) {
      os << "  when " << k->when_key << " in {";
      for (std::size_t i = 0; i < k->when_values.size(); ++i)
        os << (i ? ", " : "") << k->when_values[i];
      os << "}";
    }
    os << "\n    " << k->doc << "\n";
  }
  return os.str();
}

int edit_distance(const std::string& a, const std::string& b) {
  std::vector<int> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = static_cast<int>(j);
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = static_cast<int>(i);
    for (std::size_t j = 1; j <= b.size(); ++j) {
      int sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

}  // namespace sortflow
