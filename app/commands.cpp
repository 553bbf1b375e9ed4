#include "app/commands.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>

#include "core/checkpoint.h"
#include "core/input_error.h"
#include "core/parallel.h"
#include "core/runner.h"

#include <toml++/toml.h>

namespace sortflow {

namespace {

int report_input_error(const InputError& e) {
  if (mpi_rank() == 0)
    for (const auto& m : e.messages()) std::fprintf(stderr, "error: %s\n", m.c_str());
  return 2;
}

/// Creates the output folder and writes case.resolved.toml into it (through a temporary file,
/// so a resolved case already there is never left half-written); "" on success, else why not,
/// with the path. Run before anything is computed: an unwritable folder (a path under a file,
/// no permission, a full disk) is an input error, not a crash at the first output step.
std::string prepare_output_folder(const std::filesystem::path& out, const std::string& resolved) {
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) return "output folder " + out.string() + ": cannot create it: " + ec.message();
  const auto file = out / "case.resolved.toml", tmp = out / "case.resolved.toml.tmp";
  {
    std::ofstream os(tmp);
    os << resolved;
    os.flush();
    if (!os) {
      std::filesystem::remove(tmp, ec);
      return "output folder " + out.string() + ": cannot write " + tmp.filename().string() +
             " (not writable, or the disk is full)";
    }
  }
  std::filesystem::rename(tmp, file, ec);
  if (ec) return "output folder " + out.string() + ": cannot write " + file.filename().string() + ": " + ec.message();
  return "";
}

/// --restart: the checkpoint to continue from (the newest of the output folder by default),
/// checked before anything is computed: readable and whole, of the same case (the physics
/// keys; restart_free_keys() may change) and run mode. Throws InputError.
std::filesystem::path restart_file(const RunOptions& o, const Case& c, const std::filesystem::path& out,
                                   const CaseRunner& runner) {
  std::filesystem::path file = o.restart_file;
  if (file.empty()) {
    file = newest_checkpoint(out);
    if (file.empty())
      throw InputError("--restart: no checkpoint in " + CheckpointSchedule::folder(out).string() +
                       " (set [checkpoint] every_steps or every_wall_seconds to write them)");
  }
  const CheckpointReader ck(file);
  check_restart_case(ck.text(kCheckpointCase), c.resolved_toml(), file, runner.restart_free_keys);
  if (ck.get<bool>(kCheckpointSmoke) != o.smoke)
    throw InputError("--restart: checkpoint " + file.string() + " is of a " + (o.smoke ? "full" : "--smoke") +
                     " run: restart it " + (o.smoke ? "without" : "with") + " --smoke");
  return file;
}

std::vector<Override> overrides(const RunOptions& o) {
  std::vector<Override> out;
  for (const auto& s : o.sets) out.push_back(parse_override(s));
  return out;
}

}  // namespace

int command_check(const RunOptions& o, bool print_keys) {
  try {
    const CaseRunner* runner = nullptr;
    Case c = load_case(o.case_file, overrides(o), &runner);
    if (print_keys) {
      CaseSchema schema;
      declare_common_keys(schema, case_runners().names());
      if (runner->declare) runner->declare(schema);
      std::cout << schema.reference();
    } else {
      std::cout << c.resolved_toml();
      std::fprintf(stderr, "%s: ok (case kind \"%s\")\n", o.case_file.c_str(), c.string("case.kind").c_str());
    }
    return 0;
  } catch (const InputError& e) {
    return report_input_error(e);
  }
}

namespace {

/// The case kind of a run folder (from its case.resolved.toml), or "" when it has none.
std::string run_folder_kind(const std::filesystem::path& dir) {
  const auto file = dir / "case.resolved.toml";
  if (!std::filesystem::exists(file)) return "";
  try {
    const toml::table t = toml::parse_file(file.string());
    return t["case"]["kind"].value_or(std::string());
  } catch (const toml::parse_error&) {
    return "";
  }
}

}  // namespace

int command_post(const std::string& folder, const std::map<std::string, std::string>& options) {
  namespace fs = std::filesystem;
  const fs::path dir = folder, post = fs::path(SORTFLOW_SOURCE_ROOT) / "post";
  std::string script = "plot_run.py";
  std::vector<PostOption> accepted;
  std::string kind;
  if (fs::exists(dir / "summary.csv")) {
    script = "plot_sweep.py";
  } else {
    kind = run_folder_kind(dir);
    if (case_runners().contains(kind)) {
      const CaseRunner& r = case_runners().get(kind);
      if (!r.post_script.empty()) script = r.post_script;
      accepted = r.post_options;
    }
  }
  std::vector<std::string> args = {SORTFLOW_PYTHON_EXE, (post / script).string(), folder};
  for (const auto& [flag, value] : options) {
    const bool ok = std::any_of(accepted.begin(), accepted.end(), [&](const PostOption& p) { return p.flag == flag; });
    if (!ok) {
      std::fprintf(stderr, "error: %s is not an option of the plots of %s (%s)\n", flag.c_str(), folder.c_str(),
                   kind.empty() ? "no case kind" : ("case kind \"" + kind + "\"").c_str());
      return 2;
    }
    args.insert(args.end(), {flag, value});
  }
  std::string cmd;
  for (const auto& a : args) cmd += "'" + a + "' ";
  const int rc = std::system(cmd.c_str());
  return rc == 0 ? 0 : 1;
}

int command_run(const RunOptions& o) {
  const CaseRunner* runner = nullptr;
  std::filesystem::path out;
  try {
    Case c = load_case(o.case_file, overrides(o), &runner);
    out = !o.out_dir.empty()                     ? std::filesystem::path(o.out_dir)
          : !c.string("output.dir").empty() ? std::filesystem::path(c.string("output.dir"))
                                                 : std::filesystem::path("runs") / c.string("case.name");
    const std::filesystem::path restart = o.restart ? restart_file(o, c, out, *runner) : std::filesystem::path();
    const std::string why = mpi_rank() == 0 ? prepare_output_folder(out, c.resolved_toml()) : "";
    if (mpi_any(!why.empty())) throw InputError(why.empty() ? "the output folder is not writable on rank 0" : why);
    if (mpi_rank() == 0) {
      std::printf("sortflow %s: running %s (kind \"%s\") into %s\n", SORTFLOW_VERSION, o.case_file.c_str(),
                  c.string("case.kind").c_str(), out.c_str());
    }
    RunContext ctx;
    ctx.out_dir = out;
    ctx.smoke = o.smoke;
    ctx.quiet = o.quiet;
    ctx.restart = restart;
    if (mpi_rank() == 0 && !restart.empty()) std::printf("restarting from %s\n", restart.c_str());
    int rc = runner->run(c, ctx);
    if (mpi_rank() == 0 && rc == 0) std::printf("results in %s\n", std::filesystem::absolute(out).c_str());
    return rc;
  } catch (const InputError& e) {
    return report_input_error(e);
  } catch (const RunError& e) {
    std::fprintf(stderr, "run failed: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "run failed: %s\n", e.what());
    return 1;
  }
}

}  // namespace sortflow
