// Geometric ejection (docs/CASES.md §2.8): valve k's influence zone is the box
//     Z_k = [x_b - a, x_b + a] x [y_k - b, y_k + b]   (top view; any height)
// around its nozzle (x_b the valve bar, y_k the nozzle's y, valve_bar.h), a = zone_length / 2,
// b = zone_width / 2 (zone_width 0: the valve pitch, so the zones tile the bar). A grain is
// deflected if its centre is inside Z_k at some time at which valve k is open. The centre
// moves linearly between step ends (detection.h records those steps), so on a step from
// (t0, p0) to (t1, p1) the time in Z_k is the clipping of the segment to the box
// (Liang-Barsky): an interval [t_in, t_out] of [t0, t1], or none; the grain is deflected at
// the first time of that interval at which the valve is open.
//
// No valve acts on the simulated grains: a deflected grain is counted as ejected into the
// reject bin, every other one keeps the bin its simulated (free) flight reached. So one run's
// stream serves every prediction model, and the machine's bins.csv stays the free flight's.
//
// Keys [ejection] (unit, default, range): kind ("geometric"), zone_length (m, 0.01, > 0),
// zone_width (m, 0: the valve pitch, >= 0).
#pragma once

#include <vector>

#include "cases/belt_sorter/detection.h"
#include "cases/belt_sorter/valve_bar.h"

namespace sortflow::belt_sorter {

struct EjectionSpec {
  double zone_length = 0.01;  ///< m
  double zone_width = 0;      ///< m (0: the valve pitch)
};

/// The first deflection of a grain.
struct Deflection {
  bool deflected = false;
  int valve = -1;
  double t = 0;  ///< s
};

/// The part [t_in, t_out] of a step segment inside the box [x0, x1] x [y0, y1]; false if none.
bool clip_segment(const PathSegment& s, double x0, double x1, double y0, double y1, double* t_in,
                  double* t_out);

class GeometricEjection {
 public:
  GeometricEjection(const ValveBarSpec& bar, double x_bar, const EjectionSpec& spec);
  /// Whether the grain on `path` is deflected by the valves of `timeline`, and when, by which.
  Deflection judge(const std::vector<PathSegment>& path, const ValveTimeline& timeline) const;
  double half_width() const { return b_; }

 private:
  ValveBarSpec bar_;
  double x_bar_, a_, b_;
};

}  // namespace sortflow::belt_sorter
