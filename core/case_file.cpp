#include "core/case_file.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <toml++/toml.h>

namespace sortflow {

namespace {

std::string join_path(const std::vector<std::string>& parts, std::size_t n) {
  std::string s;
  for (std::size_t i = 0; i < n; ++i) s += (i ? "." : "") + parts[i];
  return s;
}

bool is_index(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

std::string show(const toml::node& n) {
  if (n.is_string()) return "\"" + n.as_string()->get() + "\"";
  std::ostringstream os;
  if (n.is_floating_point()) {  // as typed: 0.95, not toml++'s 0.94999999999999996
    os.precision(15);
    os << n.as_floating_point()->get();
    return os.str();
  }
  n.visit([&](auto&& v) { os << v; });
  return os.str();
}

/// Parse a TOML value from text ("1e-3", "[1, 2]", "\"x\""); bare words become strings.
std::unique_ptr<toml::node> parse_value(const std::string& text, bool bare_words_as_strings) {
  try {
    toml::table t = toml::parse("v = " + text);
    if (auto* n = t.get("v")) {
      std::unique_ptr<toml::node> out;
      n->visit([&](auto&& v) {
        using T = std::decay_t<decltype(v)>;
        out = std::make_unique<T>(v);
      });
      return out;
    }
  } catch (const toml::parse_error&) {
  }
  if (!bare_words_as_strings) return nullptr;
  return std::make_unique<toml::value<std::string>>(text);
}

}  // namespace

Override parse_override(const std::string& text) {
  auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError("--set expects key=value, got \"" + text + "\"");
  Override o;
  o.key = text.substr(0, eq);
  o.value = text.substr(eq + 1);
  while (!o.key.empty() && o.key.back() == ' ') o.key.pop_back();
  while (!o.value.empty() && o.value.front() == ' ') o.value.erase(0, 1);
  return o;
}

struct Case::Impl {
  toml::table root;
  std::map<std::string, std::string> override_src;  // path -> "key=value"
  std::map<std::string, bool> defaulted;            // paths filled from defaults
  std::string file;

  toml::node* node(const std::string& path) {
    auto parts = split_path(path);
    toml::node* cur = &root;
    for (const auto& part : parts) {
      if (auto* t = cur->as_table()) {
        cur = t->get(part);
      } else if (auto* a = cur->as_array()) {
        if (!is_index(part)) return nullptr;
        std::size_t i = std::stoul(part);
        cur = i < a->size() ? a->get(i) : nullptr;
      } else {
        return nullptr;
      }
      if (!cur) return nullptr;
    }
    return cur;
  }
  const toml::node* node(const std::string& path) const {
    return const_cast<Impl*>(this)->node(path);
  }

  SourcePos where(const std::string& path) const {
    // An override of this key or of one of its parents.
    for (const auto& [k, v] : override_src)
      if (path == k || path.rfind(k + ".", 0) == 0) return SourcePos{"--set " + v, 0};
    if (defaulted.count(path)) return SourcePos{"default", 0};
    if (const auto* n = node(path)) {
      int line = static_cast<int>(n->source().begin.line);
      if (line > 0) return SourcePos{file, line};
    }
    return SourcePos{file, 0};
  }
};

Case::Case() : impl_(std::make_unique<Impl>()) {}
Case::Case(Case&&) noexcept = default;
Case& Case::operator=(Case&&) noexcept = default;
Case::~Case() = default;

Case Case::parse(const std::filesystem::path& file, const std::vector<Override>& overrides) {
  Case c;
  c.file_ = std::filesystem::absolute(file);
  c.impl_->file = file.string();
  if (!std::filesystem::exists(file)) throw InputError("case file not found: " + file.string());
  try {
    c.impl_->root = toml::parse_file(file.string());
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << "TOML syntax error: " << e.description() << " (" << file.string() << ":"
       << e.source().begin.line << ")";
    throw InputError(os.str());
  }
  for (const auto& o : overrides) {
    auto parts = split_path(o.key);
    toml::node* cur = &c.impl_->root;
    for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
      if (auto* t = cur->as_table()) {
        if (!t->get(parts[i])) t->insert_or_assign(parts[i], toml::table{});
        cur = t->get(parts[i]);
      } else if (auto* a = cur->as_array(); a && is_index(parts[i]) &&
                                             std::stoul(parts[i]) < a->size()) {
        cur = a->get(std::stoul(parts[i]));
      } else {
        throw InputError("--set " + o.key + "=" + o.value + ": " + join_path(parts, i) +
                         " is not a table");
      }
    }
    auto value = parse_value(o.value, true);
    if (auto* t = cur->as_table()) {
      value->visit([&](auto&& v) { t->insert_or_assign(parts.back(), v); });
    } else if (auto* a = cur->as_array(); a && is_index(parts.back()) &&
                                           std::stoul(parts.back()) < a->size()) {
      value->visit([&](auto&& v) { a->replace(a->begin() + std::stoul(parts.back()), v); });
    } else {
      throw InputError("--set " + o.key + "=" + o.value + ": cannot set this key");
    }
    c.impl_->override_src[o.key] = o.key + "=" + o.value;
  }
  return c;
}

namespace {

struct Validator {
  const CaseSchema& schema;
  Case::Impl& impl;
  std::vector<std::string> errors;

