// Progress and timing of long runs.
//
// Progress: on a terminal, a live line rewritten in place ("step 120  t = 0.120 s  dt =
// 1.0e-03  wall 12.3 s  ETA 1m40s  newton 2  ksp 14"); otherwise (a log file, CI) one line
// every `log_every` steps. The caller adds named counters to each update.
// PhaseTimers: wall-time accumulators by phase name, used with a scope guard, printed as
// a table (total, %, calls, per call) at the end of a run.
#pragma once

#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace sortflow {

class Progress {
 public:
  /// `t_end`: simulated end time (for the ETA); output to `stream` (default stdout).
  Progress(double t_end, int log_every, bool quiet = false, std::FILE* stream = stdout);
  /// Report step `step` at simulated time `t` with step size `dt` and extra counters.
  void update(long step, double t, double dt,
              const std::vector<std::pair<std::string, double>>& counters = {});
  /// End the live line (newline) and print a final summary line.
  void finish(long step, double t);
  bool is_terminal() const { return tty_; }
  double elapsed() const;

 private:
  std::string line(long step, double t, double dt,
                   const std::vector<std::pair<std::string, double>>& counters) const;
  double t_end_;
  int log_every_;
  bool quiet_, tty_;
  std::FILE* stream_;
  std::chrono::steady_clock::time_point start_;
  double last_print_ = -1.0;
  bool dirty_ = false;
};

class PhaseTimers {
 public:
  class Scope {
   public:
    Scope(PhaseTimers& t, const std::string& name) : t_(t), name_(name), start_(clock::now()) {}
    ~Scope() { t_.add(name_, std::chrono::duration<double>(clock::now() - start_).count()); }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

   private:
    using clock = std::chrono::steady_clock;
    PhaseTimers& t_;
    std::string name_;
    clock::time_point start_;
  };
  /// Time a block: `auto _ = timers.scope("fluid solve");`
  Scope scope(const std::string& name) { return Scope(*this, name); }
  void add(const std::string& name, double seconds);
  double total(const std::string& name) const;
  long calls(const std::string& name) const;
  /// The table: phase, total s, % of `wall` (or of the sum), calls, ms per call.
  std::string table(double wall = 0.0) const;

 private:
  struct Entry {
    double seconds = 0.0;
    long calls = 0;
    int order = 0;
  };
  std::map<std::string, Entry> entries_;
};

/// "1h02m", "3m20s", "12.3s".
std::string format_duration(double seconds);

}  // namespace sortflow
