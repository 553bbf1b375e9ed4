// A registry of implementations chosen by name from the case file (drag laws, contact
// laws, inflow laws, case runners, ...), in the spirit of PETSc's KSPRegister.
//
//   Registry<Factory> drags("drag law");
//   drags.add("dallavalle", make_dallavalle);
//   auto f = drags.get(name);  // throws with the list of valid names
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace sortflow {

template <class Entry>
class Registry {
 public:
  explicit Registry(std::string what) : what_(std::move(what)) {}

  void add(const std::string& name, Entry entry) {
    if (!entries_.emplace(name, std::move(entry)).second)
      throw std::logic_error(what_ + " '" + name + "' registered twice");
  }
  bool contains(const std::string& name) const { return entries_.count(name) != 0; }

  /// The entry for `name`; throws std::out_of_range naming the valid choices.
  const Entry& get(const std::string& name) const {
    auto it = entries_.find(name);
    if (it == entries_.end()) {
      std::string msg = "unknown " + what_ + " '" + name + "'; valid: ";
      for (const auto& n : names()) msg += n + " ";
      throw std::out_of_range(msg);
    }
    return it->second;
  }
  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const auto& [n, e] : entries_) out.push_back(n);
    return out;
  }
  const std::string& what() const { return what_; }

 private:
  std::string what_;
  std::map<std::string, Entry> entries_;
};

}  // namespace sortflow