  std::string at(const std::string& path) const { return " (" + impl.where(path).str() + ")"; }

  std::string suggest(const std::string& path) const {
    auto parts = split_path(path);
    std::string best;
    int best_d = 1 << 20;
    for (const auto& k : schema.keys()) {
      auto kp = split_path(k.path);
      // Concretise wildcards with the user's segments where lengths allow.
      for (std::size_t i = 0; i < kp.size() && i < parts.size(); ++i)
        if (kp[i] == "*") kp[i] = parts[i];
      std::string cand = join_path(kp, kp.size());
      int d = edit_distance(cand, path);
      if (d < best_d) {
        best_d = d;
        best = cand;
      }
    }
    int limit = std::max<int>(2, static_cast<int>(split_path(path).back().size()) / 2);
    if (best_d <= limit) return "; did you mean " + best + "?";
    return "";
  }

  bool applies(const KeySpec& spec, const std::string& path, std::string* why) const {
    if (spec.when_key.empty()) return true;
    auto parts = split_path(path);
    std::string sib = join_path(parts, parts.size() - 1) + "." + spec.when_key;
    const toml::node* n = impl.node(sib);
    std::string v = n && n->is_string() ? n->as_string()->get() : "";
    if (std::find(spec.when_values.begin(), spec.when_values.end(), v) != spec.when_values.end())
      return true;
    if (why) {
      *why = "applies only when " + spec.when_key + " is one of {";
      for (std::size_t i = 0; i < spec.when_values.size(); ++i)
        *why += (i ? ", " : "") + spec.when_values[i];
      *why += "}, not \"" + v + "\"";
    }
    return false;
  }

  void check_number(const KeySpec& spec, const std::string& path, double v, const std::string& shown) {
    if (!std::isfinite(v)) {
      errors.push_back(path + " must be finite, got " + shown + at(path));
      return;
    }
    bool lo_bad = spec.min_open ? !(v > spec.min) : !(v >= spec.min);
    bool hi_bad = spec.max_open ? !(v < spec.max) : !(v <= spec.max);
    if (!lo_bad && !hi_bad) return;
    std::ostringstream os;
    os.precision(12);
    if (std::isfinite(spec.min) && std::isfinite(spec.max))
      os << path << " must be in " << (spec.min_open ? "(" : "[") << spec.min << ", " << spec.max
         << (spec.max_open ? ")" : "]");
    else if (std::isfinite(spec.min))
      os << path << " must be " << (spec.min_open ? "> " : ">= ") << spec.min;
    else
      os << path << " must be " << (spec.max_open ? "< " : "<= ") << spec.max;
    os << ", got " << shown << at(path);
    errors.push_back(os.str());
  }

  void check_leaf(const KeySpec& spec, const std::string& path, const toml::node& n) {
    auto type_error = [&] {
      errors.push_back(path + " must be " + to_string(spec.kind) + ", got " + show(n) + at(path));
    };
    switch (spec.kind) {
      case ValueKind::real:
        if (!n.is_number()) return type_error();
        check_number(spec, path, n.value<double>().value(), show(n));
        return;
      case ValueKind::integer:
        if (!n.is_integer()) return type_error();
        check_number(spec, path, static_cast<double>(n.value<long>().value()), show(n));
        return;
      case ValueKind::boolean:
        if (!n.is_boolean()) return type_error();
        return;
      case ValueKind::string: {
        if (!n.is_string()) return type_error();
        const std::string& s = n.as_string()->get();
        if (!spec.choices.empty() &&
            std::find(spec.choices.begin(), spec.choices.end(), s) == spec.choices.end()) {
          std::string msg = path + " must be one of {";
          for (std::size_t i = 0; i < spec.choices.size(); ++i)
            msg += (i ? ", " : "") + spec.choices[i];
          errors.push_back(msg + "}, got " + show(n) + at(path));
        }
        return;
      }
      case ValueKind::expression:
        check_expression(spec, path, n);
        return;
      case ValueKind::real_array:
      case ValueKind::string_array:
      case ValueKind::expression_array: {
        const auto* a = n.as_array();
        if (!a) return type_error();
        if (!spec.lengths.empty() &&
            std::find(spec.lengths.begin(), spec.lengths.end(), static_cast<int>(a->size())) ==
                spec.lengths.end()) {
          std::string msg = path + " must have ";
          for (std::size_t i = 0; i < spec.lengths.size(); ++i)
            msg += (i ? " or " : "") + std::to_string(spec.lengths[i]);
          errors.push_back(msg + " elements, got " + show(n) + at(path));
          return;
        }
        for (std::size_t i = 0; i < a->size(); ++i) {
          const toml::node& e = *a->get(i);
          if (spec.kind == ValueKind::real_array) {
            if (!e.is_number()) return type_error();
            check_number(spec, path, e.value<double>().value(), show(n));
          } else if (spec.kind == ValueKind::string_array) {
            if (!e.is_string()) return type_error();
          } else {
            check_expression(spec, path, e);
          }
        }
        return;
      }
      case ValueKind::table:
        return type_error();
    }
  }

