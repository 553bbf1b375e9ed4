// Errors in user input (case files, --set overrides, meshes named by the case).
//
// An InputError carries one or more messages, each naming the key, the value, and the
// file and line it came from. The app prints every message and exits with code 2 before
// anything is computed.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace sortflow {

/// Where a value came from: a file and line, or a command-line override.
struct SourcePos {
  std::string file;  ///< case file path, or "--set" for a command-line override
  int line = 0;      ///< 1-based; 0 when unknown
  std::string str() const {
    if (line > 0) return file + ":" + std::to_string(line);
    return file;
  }
};

class InputError : public std::runtime_error {
 public:
  explicit InputError(std::vector<std::string> messages)
      : std::runtime_error(join(messages)), messages_(std::move(messages)) {}
  explicit InputError(const std::string& message) : InputError(std::vector<std::string>{message}) {}
  const std::vector<std::string>& messages() const { return messages_; }

 private:
  static std::string join(const std::vector<std::string>& m) {
    std::string s;
    for (const auto& x : m) s += (s.empty() ? "" : "\n") + x;
    return s;
  }
  std::vector<std::string> messages_;
};

/// A run that started and then failed (divergence, solver failure): exit code 1.
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace sortflow
