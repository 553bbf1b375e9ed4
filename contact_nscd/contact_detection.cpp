#include "contact_nscd/contact_detection.h"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace sortflow::nscd {

double ContactDetection::max_displacement(const Grains& g) const {
  if (x_build_.size() != static_cast<std::size_t>(g.size())) return 1e300;
  double m2 = 0.0;
  const Index n = g.size();
#pragma omp parallel for reduction(max : m2) schedule(static) if (n > 2048)
  for (Index i = 0; i < n; ++i) m2 = std::max(m2, (g.x[i] - x_build_[i]).squaredNorm());
  return std::sqrt(m2);
}

bool ContactDetection::needs_rebuild(const Grains& g, const Obstacles& obs, double alert, double h,
                                     double v_max) const {
  if (n_builds_ == 0) return true;
  double d = max_displacement(g);
  double d_obs = obs.max_displacement_since(t_build_);
  return 2 * d + 4 * v_max * h + d_obs >= alert;
}

void ContactDetection::build(Grains& g, const Obstacles& obs, double alert, bool sort_by_cell,
                             std::vector<Candidate>& out) {
  ++n_builds_;
  t_build_ = obs.time();
  out.clear();
  const Index n = g.size();
  const int dim = g.dim();
  if (n == 0) {
    x_build_.clear();
    return;
  }
  // Grid over the grains' bounding box.
  Vec3 lo = g.x[0], hi = g.x[0];
  for (Index i = 1; i < n; ++i) {
    lo = lo.cwiseMin(g.x[i]);
    hi = hi.cwiseMax(g.x[i]);
  }
  double r_max = g.max_radius();
  cell_ = 2 * r_max + alert;
  std::array<long, 3> nc{1, 1, 1};
  for (;;) {
    long total = 1;
    for (int k = 0; k < dim; ++k) {
      nc[k] = std::max<long>(1, static_cast<long>((hi[k] - lo[k]) / cell_) + 1);
      total *= nc[k];
    }
    if (total <= 2L * n + 64) break;
    cell_ *= 1.5;
  }
  const long n_cells = nc[0] * nc[1] * nc[2];
  auto cell_coord = [&](const Vec3& x, int k) {
    long c = static_cast<long>((x[k] - lo[k]) / cell_);
    return std::clamp<long>(c, 0, nc[k] - 1);
  };
  cell_of_.resize(n);
  for (Index i = 0; i < n; ++i) {
    long cx = cell_coord(g.x[i], 0), cy = cell_coord(g.x[i], 1);
    long cz = dim == 3 ? cell_coord(g.x[i], 2) : 0;
    cell_of_[i] = static_cast<Index>(cx + nc[0] * (cy + nc[1] * cz));
  }
  // Counting sort by cell.
  start_.assign(n_cells + 1, 0);
  for (Index i = 0; i < n; ++i) ++start_[cell_of_[i] + 1];
  for (long c = 0; c < n_cells; ++c) start_[c + 1] += start_[c];
  order_.resize(n);
  {
    std::vector<Index> fill(start_.begin(), start_.end() - 1);
    for (Index i = 0; i < n; ++i) order_[fill[cell_of_[i]]++] = i;
  }
  if (sort_by_cell) {
    g.permute(order_);
    std::vector<Index> c2(n);
    for (Index k = 0; k < n; ++k) c2[k] = cell_of_[order_[k]];
    cell_of_.swap(c2);
    for (Index k = 0; k < n; ++k) order_[k] = k;
  }
  x_build_ = g.x;
  // Half stencil of neighbour cells.
  std::vector<std::array<int, 3>> stencil;
  for (int dz = (dim == 3 ? -1 : 0); dz <= (dim == 3 ? 1 : 0); ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        std::array<int, 3> o{dx, dy, dz};
        if (dz > 0 || (dz == 0 && (dy > 0 || (dy == 0 && dx > 0)))) stencil.push_back(o);
      }
  // Grain pairs, in parallel over contiguous chunks (deterministic concatenation).
  const int n_threads = omp_get_max_threads();
  std::vector<std::vector<Candidate>>& local = local_;
  if (static_cast<int>(local.size()) < n_threads) local.resize(n_threads);
  for (auto& l : local) l.clear();
#pragma omp parallel num_threads(n_threads) if (n > 2048)
  {
    auto& mine = local[omp_get_thread_num()];
#pragma omp for schedule(static)
    for (Index k = 0; k < n; ++k) {
      const Index i = order_[k];
      const Index c = cell_of_[i];
      const long cx = c % nc[0], cy = (c / nc[0]) % nc[1], cz = c / (nc[0] * nc[1]);
      const Vec3 xi = g.x[i];
      const double ri = g.radius[i];
      auto test = [&](Index j) {
        double reach = ri + g.radius[j] + alert;
        if ((g.x[j] - xi).squaredNorm() < reach * reach) {
          if (g.id[i] < g.id[j])
            mine.push_back({i, j, -1, ContactKind::grain});
          else
            mine.push_back({j, i, -1, ContactKind::grain});
        }
      };
      for (Index m = k + 1; m < start_[c + 1]; ++m) test(order_[m]);
      for (const auto& o : stencil) {
        long x = cx + o[0], y = cy + o[1], z = cz + o[2];
        if (x < 0 || y < 0 || z < 0 || x >= nc[0] || y >= nc[1] || z >= nc[2]) continue;
        long cc = x + nc[0] * (y + nc[1] * z);
        for (Index m = start_[cc]; m < start_[cc + 1]; ++m) test(order_[m]);
      }
    }
  }
  for (auto& l : local) out.insert(out.end(), l.begin(), l.end());
  // Planes: every grain against every plane.
  const auto& planes = obs.planes();
  for (Index i = 0; i < n; ++i)
    for (Index p = 0; p < static_cast<Index>(planes.size()); ++p)
      if ((g.x[i] - planes[p].p).dot(planes[p].n) - g.radius[i] < alert)
        out.push_back({i, -1, p, ContactKind::plane});
  // Triangles and segments: the cells overlapped by their inflated bounding box.
  auto scan = [&](const Vec3& blo, const Vec3& bhi, auto&& fn) {
    long r0[3], r1[3];
    for (int k = 0; k < 3; ++k) {
      if (k >= dim) {
        r0[k] = r1[k] = 0;
        continue;
      }
      r0[k] = static_cast<long>(std::floor((blo[k] - lo[k]) / cell_));
      r1[k] = static_cast<long>(std::floor((bhi[k] - lo[k]) / cell_));
      if (r1[k] < 0 || r0[k] >= nc[k]) return;
      r0[k] = std::max<long>(r0[k], 0);
      r1[k] = std::min<long>(r1[k], nc[k] - 1);
    }
    for (long z = r0[2]; z <= r1[2]; ++z)
      for (long y = r0[1]; y <= r1[1]; ++y)
        for (long x = r0[0]; x <= r1[0]; ++x) {
          long cc = x + nc[0] * (y + nc[1] * z);
          for (Index m = start_[cc]; m < start_[cc + 1]; ++m) fn(order_[m]);
        }
  };
  const double pad = r_max + alert;
  const auto& tris = obs.triangles();
  for (Index t = 0; t < static_cast<Index>(tris.size()); ++t) {
    Vec3 a = obs.vertex(tris[t].v[0]), b = obs.vertex(tris[t].v[1]), c = obs.vertex(tris[t].v[2]);
    Vec3 blo = a.cwiseMin(b).cwiseMin(c).array() - pad,
         bhi = a.cwiseMax(b).cwiseMax(c).array() + pad;
    scan(blo, bhi, [&](Index i) {
      ClosestPoint cp = obs.closest_on_triangle(t, g.x[i]);
      if ((g.x[i] - cp.q).norm() - g.radius[i] < alert)
        out.push_back({i, -1, t, ContactKind::triangle});
    });
  }
  const auto& segs = obs.segments();
  for (Index s = 0; s < static_cast<Index>(segs.size()); ++s) {
    Vec3 a = obs.vertex(segs[s].v[0]), b = obs.vertex(segs[s].v[1]);
    Vec3 blo = a.cwiseMin(b).array() - pad, bhi = a.cwiseMax(b).array() + pad;
    scan(blo, bhi, [&](Index i) {
      ClosestPoint cp = obs.closest_on_segment(s, g.x[i]);
      if ((g.x[i] - cp.q).norm() - g.radius[i] < alert)
        out.push_back({i, -1, s, ContactKind::segment});
    });
  }
}

}  // namespace sortflow::nscd
