// The `sortflow` subcommands, as plain functions returning the process exit code:
// 0 ok, 1 the run failed, 2 bad input.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace sortflow {

struct RunOptions {
  std::string case_file;
  std::vector<std::string> sets;  ///< "key=value" overrides
  std::string out_dir;            ///< empty: output.dir or runs/<case.name>
  bool smoke = false;
  bool quiet = false;
  bool restart = false;      ///< --restart given
  std::string restart_file;  ///< its value; empty: the newest checkpoint of the output folder
};

int command_run(const RunOptions& o);
int command_check(const RunOptions& o, bool print_keys);
/// Run the plotting script that fits the folder: post/plot_sweep.py for a sweep folder
/// (summary.csv), else the script the run's case kind names (case.resolved.toml), given the
/// post options (flag -> value) that kind takes; an option the kind does not take is exit 2.
int command_post(const std::string& folder, const std::map<std::string, std::string>& options);

}  // namespace sortflow
