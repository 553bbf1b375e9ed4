#include "contact_nscd/start_check.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <unordered_map>

namespace sortflow::nscd {

namespace {

/// The member spheres binned in a uniform grid of cell size h (hash of the cell's integer
/// coordinates), for the facet checks.
class SphereGrid {
 public:
  SphereGrid(const std::vector<Vec3>& x, double h) : h_(h) {
    for (std::size_t i = 0; i < x.size(); ++i)
      cells_[key(cell(x[i]))].push_back(static_cast<Index>(i));
  }
  /// Calls f(i) for every sphere in the cells the box [lo, hi] overlaps.
  template <class F>
  void visit(const Vec3& lo, const Vec3& hi, F&& f) const {
    const auto a = cell(lo), b = cell(hi);
    for (long i = a[0]; i <= b[0]; ++i)
      for (long j = a[1]; j <= b[1]; ++j)
        for (long k = a[2]; k <= b[2]; ++k) {
          auto it = cells_.find(key({i, j, k}));
          if (it != cells_.end())
            for (Index s : it->second) f(s);
        }
  }

 private:
  std::array<long, 3> cell(const Vec3& x) const {
    return {static_cast<long>(std::floor(x.x() / h_)), static_cast<long>(std::floor(x.y() / h_)),
            static_cast<long>(std::floor(x.z() / h_))};
  }
  static std::uint64_t key(const std::array<long, 3>& c) {
    const auto u = [](long v) { return static_cast<std::uint64_t>(v) & 0x1fffff; };
    return u(c[0]) | (u(c[1]) << 21) | (u(c[2]) << 42);
  }
  double h_;
  std::unordered_map<std::uint64_t, std::vector<Index>> cells_;
};

/// A centre behind a one-sided wall (rest placement), within its footprint and closer to it
/// than its larger side: where a wall placed the wrong way round holds its grains.
bool behind_wall(const Finite& f, const Vec3& x) {
  if (f.kind != FiniteKind::wall) return false;
  const Vec3 d = x - f.o;
  const double s = d.dot(f.e1), u = d.dot(f.e2), w = d.dot(f.n);
  return s >= 0 && s <= f.l1 && u >= 0 && u <= f.l2 && w <= 0 && w >= -std::max(f.l1, f.l2);
}

struct GroupTally {
  std::vector<char> overlapping, behind;  // per grain
  double deepest = 0.0;
};

}  // namespace

std::vector<StartPlacement> start_placement(const GrainSystem& sys, double depth) {
  std::vector<Vec3> x;
  std::vector<double> r;
  std::vector<Index> body;
  sys.member_spheres(x, r, body);
  const Obstacles& ob = sys.obstacles();
  const std::size_t n_grains = sys.grains().size();
  std::vector<GroupTally> tally(ob.n_groups());
  for (auto& t : tally) {
    t.overlapping.assign(n_grains, 0);
    t.behind.assign(n_grains, 0);
  }
  auto overlap = [&](int g, Index s, double gap) {
    if (gap >= -depth) return;
    tally[g].overlapping[body[s]] = 1;
    tally[g].deepest = std::max(tally[g].deepest, -gap);
  };
  for (const Plane& p : ob.planes())
    for (std::size_t s = 0; s < x.size(); ++s) {
      const double d = (x[s] - p.p).dot(p.n);
      if (d < 0)
        tally[p.group].behind[body[s]] = 1;
      else
        overlap(p.group, static_cast<Index>(s), d - r[s]);
    }
  if (!x.empty() && (!ob.triangles().empty() || !ob.segments().empty())) {
    const double r_max = *std::max_element(r.begin(), r.end());
    const SphereGrid grid(x, 2 * r_max);
    const Vec3 pad = Vec3::Constant(r_max);
    auto check_facet = [&](int g, const Vec3& lo, const Vec3& hi, auto&& closest) {
      grid.visit(lo - pad, hi + pad, [&](Index s) {
        const ClosestPoint c = closest(x[s]);
        if (c.valid) overlap(g, s, (x[s] - c.q).norm() - r[s]);
      });
    };
    for (std::size_t k = 0; k < ob.triangles().size(); ++k) {
      const Triangle& t = ob.triangles()[k];
      const Vec3 a = ob.vertex(t.v[0]), b = ob.vertex(t.v[1]), c = ob.vertex(t.v[2]);
      check_facet(t.group, a.cwiseMin(b).cwiseMin(c), a.cwiseMax(b).cwiseMax(c),
                  [&](const Vec3& p) { return ob.closest_on_triangle(static_cast<Index>(k), p); });
    }
    for (std::size_t k = 0; k < ob.segments().size(); ++k) {
      const Segment& sg = ob.segments()[k];
      const Vec3 a = ob.vertex(sg.v[0]), b = ob.vertex(sg.v[1]);
      check_facet(sg.group, a.cwiseMin(b), a.cwiseMax(b),
                  [&](const Vec3& p) { return ob.closest_on_segment(static_cast<Index>(k), p); });
    }
  }
  for (Index k = 0; k < static_cast<Index>(ob.finites().size()); ++k) {
    const Finite& f = ob.finites()[k];
    for (std::size_t s = 0; s < x.size(); ++s) {
      const ObstacleContact c = ob.closest_on_finite(k, x[s]);
      if (c.valid)
        overlap(f.group, static_cast<Index>(s), c.dist - r[s]);
      else if (behind_wall(f, x[s] - ob.displacement(f.group, f.o)))
        tally[f.group].behind[body[s]] = 1;
    }
  }
  std::vector<StartPlacement> out;
  for (int g = 0; g < ob.n_groups(); ++g) {
    StartPlacement p;
    p.group = ob.group(g).name;
    for (std::size_t i = 0; i < n_grains; ++i) {
      p.behind += tally[g].behind[i];
      p.overlapping += tally[g].overlapping[i] && !tally[g].behind[i];
    }
    p.deepest = tally[g].deepest;
    if (p.behind > 0 || p.overlapping > 0) out.push_back(p);
  }
  return out;
}

std::vector<std::string> describe(const std::vector<StartPlacement>& placement) {
  std::vector<std::string> lines;
  for (const auto& p : placement) {
    std::ostringstream os;
    os.precision(3);
    os << "obstacle \"" << p.group << "\": ";
    if (p.behind > 0)
      os << p.behind
         << " grain(s) start behind a plane or one-sided wall (on its outer side): the "
         << "first step pushes them through it (a wall: when they reach it)" << (p.overlapping > 0 ? "; " : "");
    if (p.overlapping > 0)
      os << p.overlapping << " grain(s) start overlapping it (deepest " << p.deepest * 1e3
         << " mm): the first step pushes them out";
    lines.push_back(os.str());
  }
  return lines;
}

}  // namespace sortflow::nscd
