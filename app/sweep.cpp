#include "app/sweep.h"

#include "core/checkpoint.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "core/input_error.h"
#include "core/parallel.h"
#include "core/runner.h"

extern char** environ;

namespace sortflow {

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, sep)) out.push_back(cur);
  if (!s.empty() && s.back() == sep) out.push_back("");
  return out;
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\r')) s.pop_back();
  while (!s.empty() && s.front() == ' ') s.erase(0, 1);
  return s;
}

std::string sanitize(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_') ? c : '_';
  return out;
}

/// The last segment of a key, for folder names: "boundary.walls.penalty" -> "penalty".
std::string short_key(const std::string& key) {
  auto p = key.rfind('.');
  return p == std::string::npos ? key : key.substr(p + 1);
}

std::map<std::string, std::string> read_status(const std::filesystem::path& dir) {
  std::map<std::string, std::string> s;
  std::ifstream in(dir / "status.toml");
  std::string line;
  while (std::getline(in, line)) {
    auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    std::string v = trim(line.substr(eq + 1));
    if (v.size() >= 2 && v.front() == '"') v = v.substr(1, v.size() - 2);
    s[trim(line.substr(0, eq))] = v;
  }
  return s;
}

std::vector<std::pair<std::string, std::string>> read_metrics(const std::filesystem::path& dir) {
  std::vector<std::pair<std::string, std::string>> m;
  std::ifstream in(dir / "metrics.csv");
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (header) {
      header = false;
      continue;
    }
    auto c = line.find(',');
    if (c != std::string::npos) m.push_back({trim(line.substr(0, c)), trim(line.substr(c + 1))});
  }
  return m;
}

}  // namespace

int threads_per_job(int jobs) {
  const long cores = sysconf(_SC_NPROCESSORS_ONLN);
  return static_cast<int>(std::max(1L, cores / std::max(1, jobs)));
}

