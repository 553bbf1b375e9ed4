// A validated case file: the TOML a user wrote, plus --set overrides, checked against a
// CaseSchema and completed with the schema's defaults.
//
// Every value keeps the file and line it came from, so later checks (a physical group
// missing from the mesh, an inconsistent pair of keys) can still report "key = value
// (case.toml:14)". All errors found while loading are collected and thrown together as
// one InputError, so a user fixes a file in one pass.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/case_schema.h"
#include "core/expression.h"
#include "core/input_error.h"

namespace sortflow {

/// One "--set key=value" override.
struct Override {
  std::string key;
  std::string value;  ///< parsed as a TOML value; bare words are taken as strings
};
/// Parse "a.b=value"; throws InputError on a missing '='.
Override parse_override(const std::string& text);

class Case {
 public:
  /// Parse only (no validation): used to read `case.kind` before the schema is known.
  static Case parse(const std::filesystem::path& file, const std::vector<Override>& overrides);
  /// Validate against `schema` and fill defaults; throws InputError listing every problem.
  void validate(const CaseSchema& schema);

  Case(Case&&) noexcept;
  Case& operator=(Case&&) noexcept;
  ~Case();

  bool has(const std::string& path) const;
  /// True if the value was written in the file or by --set (has() and not a default).
  bool given(const std::string& path) const;
  double real(const std::string& path) const;
  long integer(const std::string& path) const;
  bool boolean(const std::string& path) const;
  std::string string(const std::string& path) const;
  std::vector<double> reals(const std::string& path) const;
  std::vector<std::string> strings(const std::string& path) const;
  Expression expression(const std::string& path) const;
  std::vector<Expression> expressions(const std::string& path) const;
  /// Keys of a table ("boundary" -> {"inlet", "wall"}) in file order; empty if absent.
  std::vector<std::string> children(const std::string& path) const;
  /// Number of elements of an array (of tables or values); 0 if absent.
  std::size_t size(const std::string& path) const;
  /// A path relative to the case file's folder, made absolute.
  std::filesystem::path file_path(const std::string& key) const;

  SourcePos where(const std::string& path) const;
  /// "key = value (file:line)" for messages.
  std::string describe(const std::string& path) const;
  /// Throw an InputError "<path> <message>, got <value> (<file>:<line>)".
  [[noreturn]] void fail(const std::string& path, const std::string& message) const;

  /// The resolved case (defaults filled) as TOML text.
  std::string resolved_toml() const;
  const std::filesystem::path& file() const { return file_; }

  struct Impl;  ///< implementation detail (declared public for the validator in case_file.cpp)

 private:
  Case();
  std::unique_ptr<Impl> impl_;
  std::filesystem::path file_;
};

}  // namespace sortflow
