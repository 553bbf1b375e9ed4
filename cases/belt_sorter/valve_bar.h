// The valve bar (docs/CASES.md §2.8): n valves (nozzles) side by side across the transport at
// x_b = L + distance, covering y in [-w/2, w/2] (w the bar's width, default the belt's), valve
// k (0-based, from -y) spanning [y_k^-, y_k^+] = -w/2 + [k, k + 1] w / n, its nozzle at the
// centre y_k.
//
// A reject grain's deflection window from its predicted arrival (t_a, y_a, speed u;
// prediction.h), its extent across e_c and along e_l (detection.h), and its detection time t_d:
//   valves   every k whose span overlaps [y_a - e_c/2 - m_c, y_a + e_c/2 + m_c] (m_c the
//            margin across; none if that interval lies off the bar);
//   time     the grain's body passes the nozzles' line during
//            [t_a - (e_l/2 + m_l)/u, t_a + (e_l/2 + m_l)/u]  (m_l the margin along, a length);
//            a valve opens `delay` after it is commanded and no command precedes the
//            detection, so the jet starts at t_on = max(t_a - (e_l/2 + m_l)/u, t_d + delay)
//            and stays on until t_off = max(t_a + (e_l/2 + m_l)/u, t_on + min_duration).
// The windows of one valve are merged where they overlap or touch (sorted by t_on; a window
// starting at or before the current end extends it): the valve's timeline, whose total open
// time summed over the valves is the air consumption in nozzle-seconds.
//
// Keys [valves] (unit, default, range): count (0, >= 0; 0: no valve bar, no sorting),
// distance (m, 0.05, > detection.offset, < bins.length), width (m, 0: the belt width, >= 0),
// delay (s, 0.002, >= 0), min_duration (s, 0.0025, >= 0), margin_along (m, 0.002, >= 0),
// margin_across (m, 0.001, >= 0).
#pragma once

#include <string>
#include <vector>

#include "cases/belt_sorter/prediction.h"
#include "core/checkpoint.h"

namespace sortflow::belt_sorter {

struct ValveBarSpec {
  int count = 16;
  double distance = 0.05;                              ///< x_b - L (m)
  double width = 0.16;                                 ///< m
  double delay = 0.002;                                ///< s
  double min_duration = 0.0025;                        ///< s
  double margin_along = 0.002, margin_across = 0.001;  ///< m
  double pitch() const { return width / count; }
  /// y of valve k's lower edge and centre (m).
  double lo(int k) const { return -0.5 * width + k * pitch(); }
  double centre(int k) const { return lo(k) + 0.5 * pitch(); }
};

/// One opening: valves [first, last] from t_on to t_off (s).
struct ValveWindow {
  int first = 0, last = -1;  ///< last < first: no valve
  double t_on = 0, t_off = 0;
  bool empty() const { return last < first; }
};

/// An interval of a valve's timeline and how many windows were merged into it.
struct Opening {
  double t_on = 0, t_off = 0;
  int n_windows = 1;
};

/// The window of a grain detected at t_detect with extents e_across, e_along (m) predicted to
/// arrive as `a` (empty if `a` is not valid or off the bar).
ValveWindow deflection_window(const ValveBarSpec& bar, const Arrival& a, double t_detect,
                              double e_across, double e_along);

/// Per valve, its merged openings (sorted, disjoint).
class ValveTimeline {
 public:
  explicit ValveTimeline(int n_valves) : open_(n_valves) {}
  /// Adds a window to each of its valves (merge() afterwards).
  void add(const ValveWindow& w);
  /// Sorts and merges each valve's windows.
  void merge();
  const std::vector<Opening>& openings(int valve) const { return open_[valve]; }
  int n_valves() const { return int(open_.size()); }
  /// Is `valve` open at some time in [t0, t1]? If so, the first such time.
  bool open_during(int valve, double t0, double t1, double* first = nullptr) const;
  /// Total open time summed over the valves (nozzle-seconds) and the number of openings.
  double open_time() const;
  long n_openings() const;
  /// Every valve's openings (a restart continues the live timeline, sorting.h).
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  /// InputError naming the checkpoint if its valve count differs.
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

 private:
  std::vector<std::vector<Opening>> open_;
};

/// The merged openings of one valve's windows (any order).
std::vector<Opening> merge_openings(std::vector<Opening> windows);

}  // namespace sortflow::belt_sorter