  void check_expression(const KeySpec& spec, const std::string& path, const toml::node& n) {
    if (n.is_number()) {
      check_number(spec, path, n.value<double>().value(), show(n));
      return;
    }
    if (!n.is_string()) {
      errors.push_back(path + " must be " + to_string(spec.kind) + ", got " + show(n) + at(path));
      return;
    }
    try {
      Expression e(n.as_string()->get(), path, impl.where(path));
    } catch (const InputError& e) {
      errors.push_back(e.what());
    }
  }

  void walk(const toml::node& n, const std::string& path) {
    const KeySpec* spec = path.empty() ? nullptr : schema.find(path);
    bool container = n.is_table() || (n.is_array() && n.as_array()->is_array_of_tables() &&
                                      !n.as_array()->empty());
    if (!path.empty()) {
      std::string why;
      if (spec && !applies(*spec, path, &why)) {
        errors.push_back(path + " " + why + at(path));
        return;
      }
      if (!spec && !(container && schema.is_table_prefix(path))) {
        errors.push_back("unknown key " + path + at(path) + suggest(path));
        return;
      }
      if (spec && spec->kind != ValueKind::table && !container) {
        check_leaf(*spec, path, n);
        return;
      }
      if (spec && spec->kind != ValueKind::table && container) {
        errors.push_back(path + " must be " + to_string(spec->kind) + ", got a table" + at(path));
        return;
      }
    }
    if (const auto* t = n.as_table()) {
      for (auto&& [k, v] : *t) walk(v, path.empty() ? std::string(k.str()) : path + "." + std::string(k.str()));
    } else if (const auto* a = n.as_array()) {
      for (std::size_t i = 0; i < a->size(); ++i) walk(*a->get(i), path + "." + std::to_string(i));
    }
  }

  /// Concrete paths of existing tables matching a parent pattern (wildcards expanded).
  void expand(const std::vector<std::string>& pattern, std::size_t depth, const std::string& prefix,
              toml::node* n, bool create, std::vector<std::string>& out) {
    if (depth == pattern.size()) {
      if (n->is_table()) out.push_back(prefix);
      return;
    }
    const std::string& seg = pattern[depth];
    auto child_path = [&](const std::string& k) { return prefix.empty() ? k : prefix + "." + k; };
    if (auto* t = n->as_table()) {
      if (seg == "*") {
        for (auto&& [k, v] : *t) expand(pattern, depth + 1, child_path(std::string(k.str())), &v, false, out);
      } else {
        if (!t->get(seg) && create) t->insert_or_assign(seg, toml::table{});
        if (auto* c = t->get(seg)) expand(pattern, depth + 1, child_path(seg), c, create, out);
      }
    } else if (auto* a = n->as_array()) {
      if (seg == "*")
        for (std::size_t i = 0; i < a->size(); ++i)
          expand(pattern, depth + 1, child_path(std::to_string(i)), a->get(i), false, out);
    }
  }

