#include "cases/belt_sorter/ejection.h"

#include <algorithm>
#include <cmath>

namespace sortflow::belt_sorter {

bool clip_segment(const PathSegment& s, double x0, double x1, double y0, double y1, double* t_in,
                  double* t_out) {
  // p(u) = p0 + u (p1 - p0), u in [0, 1]; keep lo <= p0_d + u d_d <= hi in both directions
  double u0 = 0, u1 = 1;
  const auto clip = [&](double p, double d, double lo, double hi) {
    if (d == 0) return p >= lo && p <= hi;
    double a = (lo - p) / d, b = (hi - p) / d;
    if (a > b) std::swap(a, b);
    u0 = std::max(u0, a);
    u1 = std::min(u1, b);
    return u0 <= u1;
  };
  if (!clip(s.x0, s.x1 - s.x0, x0, x1) || !clip(s.y0, s.y1 - s.y0, y0, y1)) return false;
  *t_in = s.t0 + u0 * (s.t1 - s.t0);
  *t_out = s.t0 + u1 * (s.t1 - s.t0);
  return true;
}

GeometricEjection::GeometricEjection(const ValveBarSpec& bar, double x_bar,
                                     const EjectionSpec& spec)
    : bar_(bar),
      x_bar_(x_bar),
      a_(0.5 * spec.zone_length),
      b_(0.5 * (spec.zone_width > 0 ? spec.zone_width : bar.pitch())) {}

Deflection GeometricEjection::judge(const std::vector<PathSegment>& path,
                                    const ValveTimeline& timeline) const {
  Deflection best;
  for (const PathSegment& s : path) {
    const double ylo = std::min(s.y0, s.y1) - b_, yhi = std::max(s.y0, s.y1) + b_;
    // the valves whose zone the segment's y range can reach
    const int k0 = std::max(0, int(std::floor((ylo + 0.5 * bar_.width) / bar_.pitch())) - 1);
    const int k1 =
        std::min(bar_.count - 1, int(std::ceil((yhi + 0.5 * bar_.width) / bar_.pitch())));
    for (int k = k0; k <= k1; ++k) {
      double t_in = 0, t_out = 0, t = 0;
      const double yk = bar_.centre(k);
      if (!clip_segment(s, x_bar_ - a_, x_bar_ + a_, yk - b_, yk + b_, &t_in, &t_out)) continue;
      if (!timeline.open_during(k, t_in, t_out, &t)) continue;
      if (!best.deflected || t < best.t) best = {true, k, t};
    }
  }
  return best;
}

}  // namespace sortflow::belt_sorter
