// What the contact benchmarks (bench_contact_pile, bench_contact_deposit) share: their
// command-line options as a table, the sums of GrainSystem's step diagnostics over a phase,
// and the box open at the top that they fill.
#pragma once

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <type_traits>
#include <vector>

#include "contact_nscd/grain_system.h"

namespace sortflow::bench {

/// Command-line options: `--name value` parsed into a variable (double, long, int or string),
/// or a flag `--name` that sets a bool.
class Options {
 public:
  explicit Options(std::string program) : program_(std::move(program)) {}
  /// `name value` sets v (`meta` names the value in the usage line).
  template <class T>
  Options& add(const char* name, const char* meta, T& v) {
    options_.push_back({name, meta, [&v](const char* s) {
                          if constexpr (std::is_same_v<T, double>)
                            v = std::atof(s);
                          else if constexpr (std::is_same_v<T, long>)
                            v = std::atol(s);
                          else if constexpr (std::is_same_v<T, int>)
                            v = std::atoi(s);
                          else
                            v = s;
                        }});
    return *this;
  }
  /// `name` sets v to `value`.
  Options& flag(const char* name, bool& v, bool value = true) {
    options_.push_back({name, "", [&v, value](const char*) { v = value; }});
    return *this;
  }
  /// Parse argv; on an unknown option or a missing value, prints the usage line and returns
  /// false.
  bool parse(int argc, char** argv) const {
    for (int i = 1; i < argc; ++i) {
      const Option* o = find(argv[i]);
      const bool takes_value = o && !o->meta.empty();
      if (!o || (takes_value && i + 1 >= argc)) {
        std::fprintf(stderr, "%s\n", usage().c_str());
        return false;
      }
      o->set(takes_value ? argv[++i] : nullptr);
    }
    return true;
  }
  std::string usage() const {
    std::string u = "usage: " + program_;
    for (const Option& o : options_)
      u += " [" + o.name + (o.meta.empty() ? "" : " " + o.meta) + "]";
    return u;
  }

 private:
  struct Option {
    std::string name, meta;  ///< meta empty: a flag
    std::function<void(const char*)> set;
  };
  const Option* find(const std::string& name) const {
    for (const Option& o : options_)
      if (o.name == name) return &o;
    return nullptr;
  }
  std::string program_;
  std::vector<Option> options_;
};

/// Sums of GrainSystem::diagnostics() over the steps of a phase (contacts and rows: the last
/// step's).
struct StepTotals {
  long steps = 0, substeps = 0, sweeps = 0, pops = 0, row_solves = 0, splits = 0, warnings = 0,
       rebuilds = 0;
  long checked = 0;                           ///< rows the check passes evaluated
  long position_pops = 0, position_rows = 0;  ///< position correction (overlap "position")
  long contacts = 0, rows = 0;
  double max_pen = 0;
  double t_detect = 0, t_rows = 0, t_solve = 0, t_integrate = 0, cpu_solve = 0;

  void add(const nscd::StepDiagnostics& d) {
    ++steps;
    pops += d.pops;
    sweeps += d.sweeps;
    checked += d.checked;
    position_pops += d.position_pops;
    position_rows += d.position_rows;
    substeps += d.n_substeps;
    row_solves += static_cast<long>(d.n_candidates) * d.n_substeps;
    contacts = d.n_contacts;
    rows = d.n_candidates;
    splits += d.n_splits;
    warnings += d.n_warnings;
    rebuilds += d.n_rebuilds;
    max_pen = std::max(max_pen, d.max_interpenetration);
    t_detect += d.time_detection;
    t_rows += d.time_rows;
    t_solve += d.time_solve;
    cpu_solve += d.cpu_time_solve;
    t_integrate += d.time_integrate;
  }
  /// Pops per row and sub-step.
  double pops_per_row() const { return static_cast<double>(pops) / std::max(1L, row_solves); }
};

/// A box [lo, hi] open at the top (+y): walls -x, +x, -y (the floor), -z, +z of one obstacle
/// group of the given name and material.
inline void add_open_box(nscd::GrainSystem& sys, const Vec3& lo, const Vec3& hi,
                         const std::string& name, int material) {
  sys.obstacles().add_box_container(lo, hi, {"-x", "+x", "-y", "-z", "+z"},
                                    sys.obstacles().add_group(name, material));
}

}  // namespace sortflow::bench