  void fill_defaults() {
    for (const auto& spec : schema.keys()) {
      if (spec.kind == ValueKind::table) continue;
      if (!spec.default_toml && !spec.required) continue;
      auto parts = split_path(spec.path);
      std::vector<std::string> parent(parts.begin(), parts.end() - 1);
      const std::string& leaf = parts.back();
      if (leaf == "*") continue;
      std::vector<std::string> parents;
      expand(parent, 0, "", &impl.root, true, parents);
      for (const auto& pp : parents) {
        std::string path = pp.empty() ? leaf : pp + "." + leaf;
        if (impl.node(path)) continue;
        if (!applies(spec, path, nullptr)) continue;
        if (spec.required && !spec.default_toml) {
          errors.push_back("missing required key " + path + " (" + spec.doc + ")" +
                           (pp.empty() ? " (" + impl.file + ")" : at(pp)));
          continue;
        }
        auto value = parse_value(*spec.default_toml, false);
        if (!value) throw std::logic_error("bad default for " + spec.path);
        auto* t = impl.node(pp.empty() ? std::string() : pp);
        toml::table* table = pp.empty() ? &impl.root : (t ? t->as_table() : nullptr);
        if (!table) continue;
        value->visit([&](auto&& v) { table->insert_or_assign(leaf, v); });
        impl.defaulted[path] = true;
      }
    }
  }
};

}  // namespace

void Case::validate(const CaseSchema& schema) {
  Validator v{schema, *impl_, {}};
  v.walk(impl_->root, "");
  v.fill_defaults();
  if (!v.errors.empty()) throw InputError(v.errors);
}

bool Case::has(const std::string& path) const { return impl_->node(path) != nullptr; }

bool Case::given(const std::string& path) const { return has(path) && !impl_->defaulted.count(path); }

namespace {
[[noreturn]] void missing(const std::string& path) {
  throw std::logic_error("case key " + path + " read but not declared in the schema");
}
}  // namespace

double Case::real(const std::string& path) const {
  const auto* n = impl_->node(path);
  if (!n || !n->is_number()) missing(path);
  return n->value<double>().value();
}
long Case::integer(const std::string& path) const {
  const auto* n = impl_->node(path);
  if (!n || !n->is_integer()) missing(path);
  return n->value<long>().value();
}
bool Case::boolean(const std::string& path) const {
  const auto* n = impl_->node(path);
  if (!n || !n->is_boolean()) missing(path);
  return n->as_boolean()->get();
}
std::string Case::string(const std::string& path) const {
  const auto* n = impl_->node(path);
  if (!n || !n->is_string()) missing(path);
  return n->as_string()->get();
}
std::vector<double> Case::reals(const std::string& path) const {
  const auto* n = impl_->node(path);
  if (!n || !n->is_array()) missing(path);
  std::vector<double> out;
  for (const auto& e : *n->as_array()) out.push_back(e.value<double>().value());
  return out;
}
std::vector<std::string> Case::strings(const std::string& path) const {
  const auto* n = impl_->node(path);
  if (!n || !n->is_array()) missing(path);
  std::vector<std::string> out;
  for (const auto& e : *n->as_array()) out.push_back(e.value<std::string>().value());
  return out;
}
Expression Case::expression(const std::string& path) const {
  const auto* n = impl_->node(path);
  if (!n) missing(path);
  if (n->is_number()) return Expression(n->value<double>().value());
  return Expression(n->as_string()->get(), path, where(path));
}
std::vector<Expression> Case::expressions(const std::string& path) const {
  const auto* n = impl_->node(path);
  if (!n || !n->is_array()) missing(path);
  std::vector<Expression> out;
  for (std::size_t i = 0; i < n->as_array()->size(); ++i) {
    const auto* e = n->as_array()->get(i);
    if (e->is_number())
      out.emplace_back(e->value<double>().value());
    else
      out.emplace_back(e->as_string()->get(), path, where(path));
  }
  return out;
}
std::vector<std::string> Case::children(const std::string& path) const {
  const auto* n = path.empty() ? &impl_->root : impl_->node(path);
  std::vector<std::pair<std::pair<int, int>, std::string>> keyed;
  if (n && n->is_table())
    for (auto&& [k, v] : *n->as_table())
      keyed.push_back({{static_cast<int>(k.source().begin.line), static_cast<int>(k.source().begin.column)},
                       std::string(k.str())});
  std::stable_sort(keyed.begin(), keyed.end());
  std::vector<std::string> out;
  for (auto& [pos, k] : keyed) out.push_back(k);
  return out;
}
std::size_t Case::size(const std::string& path) const {
  const auto* n = impl_->node(path);
  return n && n->is_array() ? n->as_array()->size() : 0;
}
std::filesystem::path Case::file_path(const std::string& key) const {
  std::filesystem::path p = string(key);
  if (p.is_absolute()) return p;
  return (file_.parent_path() / p).lexically_normal();
}
SourcePos Case::where(const std::string& path) const { return impl_->where(path); }
std::string Case::describe(const std::string& path) const {
  const auto* n = impl_->node(path);
  return path + " = " + (n ? show(*n) : std::string("(absent)")) + " (" + where(path).str() + ")";
}
void Case::fail(const std::string& path, const std::string& message) const {
  const auto* n = impl_->node(path);
  throw InputError(path + " " + message + (n ? ", got " + show(*n) : std::string()) + " (" +
                   where(path).str() + ")");
}
std::string Case::resolved_toml() const {
  std::ostringstream os;
  os << "# resolved case: " << impl_->file << " with every default filled in\n";
  for (const auto& [k, v] : impl_->override_src) os << "# --set " << v << "\n";
  os << impl_->root << "\n";
  return os.str();
}

}  // namespace sortflow
