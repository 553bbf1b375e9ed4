#include "core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace sortflow {

std::string format_duration(double s) {
  char buf[32];
  if (!std::isfinite(s) || s < 0) return "?";
  if (s < 60)
    std::snprintf(buf, sizeof buf, "%.1fs", s);
  else if (s < 3600)
    std::snprintf(buf, sizeof buf, "%dm%02ds", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  else
    std::snprintf(buf, sizeof buf, "%dh%02dm", static_cast<int>(s) / 3600, (static_cast<int>(s) % 3600) / 60);
  return buf;
}

Progress::Progress(double t_end, int log_every, bool quiet, std::FILE* stream)
    : t_end_(t_end), log_every_(std::max(1, log_every)), quiet_(quiet), tty_(isatty(fileno(stream)) != 0),
      stream_(stream), start_(std::chrono::steady_clock::now()) {}

double Progress::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

std::string Progress::line(long step, double t, double dt,
                           const std::vector<std::pair<std::string, double>>& counters) const {
  double wall = elapsed();
  double eta = t > 0 ? wall * (t_end_ - t) / t : -1;
  char buf[256];
  std::snprintf(buf, sizeof buf, "step %6ld  t = %.4f / %.4g s  dt = %.2e  wall %s  ETA %s", step, t, t_end_, dt,
                format_duration(wall).c_str(), format_duration(std::max(0.0, eta)).c_str());
  std::string s = buf;
  for (const auto& [name, v] : counters) {
    std::ostringstream os;
    os.precision(4);
    os << "  " << name << " " << v;
    s += os.str();
  }
  return s;
}

void Progress::update(long step, double t, double dt,
                      const std::vector<std::pair<std::string, double>>& counters) {
  if (quiet_) return;
  if (tty_) {
    double now = elapsed();
    if (now - last_print_ < 0.2) return;  // at most 5 refreshes a second
    last_print_ = now;
    std::fprintf(stream_, "\r%s\033[K", line(step, t, dt, counters).c_str());
    dirty_ = true;
  } else if (step % log_every_ == 0) {
    std::fprintf(stream_, "%s\n", line(step, t, dt, counters).c_str());
  }
  std::fflush(stream_);
}

void Progress::finish(long step, double t) {
  if (quiet_) return;
  if (dirty_) std::fprintf(stream_, "\n");
  std::fprintf(stream_, "finished: %ld steps, t = %.6g s, wall %s\n", step, t, format_duration(elapsed()).c_str());
  std::fflush(stream_);
}

void PhaseTimers::add(const std::string& name, double seconds) {
  auto [it, inserted] = entries_.try_emplace(name);
  if (inserted) it->second.order = static_cast<int>(entries_.size());
  it->second.seconds += seconds;
  it->second.calls += 1;
}

double PhaseTimers::total(const std::string& name) const {
  auto it = entries_.find(name);
  return it == entries_.end() ? 0.0 : it->second.seconds;
}

long PhaseTimers::calls(const std::string& name) const {
  auto it = entries_.find(name);
  return it == entries_.end() ? 0 : it->second.calls;
}

std::string PhaseTimers::table(double wall) const {
  std::vector<std::pair<std::string, Entry>> rows(entries_.begin(), entries_.end());
  std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.second.order < b.second.order; });
  double sum = 0;
  for (const auto& r : rows) sum += r.second.seconds;
  double ref = wall > 0 ? wall : sum;
  std::ostringstream os;
  char buf[160];
  std::snprintf(buf, sizeof buf, "%-28s %10s %7s %9s %12s\n", "phase", "total s", "%", "calls", "ms/call");
  os << buf;
  for (const auto& [name, e] : rows) {
    std::snprintf(buf, sizeof buf, "%-28s %10.3f %6.1f%% %9ld %12.3f\n", name.c_str(), e.seconds,
                  ref > 0 ? 100.0 * e.seconds / ref : 0.0, e.calls, e.calls ? 1e3 * e.seconds / e.calls : 0.0);
    os << buf;
  }
  if (wall > 0) {
    std::snprintf(buf, sizeof buf, "%-28s %10.3f %6.1f%%\n", "(wall)", wall, 100.0);
    os << buf;
  }
  return os.str();
}

}  // namespace sortflow