namespace {

/// Start `sortflow run` for a variant (with --restart when it resumes from a checkpoint);
/// returns the child pid.
pid_t launch(const SweepOptions& o, const Variant& v, const std::filesystem::path& dir, bool resume) {
  std::vector<std::string> args = {o.exe, "run", o.case_file, "--out", dir.string(), "--quiet"};
  if (resume) args.push_back("--restart");
  for (const auto& s : o.sets) args.insert(args.end(), {"--set", s});
  for (const auto& [k, val] : v.values) args.insert(args.end(), {"--set", k + "=" + val});
  if (o.smoke) args.push_back("--smoke");
  // The child is a plain (singleton) process: drop the MPI launcher's environment.
  std::vector<std::string> env;
  bool omp_threads_set = false;
  for (char** e = environ; *e; ++e) {
    std::string s = *e;
    if (s.rfind("OMPI_COMM", 0) == 0 || s.rfind("PMIX_", 0) == 0 || s.rfind("OMPI_MCA_orte", 0) == 0 ||
        s.rfind("OMPI_MCA_ess", 0) == 0 || s.rfind("OMPI_MCA_pmix", 0) == 0 || s.rfind("PMI_", 0) == 0)
      continue;
    omp_threads_set = omp_threads_set || s.rfind("OMP_NUM_THREADS=", 0) == 0;
    env.push_back(s);
  }
  // K variants at a time share the cores: each gets cores / K OpenMP threads (the grains'
  // threads = 0), unless OMP_NUM_THREADS says otherwise.
  if (!omp_threads_set) env.push_back("OMP_NUM_THREADS=" + std::to_string(threads_per_job(o.jobs)));
  std::filesystem::create_directories(dir);
  pid_t pid = fork();
  if (pid == 0) {
    int fd = open((dir / "run.log").c_str(), O_WRONLY | O_CREAT | (resume ? O_APPEND : O_TRUNC), 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    std::vector<char*> argv, envp;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    for (auto& e : env) envp.push_back(e.data());
    envp.push_back(nullptr);
    execve(argv[0], argv.data(), envp.data());
    std::perror("execve");
    _exit(127);
  }
  return pid;
}

/// A variant's outcome for status.toml: "ok", "killed" (ended by a signal) or "failed".
const char* run_status(int wstatus) {
  if (WIFSIGNALED(wstatus)) return "killed";
  return WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0 ? "ok" : "failed";
}

/// Whether a variant not done resumes from its newest checkpoint: it ran before (killed,
/// failed, or interrupted with the sweep: a run.log without status.toml) and has one (said).
bool resumes(const Variant& v, const std::filesystem::path& dir) {
  auto status = read_status(dir);
  const std::string before = status.count("status")                   ? status["status"]
                             : std::filesystem::exists(dir / "run.log") ? "interrupted"
                                                                        : "";
  const std::filesystem::path ck = newest_checkpoint(dir);
  if (before.empty() || ck.empty()) return false;
  std::printf("  %s: %s before, resuming from %s\n", v.name.c_str(), before.c_str(), ck.c_str());
  return true;
}

void write_summary(const std::filesystem::path& root, const std::vector<Variant>& variants,
                   const std::vector<std::string>& keys) {
  std::vector<std::string> metric_keys;
  std::set<std::string> seen;
  std::vector<std::vector<std::pair<std::string, std::string>>> metrics;
  for (const auto& v : variants) {
    metrics.push_back(read_metrics(root / v.name));
    for (const auto& [k, val] : metrics.back())
      if (seen.insert(k).second) metric_keys.push_back(k);
  }
  std::ofstream out(root / "summary.csv");
  out << "variant";
  for (const auto& k : keys) out << "," << k;
  out << ",status,exit_code,wall_s";
  for (const auto& k : metric_keys) out << "," << k;
  out << "\n";
  for (std::size_t i = 0; i < variants.size(); ++i) {
    const auto& v = variants[i];
    auto st = read_status(root / v.name);
    out << v.name;
    for (const auto& k : keys) {
      std::string val;
      for (const auto& [vk, vv] : v.values)
        if (vk == k) val = vv;
      out << "," << val;
    }
    out << "," << (st.count("status") ? st["status"] : "not run") << "," << st["exit_code"] << ","
        << st["wall_s"];
    for (const auto& k : metric_keys) {
      std::string val;
      for (const auto& [mk, mv] : metrics[i])
        if (mk == k) val = mv;
      out << "," << val;
    }
    out << "\n";
  }
}

}  // namespace

std::vector<Variant> expand_variants(const SweepOptions& o, long base_seed) {
  std::vector<std::pair<std::string, std::vector<std::string>>> axes;
  for (const auto& v : o.vary) {
    auto eq = v.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 >= v.size())
      throw InputError("--vary expects key=v1,v2,..., got \"" + v + "\"");
    auto values = split(v.substr(eq + 1), ',');
    for (auto& x : values) {
      x = trim(x);
      if (x.empty()) throw InputError("--vary " + v + ": empty value in the list");
    }
    axes.push_back({trim(v.substr(0, eq)), values});
  }
  std::vector<std::vector<std::pair<std::string, std::string>>> rows = {{}};
  for (const auto& [key, values] : axes) {
    std::vector<std::vector<std::pair<std::string, std::string>>> next;
    for (const auto& r : rows)
      for (const auto& val : values) {
        auto n = r;
        n.push_back({key, val});
        next.push_back(n);
      }
    rows = next;
  }
  if (!o.table.empty()) {
    std::ifstream in(o.table);
    if (!in) throw InputError("--table: cannot read " + o.table);
    std::string line;
    std::getline(in, line);
    auto header = split(line, ',');
    for (auto& h : header) h = trim(h);
    std::vector<std::vector<std::pair<std::string, std::string>>> table_rows;
    int lineno = 1;
    while (std::getline(in, line)) {
      ++lineno;
      if (trim(line).empty() || line[0] == '#') continue;
      auto cells = split(line, ',');
      if (cells.size() != header.size())
        throw InputError("--table " + o.table + ":" + std::to_string(lineno) + ": " + std::to_string(cells.size()) +
                         " values for " + std::to_string(header.size()) + " columns");
      std::vector<std::pair<std::string, std::string>> r;
      for (std::size_t i = 0; i < header.size(); ++i) r.push_back({header[i], trim(cells[i])});
      table_rows.push_back(r);
    }
    std::vector<std::vector<std::pair<std::string, std::string>>> next;
    for (const auto& r : rows)
      for (const auto& t : table_rows) {
        auto n = r;
        n.insert(n.end(), t.begin(), t.end());
        next.push_back(n);
      }
    rows = next;
  }
  if (o.seeds < 1) throw InputError("--seeds must be >= 1, got " + std::to_string(o.seeds));
  std::vector<Variant> out;
  for (const auto& r : rows)
    for (int s = 0; s < o.seeds; ++s) {
      Variant v;
      v.values = r;
      std::string name;
      std::vector<std::string> parts;
      for (const auto& [k, val] : r) parts.push_back(sanitize(short_key(k)) + "=" + sanitize(val));
      if (o.seeds > 1 || r.empty()) {
        v.values.push_back({"case.seed", std::to_string(base_seed + s)});
        parts.push_back("seed=" + std::to_string(base_seed + s));
      }
      for (const auto& p : parts) {
        if (!name.empty()) name.push_back('_');
        name.append(p);
      }
      char idx[16];
      std::snprintf(idx, sizeof idx, "%03zu_", out.size());
      v.name = idx + name;
      out.push_back(v);
    }
  return out;
}

