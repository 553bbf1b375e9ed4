// Case runners: what `sortflow run` does for a given `case.kind` ("fluid", "grains",
// "coupled", "jig", ...). Each case (a folder under cases/) registers its runner once (one
// line in app/registration.cpp), with its keys, its checks, its run, and the plotting
// script and options of `sortflow post` for its run folders; the core and app/ never name
// a case.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/case_file.h"
#include "core/case_schema.h"
#include "core/registry.h"

namespace sortflow {

/// What a runner gets besides the case.
struct RunContext {
  std::filesystem::path out_dir;  ///< the run's output folder (exists, case.resolved.toml in it)
  bool smoke = false;             ///< --smoke: coarse mesh, few steps (ctest smoke runs)
  bool quiet = false;             ///< no progress line
  int log_every = 0;              ///< progress line every N steps when not on a terminal (0: case value)
  /// --restart: the checkpoint to continue from (checked against the case); empty: a new run
  std::filesystem::path restart;
};

/// An option of `sortflow post` that a case kind's plotting script takes ("--cycles").
struct PostOption {
  std::string flag;          ///< "--name"
  std::string help;          ///< one line for `sortflow post --help`
  bool existing_file = false;  ///< the value must name an existing file
};

struct CaseRunner {
  std::string doc;  ///< one line for `sortflow --help`
  /// Declare every key the runner reads (common keys are declared by declare_common_keys).
  std::function<void(CaseSchema&)> declare;
  /// Checks that need more than the schema (e.g. physical-group names against the mesh).
  /// Throws InputError; runs before anything is computed, also for `sortflow check`.
  std::function<void(const Case&)> check;
  /// The run; throws RunError on divergence. Returns 0 on success.
  std::function<int(const Case&, const RunContext&)> run;
  /// The plotting script (in post/) of a run folder of this kind, given the folder and the
  /// post options; empty: post/plot_run.py (the CSV series of any run).
  std::string post_script;
  /// The options of `sortflow post` that this kind's script takes.
  std::vector<PostOption> post_options;
  /// Keys of this kind that a restart may change besides restart_free_keys() (core/checkpoint.h),
  /// e.g. its own end of run ("jig.cycles"); a key ending in '.' names a whole table.
  std::vector<std::string> restart_free_keys;
};

/// The process-wide registry of case runners.
Registry<CaseRunner>& case_runners();

/// Register the runner of case kind `kind` once (later calls are no-ops), e.g.
///   add_case_runner("jig", {"water jig: ...", declare_jig, check_jig, run_jig});
void add_case_runner(const std::string& kind, CaseRunner runner);

/// Keys every case has: [case] kind/name/seed, [output] dir/interval/log_every.
void declare_common_keys(CaseSchema& schema, const std::vector<std::string>& kinds);

/// Load a case file: parse, read case.kind, build that runner's schema, validate, and
/// run the runner's extra checks. Throws InputError.
Case load_case(const std::filesystem::path& file, const std::vector<Override>& overrides,
               const CaseRunner** runner = nullptr);

}  // namespace sortflow
