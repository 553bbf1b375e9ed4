#include "contact_nscd/contact_detection.h"

#include "contact_nscd/parallel_loop.h"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>

namespace sortflow::nscd {

double ContactDetection::max_displacement(const Grains& g) const {
  if (x_build_.size() != static_cast<std::size_t>(g.size())) return 1e300;
  const double m2 = parallel_max(g.size(), 2048, 0.0,
                                 [&](Index i) { return (g.x[i] - x_build_[i]).squaredNorm(); });
  return std::sqrt(m2);
}

bool ContactDetection::needs_rebuild(const Grains& g, const Obstacles& obs, double alert, double h,
                                     double v_max) const {
  if (n_builds_ == 0) return true;
  double d = max_displacement(g);
  double d_obs = obs.max_displacement_since(t_build_);
  return 2 * d + 4 * v_max * h + d_obs + obs.max_finite_speed(obs.time(), h) * h >= alert;
}

void ContactDetection::build(Grains& g, const Obstacles& obs, double alert, bool sort_by_cell,
                             std::vector<Candidate>& out) {
  ++n_builds_;
  t_build_ = obs.time();
  out.clear();
  if (g.size() == 0) {
    x_build_.clear();
    return;
  }
  make_grid(g, alert);
  sort_into_cells(g, sort_by_cell);
  if (g.size() <= sweep_limit_) decode_cells();
  x_build_ = g.x;
  find_grain_pairs(g, alert, out);
  find_plane_contacts(g, obs, alert, out);
  find_mesh_contacts(g, obs, alert, out);
}

void ContactDetection::make_grid(const Grains& g, double alert) {
  const auto [lo, hi] = g.bounding_box();
  lo_ = lo;
  cell_ = 2 * g.max_radius() + alert;
  nc_ = {1, 1, 1};
  for (;;) {
    long total = 1;
    for (int k = 0; k < g.dim(); ++k) {
      nc_[k] = std::max<long>(1, static_cast<long>((hi[k] - lo[k]) / cell_) + 1);
      total *= nc_[k];
    }
    if (total <= 2L * g.size() + 64) break;
    cell_ *= 1.5;
  }
}

long ContactDetection::cell_coord(const Vec3& x, int k) const {
  const long c = static_cast<long>((x[k] - lo_[k]) / cell_);
  return std::clamp<long>(c, 0, nc_[k] - 1);
}

void ContactDetection::sort_into_cells(Grains& g, bool permute) {
  const Index n = g.size();
  cell_of_.resize(n);
  for (Index i = 0; i < n; ++i) {
    long cx = cell_coord(g.x[i], 0), cy = cell_coord(g.x[i], 1);
    long cz = g.dim() == 3 ? cell_coord(g.x[i], 2) : 0;
    cell_of_[i] = static_cast<Index>(cx + nc_[0] * (cy + nc_[1] * cz));
  }
  // Counting sort by cell.
  const long n_cells = nc_[0] * nc_[1] * nc_[2];
  start_.assign(n_cells + 1, 0);
  for (Index i = 0; i < n; ++i) ++start_[cell_of_[i] + 1];
  for (long c = 0; c < n_cells; ++c) start_[c + 1] += start_[c];
  order_.resize(n);
  {
    std::vector<Index> fill(start_.begin(), start_.end() - 1);
    for (Index i = 0; i < n; ++i) order_[fill[cell_of_[i]]++] = i;
  }
  if (permute) {
    g.permute(order_);
    std::vector<Index> c2(n);
    for (Index k = 0; k < n; ++k) c2[k] = cell_of_[order_[k]];
    cell_of_.swap(c2);
    for (Index k = 0; k < n; ++k) order_[k] = k;
  }
}

namespace {

/// Half stencil of neighbour cells: the offsets after (0, 0, 0) in x-fastest order, so that
/// each pair of neighbour cells is visited once.
std::vector<std::array<int, 3>> half_stencil(int dim) {
  std::vector<std::array<int, 3>> stencil;
  for (int dz = (dim == 3 ? -1 : 0); dz <= (dim == 3 ? 1 : 0); ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        std::array<int, 3> o{dx, dy, dz};
        if (dz > 0 || (dz == 0 && (dy > 0 || (dy == 0 && dx > 0)))) stencil.push_back(o);
      }
  return stencil;
}

}  // namespace

void ContactDetection::find_grain_pairs(const Grains& g, double alert,
                                        std::vector<Candidate>& out) {
  const Index n = g.size();
  if (n <= sweep_limit_) {
    sweep_grain_pairs(g, alert, out);
    return;
  }
  const std::vector<std::array<int, 3>> stencil = half_stencil(g.dim());
  const std::array<long, 3> nc = nc_;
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
}

void ContactDetection::decode_cells() {
  const Index n = static_cast<Index>(cell_of_.size());
  const long nx = nc_[0], nxy = nc_[0] * nc_[1];
  cell_xyz_.resize(n);
  for (Index i = 0; i < n; ++i) {
    const long c = cell_of_[i];
    cell_xyz_[i] = {static_cast<int>(c % nx), static_cast<int>((c / nx) % nc_[1]),
                    static_cast<int>(c / nxy)};
  }
}

void ContactDetection::sweep_grain_pairs(const Grains& g, double alert,
                                         std::vector<Candidate>& out) {
  // The grid's list, found without visiting its cells. For grain k of the cell order (order_),
  // the grid visits the later grains of k's cell, then the half stencil's cells, whose indices
  // all exceed k's cell's (their offsets are lexicographically positive in (z, y, x)): its list
  // is every later grain m > k of a neighbour cell within reach, in increasing m. Here the
  // grains are sorted along the grid's longest axis and each is tested against those that
  // follow it closer than 2 r_max + alert along that axis (a pair within reach is closer than
  // that along every axis, in floating point too: the axis difference is the one in the
  // distance); the pairs found, kept only between neighbour cells as the grid keeps them, are
  // sorted by (k, m). The same candidates in the same order, with the same arithmetic.
  const Index n = g.size();
  int axis = 0;
  for (int k = 1; k < g.dim(); ++k)
    if (nc_[k] > nc_[axis]) axis = k;
  sweep_.resize(n);
  for (Index k = 0; k < n; ++k) sweep_[k] = {g.x[order_[k]][axis], k};
  std::sort(sweep_.begin(), sweep_.end());
  const double reach_max = 2 * g.max_radius() + alert;
  auto neighbours = [&](Index i, Index j) {
    const auto &a = cell_xyz_[i], &b = cell_xyz_[j];
    return std::abs(a[0] - b[0]) <= 1 && std::abs(a[1] - b[1]) <= 1 && std::abs(a[2] - b[2]) <= 1;
  };
  found_.clear();
  for (Index t = 0; t < n; ++t) {
    const double c = sweep_[t].first;
    const Index kt = sweep_[t].second;
    for (Index u = t + 1; u < n && sweep_[u].first - c < reach_max; ++u) {
      const Index ku = sweep_[u].second;
      const Index k = std::min(kt, ku), m = std::max(kt, ku);
      const Index i = order_[k], j = order_[m];
      if (!neighbours(i, j)) continue;
      const double reach = g.radius[i] + g.radius[j] + alert;
      if ((g.x[j] - g.x[i]).squaredNorm() < reach * reach) found_.push_back({k, m});
    }
  }
  std::sort(found_.begin(), found_.end());
  for (const auto& [k, m] : found_) {
    const Index i = order_[k], j = order_[m];
    if (g.id[i] < g.id[j])
      out.push_back({i, j, -1, ContactKind::grain});
    else
      out.push_back({j, i, -1, ContactKind::grain});
  }
}

void ContactDetection::find_plane_contacts(const Grains& g, const Obstacles& obs, double alert,
                                           std::vector<Candidate>& out) const {
  const auto& planes = obs.planes();
  for (Index i = 0; i < g.size(); ++i)
    for (Index p = 0; p < static_cast<Index>(planes.size()); ++p)
      if ((g.x[i] - planes[p].p).dot(planes[p].n) - g.radius[i] < alert)
        out.push_back({i, -1, p, ContactKind::plane});
}

template <class Fn>
void ContactDetection::for_grains_in_box(const Vec3& blo, const Vec3& bhi, int dim, Fn&& fn) const {
  long r0[3], r1[3];
  for (int k = 0; k < 3; ++k) {
    if (k >= dim) {
      r0[k] = r1[k] = 0;
      continue;
    }
    r0[k] = static_cast<long>(std::floor((blo[k] - lo_[k]) / cell_));
    r1[k] = static_cast<long>(std::floor((bhi[k] - lo_[k]) / cell_));
    if (r1[k] < 0 || r0[k] >= nc_[k]) return;
    r0[k] = std::max<long>(r0[k], 0);
    r1[k] = std::min<long>(r1[k], nc_[k] - 1);
  }
  for (long z = r0[2]; z <= r1[2]; ++z)
    for (long y = r0[1]; y <= r1[1]; ++y)
      for (long x = r0[0]; x <= r1[0]; ++x) {
        long cc = x + nc_[0] * (y + nc_[1] * z);
        for (Index m = start_[cc]; m < start_[cc + 1]; ++m) fn(order_[m]);
      }
}

void ContactDetection::find_mesh_contacts(const Grains& g, const Obstacles& obs, double alert,
                                          std::vector<Candidate>& out) const {
  const double pad = g.max_radius() + alert;
  const int dim = g.dim();
  const auto& tris = obs.triangles();
  for (Index t = 0; t < static_cast<Index>(tris.size()); ++t) {
    Vec3 a = obs.vertex(tris[t].v[0]), b = obs.vertex(tris[t].v[1]), c = obs.vertex(tris[t].v[2]);
    Vec3 blo = a.cwiseMin(b).cwiseMin(c).array() - pad,
         bhi = a.cwiseMax(b).cwiseMax(c).array() + pad;
    for_grains_in_box(blo, bhi, dim, [&](Index i) {
      ClosestPoint cp = obs.closest_on_triangle(t, g.x[i]);
      if ((g.x[i] - cp.q).norm() - g.radius[i] < alert)
        out.push_back({i, -1, t, ContactKind::triangle});
    });
  }
  const auto& segs = obs.segments();
  for (Index s = 0; s < static_cast<Index>(segs.size()); ++s) {
    Vec3 a = obs.vertex(segs[s].v[0]), b = obs.vertex(segs[s].v[1]);
    Vec3 blo = a.cwiseMin(b).array() - pad, bhi = a.cwiseMax(b).array() + pad;
    for_grains_in_box(blo, bhi, dim, [&](Index i) {
      ClosestPoint cp = obs.closest_on_segment(s, g.x[i]);
      if ((g.x[i] - cp.q).norm() - g.radius[i] < alert)
        out.push_back({i, -1, s, ContactKind::segment});
    });
  }
  for (Index k = 0; k < static_cast<Index>(obs.finites().size()); ++k) {
    const auto [blo, bhi] = obs.finite_bounds(k);
    if (obs.finite_moves(k) || g.size() > sweep_limit_) {
      for_grains_in_box(blo.array() - pad, bhi.array() + pad, dim, [&](Index i) {
        if (obs.closest_on_finite(k, g.x[i]).dist - g.radius[i] < alert)
          out.push_back({i, -1, k, ContactKind::finite});
      });
      continue;
    }
    fixed_finite_contacts(g, obs, k, blo, bhi, pad, alert, out);
  }
}

void ContactDetection::fixed_finite_contacts(const Grains& g, const Obstacles& obs, Index k,
                                             const Vec3& blo, const Vec3& bhi, double pad,
                                             double alert, std::vector<Candidate>& out) const {
  // for_grains_in_box's grains (those of the cells the padded box overlaps, in cell order,
  // i.e. in order_), without the exact test for those outside the padded box: a fixed plate or
  // cylinder lies inside its bounds, so such a grain's distance exceeds pad = r_max + alert and
  // its gap alert (eps: far above the rounding of the distance, far below any gap). Not for a
  // one-sided wall: a grain behind it has a negative distance however far (an inactive row).
  const int dim = g.dim();
  const bool box_test = obs.finites()[k].kind != FiniteKind::wall;
  const double eps = 1e-6 * pad;
  const Vec3 lo = blo.array() - pad, hi = bhi.array() + pad;
  long r0[3] = {0, 0, 0}, r1[3] = {0, 0, 0};
  for (int d = 0; d < dim; ++d) {
    r0[d] = static_cast<long>(std::floor((lo[d] - lo_[d]) / cell_));
    r1[d] = static_cast<long>(std::floor((hi[d] - lo_[d]) / cell_));
    if (r1[d] < 0 || r0[d] >= nc_[d]) return;
  }
  for (Index m = 0; m < g.size(); ++m) {
    const Index i = order_[m];
    const Vec3& x = g.x[i];
    bool outside = false;
    for (int d = 0; d < dim && box_test; ++d) outside |= x[d] < lo[d] - eps || x[d] > hi[d] + eps;
    if (outside) continue;
    const auto& cc = cell_xyz_[i];
    bool in_cells = true;
    for (int d = 0; d < dim; ++d) in_cells &= cc[d] >= r0[d] && cc[d] <= r1[d];
    if (in_cells && obs.closest_on_finite(k, x).dist - g.radius[i] < alert)
      out.push_back({i, -1, k, ContactKind::finite});
  }
}

}  // namespace sortflow::nscd
