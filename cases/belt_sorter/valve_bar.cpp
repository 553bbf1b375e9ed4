#include "cases/belt_sorter/valve_bar.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/input_error.h"

namespace sortflow::belt_sorter {

ValveWindow deflection_window(const ValveBarSpec& bar, const Arrival& a, double t_detect,
                              double e_across, double e_along) {
  ValveWindow w;
  if (!a.valid || !(a.speed > 0)) return w;
  const double y0 = a.y - 0.5 * e_across - bar.margin_across;
  const double y1 = a.y + 0.5 * e_across + bar.margin_across;
  const double p = bar.pitch();
  // valve k overlaps [y0, y1] if lo(k) < y1 and lo(k) + p > y0
  const int first = std::max(0, int(std::floor((y0 + 0.5 * bar.width) / p)));
  const int last = std::min(bar.count - 1, int(std::ceil((y1 + 0.5 * bar.width) / p)) - 1);
  if (last < first) return w;
  w.first = first;
  w.last = last;
  const double half = (0.5 * e_along + bar.margin_along) / a.speed;
  w.t_on = std::max(a.t - half, t_detect + bar.delay);
  w.t_off = std::max(a.t + half, w.t_on + bar.min_duration);
  return w;
}

std::vector<Opening> merge_openings(std::vector<Opening> windows) {
  std::sort(windows.begin(), windows.end(),
            [](const Opening& a, const Opening& b) { return a.t_on < b.t_on; });
  std::vector<Opening> out;
  for (const Opening& w : windows) {
    if (!out.empty() && w.t_on <= out.back().t_off) {
      out.back().t_off = std::max(out.back().t_off, w.t_off);
      out.back().n_windows += w.n_windows;
    } else {
      out.push_back(w);
    }
  }
  return out;
}

void ValveTimeline::add(const ValveWindow& w) {
  for (int k = w.first; k <= w.last; ++k) open_[k].push_back({w.t_on, w.t_off, 1});
}

void ValveTimeline::merge() {
  for (auto& v : open_) v = merge_openings(std::move(v));
}

bool ValveTimeline::open_during(int valve, double t0, double t1, double* first) const {
  const auto& v = open_[valve];
  // the first opening ending at or after t0
  auto it = std::lower_bound(v.begin(), v.end(), t0,
                             [](const Opening& o, double t) { return o.t_off < t; });
  if (it == v.end() || it->t_on > t1) return false;
  if (first) *first = std::max(t0, it->t_on);
  return true;
}

double ValveTimeline::open_time() const {
  double s = 0;
  for (const auto& v : open_)
    for (const Opening& o : v) s += o.t_off - o.t_on;
  return s;
}

long ValveTimeline::n_openings() const {
  long n = 0;
  for (const auto& v : open_) n += long(v.size());
  return n;
}

void ValveTimeline::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  std::vector<long> counts;
  std::vector<Opening> all;
  for (const auto& v : open_) {
    counts.push_back(long(v.size()));
    all.insert(all.end(), v.begin(), v.end());
  }
  ck.put(prefix + "counts", counts);
  ck.put(prefix + "openings", all);
}

void ValveTimeline::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  std::vector<long> counts;
  std::vector<Opening> all;
  ck.get(prefix + "counts", counts);
  ck.get(prefix + "openings", all);
  long total = 0;
  for (const long n : counts) total += n;
  if (counts.size() != open_.size() || total != long(all.size()))
    throw InputError("checkpoint " + ck.path().string() + ": " + prefix + " holds " +
                     std::to_string(counts.size()) + " valves' openings, the bar has " +
                     std::to_string(open_.size()));
  std::size_t k = 0;
  for (std::size_t v = 0; v < open_.size(); ++v) {
    open_[v].assign(all.begin() + k, all.begin() + k + counts[v]);
    k += counts[v];
  }
}

}  // namespace sortflow::belt_sorter