int command_sweep(const SweepOptions& o) {
  std::vector<Variant> variants;
  std::filesystem::path root;
  std::vector<std::string> keys;
  try {
    std::vector<Override> fixed;
    for (const auto& s : o.sets) fixed.push_back(parse_override(s));
    Case base = load_case(o.case_file, fixed);
    variants = expand_variants(o, base.integer("case.seed"));
    // Validate every variant before running any.
    std::vector<std::string> errors;
    for (const auto& v : variants) {
      auto ov = fixed;
      for (const auto& [k, val] : v.values) ov.push_back(parse_override(k + "=" + val));
      try {
        load_case(o.case_file, ov);
      } catch (const InputError& e) {
        for (const auto& m : e.messages()) errors.push_back("variant " + v.name + ": " + m);
      }
    }
    if (!errors.empty()) throw InputError(errors);
    root = !o.out_dir.empty() ? std::filesystem::path(o.out_dir)
                              : std::filesystem::path("runs") / (base.string("case.name") + "-sweep");
    for (const auto& [k, val] : variants.front().values) keys.push_back(k);
  } catch (const InputError& e) {
    if (mpi_rank() == 0)
      for (const auto& m : e.messages()) std::fprintf(stderr, "error: %s\n", m.c_str());
    return 2;
  }
  const int rank = mpi_rank(), size = mpi_size();
  std::filesystem::create_directories(root);
  std::vector<std::size_t> mine;
  for (std::size_t i = 0; i < variants.size(); ++i)
    if (static_cast<int>(i % size) == rank) mine.push_back(i);
  if (rank == 0)
    std::printf("sweep: %zu variants of %s into %s, %d at a time%s\n", variants.size(), o.case_file.c_str(),
                root.c_str(), o.jobs, size > 1 ? (" on " + std::to_string(size) + " ranks").c_str() : "");
  std::map<pid_t, std::pair<std::size_t, std::chrono::steady_clock::time_point>> running;
  std::size_t next = 0, done = 0, failed = 0, skipped = 0;
  auto finish = [&](pid_t pid, int wstatus) {
    auto [i, t0] = running[pid];
    running.erase(pid);
    double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    int rc = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : 128 + WTERMSIG(wstatus);
    std::ofstream(root / variants[i].name / "status.toml")
        << "status = \"" << run_status(wstatus) << "\"\nexit_code = " << rc << "\nwall_s = " << wall << "\n";
    ++done;
    if (rc != 0) ++failed;
    std::printf("  [%zu/%zu] %s: %s (%.1f s)%s\n", done + skipped, mine.size(), variants[i].name.c_str(),
                rc == 0 ? "ok" : WIFSIGNALED(wstatus) ? "KILLED" : "FAILED", wall, rc == 0 ? "" : ("  see " + (root / variants[i].name / "run.log").string()).c_str());
    std::fflush(stdout);
  };
  while (next < mine.size() || !running.empty()) {
    while (next < mine.size() && static_cast<int>(running.size()) < std::max(1, o.jobs)) {
      std::size_t i = mine[next++];
      auto dir = root / variants[i].name;
      if (read_status(dir)["status"] == "ok") {
        ++skipped;
        std::printf("  [%zu/%zu] %s: already done, skipped\n", done + skipped, mine.size(), variants[i].name.c_str());
        continue;
      }
      pid_t pid = launch(o, variants[i], dir, resumes(variants[i], dir));
      running[pid] = {i, std::chrono::steady_clock::now()};
    }
    if (running.empty()) break;
    int wstatus = 0;
    pid_t pid = waitpid(-1, &wstatus, 0);
    if (pid > 0 && running.count(pid)) finish(pid, wstatus);
  }
  if (size > 1) {
    // Wait for every rank before rank 0 reads all the folders.
    sortflow::mpi_barrier();
  }
  if (rank == 0) {
    write_summary(root, variants, keys);
    std::printf("sweep done: %zu run, %zu skipped, %zu failed; summary %s\n", done, skipped, failed,
                (root / "summary.csv").c_str());
  }
  return failed ? 1 : 0;
}

}  // namespace sortflow
