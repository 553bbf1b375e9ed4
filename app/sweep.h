// `sortflow sweep`: run a grid (or a table) of variants of one case, K at a time.
//
// Variants are the cartesian product of the --vary lists (or the rows of a CSV whose
// header names the keys), times --seeds deposits (case.seed = base, base+1, ...). Each
// variant runs as its own `sortflow run` process in DIR/<name>/, with its log in run.log
// and its outcome in status.toml. Every variant is validated before any runs (bad input:
// exit 2). A variant that fails is reported and the others go on; re-running the same
// sweep skips the variants already finished. Under mpirun each rank takes every size-th
// variant (the way to spread a sweep over machines); rank 0 writes the summary. The K
// variants running at a time share the machine's cores (OMP_NUM_THREADS = cores / K for each,
// unless set by the caller).
//
// Summary: DIR/summary.csv, one row per variant: name, the varied keys, seed, status,
// wall_s, then every metric the runs wrote to their metrics.csv ("key,value" lines).
#pragma once

#include <string>
#include <vector>

namespace sortflow {

struct SweepOptions {
  std::string case_file;
  std::vector<std::string> vary;  ///< "key=v1,v2,..."
  std::string table;              ///< CSV of variants (header = keys), instead of or with --vary
  std::vector<std::string> sets;  ///< fixed overrides for every variant
  int seeds = 1;
  int jobs = 1;
  std::string out_dir;  ///< default runs/<case.name>-sweep
  bool smoke = false;
  std::string exe;  ///< the sortflow executable to run variants with
};

/// One variant: its folder name and its overrides.
struct Variant {
  std::string name;
  std::vector<std::pair<std::string, std::string>> values;  ///< varied key -> value (incl. case.seed)
};

/// OpenMP threads of each variant when `jobs` run at a time: the online cores / jobs, at
/// least 1 (the children's OMP_NUM_THREADS unless the caller's environment sets it).
int threads_per_job(int jobs);

/// Expand --vary lists, a table and seeds into variants (throws InputError on bad syntax).
std::vector<Variant> expand_variants(const SweepOptions& o, long base_seed);

int command_sweep(const SweepOptions& o);

}  // namespace sortflow
