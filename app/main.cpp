// sortflow: the command-line entry point (thin: parsing and dispatch only). The case kinds
// come from the runners' registry (app/registration.cpp); nothing here names a case.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <map>

#include "app/commands.h"
#include "app/registration.h"
#include "app/sweep.h"
#include "core/parallel.h"
#include "core/runner.h"
#include "fluid_fem/petsc_system.h"

namespace {

/// The help footer: examples, exit codes and the registered case kinds.
std::string footer() {
  std::string kinds;
  for (const auto& k : sortflow::case_runners().names())
    kinds += "  " + k + ": " + sortflow::case_runners().get(k).doc + "\n";
  return "Examples:\n"
         "  sortflow run cases/examples/channel2d.toml\n"
         "  sortflow run cases/examples/channel2d.toml --set fluid.viscosity=2e-3 --out runs/nu2\n"
         "  sortflow run CASE.toml --smoke            (coarse and short: a quick check)\n"
         "  sortflow run CASE.toml -fluid_ksp_type gmres -fluid_pc_type asm   (PETSc options pass through)\n"
         "  sortflow check CASE.toml                  (validate, print the resolved case)\n"
         "  sortflow check CASE.toml --keys           (every key the case kind accepts)\n"
         "  sortflow sweep CASE.toml --vary boundary.walls.penalty=1,600 --seeds 2 --jobs 2\n"
         "  sortflow post runs/demo                   (the plots of a run or sweep folder, as PNG)\n"
         "Exit codes: 0 ok, 1 run failed, 2 bad input.\n"
         "Case kinds:\n" +
         kinds;
}

CLI::App* add_run(CLI::App& app, sortflow::RunOptions& opt) {
  auto* run = app.add_subcommand("run", "run a case file");
  run->add_option("case", opt.case_file, "case file (TOML)")->required()->check(CLI::ExistingFile);
  run->add_option("--set", opt.sets, "override a case key: --set a.b.c=value (repeatable)");
  run->add_option("--out", opt.out_dir, "output folder (default: output.dir or runs/<case.name>)");
  run->add_flag("--smoke", opt.smoke, "coarse mesh and few steps: a quick end-to-end check");
  run->add_flag("--quiet", opt.quiet, "no progress output");
  run->add_option("--restart", opt.restart_file,
                  "continue from a checkpoint (default: the newest in the output folder's checkpoints/)")
      ->expected(0, 1);
  run->allow_extras();  // PETSc options such as -fluid_ksp_type gmres pass through
  return run;
}

CLI::App* add_check(CLI::App& app, sortflow::RunOptions& opt, bool& keys) {
  auto* check = app.add_subcommand("check", "validate a case file and print it with every default filled");
  check->add_option("case", opt.case_file, "case file (TOML)")->required()->check(CLI::ExistingFile);
  check->add_option("--set", opt.sets, "override a case key: --set a.b.c=value (repeatable)");
  check->add_flag("--keys", keys, "print the reference of every accepted key instead");
  return check;
}

CLI::App* add_sweep(CLI::App& app, sortflow::SweepOptions& sw) {
  auto* sweep = app.add_subcommand("sweep", "run variants of a case (a grid of values, seeds), K at a time");
  sweep->add_option("case", sw.case_file, "case file (TOML)")->required()->check(CLI::ExistingFile);
  sweep->add_option("--vary", sw.vary, "key=v1,v2,... (repeatable: the grid is the product)");
  sweep->add_option("--table", sw.table, "CSV of variants: header = keys, one row per variant")
      ->check(CLI::ExistingFile);
  sweep->add_option("--set", sw.sets, "a fixed override for every variant (repeatable)");
  sweep->add_option("--seeds", sw.seeds, "deposits per variant: case.seed = seed, seed+1, ...")
      ->check(CLI::PositiveNumber);
  sweep->add_option("--jobs", sw.jobs, "variants run at the same time")->check(CLI::PositiveNumber);
  sweep->add_option("--out", sw.out_dir, "sweep folder (default runs/<case.name>-sweep)");
  sweep->add_flag("--smoke", sw.smoke, "run every variant as a smoke run");
  return sweep;
}

/// `post FOLDER` and the plot options every case kind declares for its script.
CLI::App* add_post(CLI::App& app, std::string& folder, std::map<std::string, std::string>& values) {
  auto* post = app.add_subcommand("post", "plots of a run folder (its case kind's script) or of a sweep folder");
  post->add_option("folder", folder, "a run folder (with case.resolved.toml) or a sweep folder (with summary.csv)")
      ->required()
      ->check(CLI::ExistingDirectory);
  for (const auto& k : sortflow::case_runners().names())
    for (const auto& po : sortflow::case_runners().get(k).post_options) {
      if (post->get_option_no_throw(po.flag)) continue;
      auto* o = post->add_option(po.flag, values[po.flag], po.help);
      if (po.existing_file) o->check(CLI::ExistingFile);
    }
  return post;
}

}  // namespace

int main(int argc, char** argv) {
  sortflow::MpiSession mpi(&argc, &argv);
  // PETSc reads its own options (-fluid_ksp_type gmres, -log_view, ...) from the command line.
  sortflow::fluid::ensure_petsc_initialized(&argc, &argv);
  sortflow::register_all_cases();

  CLI::App app{"sortflow " SORTFLOW_VERSION
               " - simulation of grain sorting in fluids (the water jig; fluid, dry-grain and coupled cases)"};
  app.set_version_flag("--version", std::string("sortflow ") + SORTFLOW_VERSION);
  app.footer(footer());
  app.require_subcommand(1);

  sortflow::RunOptions opt;
  bool keys = false;
  sortflow::SweepOptions sw;
  std::string post_dir;
  std::map<std::string, std::string> post_values;
  auto* run = add_run(app, opt);
  auto* check = add_check(app, opt, keys);
  auto* sweep = add_sweep(app, sw);
  auto* post = add_post(app, post_dir, post_values);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  if (run->parsed()) {
    opt.restart = run->count("--restart") > 0;
    return sortflow::command_run(opt);
  }
  if (check->parsed()) return sortflow::command_check(opt, keys);
  if (post->parsed()) {
    std::map<std::string, std::string> given;
    for (const auto& [flag, value] : post_values)
      if (post->count(flag) > 0) given[flag] = value;
    return sortflow::command_post(post_dir, given);
  }
  if (sweep->parsed()) {
    sw.exe = std::filesystem::read_symlink("/proc/self/exe").string();
    return sortflow::command_sweep(sw);
  }
  return 2;
}
