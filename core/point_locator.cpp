#include "core/point_locator.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace sortflow {

PointLocator::PointLocator(const Mesh& mesh, double tolerance)
    : mesh_(mesh), dim_(mesh.dim()), nv_(mesh.dim() + 1), tol_(tolerance) {
  const std::size_t nc = mesh.n_cells();
  const int d = dim_;
  jinv_.resize(nc * d * d);
  origin_.resize(nc);
  double mean_h = 0.0;
  for (std::size_t c = 0; c < nc; ++c) {
    const Index* cn = mesh.cell(c);
    origin_[c] = mesh.node(cn[0]);
    mean_h += mesh.cell_diameter(c);
    if (d == 2) {
      Eigen::Matrix2d J;
      for (int k = 0; k < 2; ++k) J.col(k) = (mesh.node(cn[k + 1]) - origin_[c]).head<2>();
      Eigen::Matrix2d Ji = J.inverse();
      for (int i = 0; i < 4; ++i) jinv_[c * 4 + i] = Ji(i / 2, i % 2);
    } else {
      Mat3 J;
      for (int k = 0; k < 3; ++k) J.col(k) = mesh.node(cn[k + 1]) - origin_[c];
      Mat3 Ji = J.inverse();
      for (int i = 0; i < 9; ++i) jinv_[c * 9 + i] = Ji(i / 3, i % 3);
    }
  }
  mean_h /= std::max<std::size_t>(nc, 1);
  // Face neighbours.
  neighbours_.assign(nc * nv_, -1);
  auto key = [&](const Index* cn, int skip) {
    Index f[3];
    int k = 0;
    for (int j = 0; j < nv_; ++j)
      if (j != skip) f[k++] = cn[j];
    auto order = [&](int a, int b) {
      if (f[a] > f[b]) std::swap(f[a], f[b]);
    };
    order(0, 1);
    if (d == 3) {
      order(1, 2);
      order(0, 1);
    }
    std::uint64_t h = static_cast<std::uint64_t>(f[0]);
    h = h * 2654435761ull ^ (static_cast<std::uint64_t>(f[1]) << 21);
    if (d == 3) h ^= static_cast<std::uint64_t>(f[2]) << 42;
    return std::make_pair(h, std::array<Index, 3>{f[0], f[1], d == 3 ? f[2] : -1});
  };
  // Exact matching: hash to candidates then compare the sorted node triple.
  std::unordered_map<std::uint64_t, std::vector<std::pair<std::array<Index, 3>, std::pair<Index, int>>>> faces;
  for (std::size_t c = 0; c < nc; ++c)
    for (int f = 0; f < nv_; ++f) {
      auto [h, nodes] = key(mesh.cell(c), f);
      auto& bucket = faces[h];
      bool matched = false;
      for (auto it = bucket.begin(); it != bucket.end(); ++it)
        if (it->first == nodes) {
          neighbours_[c * nv_ + f] = it->second.first;
          neighbours_[static_cast<std::size_t>(it->second.first) * nv_ + it->second.second] =
              static_cast<Index>(c);
          bucket.erase(it);
          matched = true;
          break;
        }
      if (!matched) bucket.push_back({nodes, {static_cast<Index>(c), f}});
    }
  // Bins.
  lo_ = mesh.lower();
  Vec3 ext = mesh.upper() - mesh.lower();
  // Bins of about two cells across: each bin remembers one cell near its centre, from
  // which a query walks (1-2 steps typically); the bin's overlap list is the fallback.
  double box = 1.0;
  for (int k = 0; k < d; ++k) box *= std::max(ext[k], 1e-300);
  double h = std::max(2.0 * std::pow(box / std::max<std::size_t>(nc, 1), 1.0 / d), 1e-300);
  (void)mean_h;
  inv_h_ = 1.0 / h;
  for (int k = 0; k < 3; ++k) n_[k] = k < d ? std::max(1, static_cast<int>(std::ceil(ext[k] * inv_h_))) : 1;
  const std::size_t nb = static_cast<std::size_t>(n_[0]) * n_[1] * n_[2];
  std::vector<Index> count(nb + 1, 0);
  auto bin_range = [&](std::size_t c, std::array<int, 3>& b0, std::array<int, 3>& b1) {
    const Index* cn = mesh.cell(c);
    Vec3 a = mesh.node(cn[0]), b = a;
    for (int j = 1; j < nv_; ++j) {
      a = a.cwiseMin(mesh.node(cn[j]));
      b = b.cwiseMax(mesh.node(cn[j]));
    }
    for (int k = 0; k < 3; ++k) {
      if (k >= d) {
        b0[k] = b1[k] = 0;
        continue;
      }
      b0[k] = std::clamp(static_cast<int>(std::floor((a[k] - lo_[k]) * inv_h_)), 0, n_[k] - 1);
      b1[k] = std::clamp(static_cast<int>(std::floor((b[k] - lo_[k]) * inv_h_)), 0, n_[k] - 1);
    }
  };
  std::array<int, 3> b0, b1;
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      for (std::size_t i = 0; i < nb; ++i) count[i + 1] += count[i];
      bin_offsets_ = count;
      bin_cells_.resize(count[nb]);
    }
    std::vector<Index> fill(pass == 1 ? bin_offsets_ : std::vector<Index>{});
    for (std::size_t c = 0; c < nc; ++c) {
      bin_range(c, b0, b1);
      for (int k = b0[2]; k <= b1[2]; ++k)
        for (int j = b0[1]; j <= b1[1]; ++j)
          for (int i = b0[0]; i <= b1[0]; ++i) {
            std::size_t b = i + static_cast<std::size_t>(n_[0]) * (j + static_cast<std::size_t>(n_[1]) * k);
            if (pass == 0)
              ++count[b + 1];
            else
              bin_cells_[fill[b]++] = static_cast<Index>(c);
          }
    }
  }
  build_representatives();
}

void PointLocator::build_representatives() {
  const std::size_t nb = n_bins();
  bin_rep_.assign(nb, -1);
  for (std::size_t b = 0; b < nb; ++b) {
    if (bin_offsets_[b] == bin_offsets_[b + 1]) continue;
    int i = static_cast<int>(b % n_[0]), j = static_cast<int>((b / n_[0]) % n_[1]),
        k = static_cast<int>(b / (static_cast<std::size_t>(n_[0]) * n_[1]));
    Vec3 centre = lo_ + Vec3(i + 0.5, j + 0.5, k + 0.5) / inv_h_;
    if (dim_ == 2) centre.z() = 0;
    double best = -1e300;
    for (Index q = bin_offsets_[b]; q < bin_offsets_[b + 1]; ++q) {
      auto l = barycentric(bin_cells_[q], centre);
      double m = *std::min_element(l.begin(), l.begin() + nv_);
      if (m > best) {
        best = m;
        bin_rep_[b] = bin_cells_[q];
      }
    }
  }
}

std::array<double, 4> PointLocator::barycentric(Index c, const Vec3& x) const {
  std::array<double, 4> l{};
  const Vec3 r = x - origin_[c];
  if (dim_ == 2) {
    const double* J = &jinv_[static_cast<std::size_t>(c) * 4];
    l[1] = J[0] * r[0] + J[1] * r[1];
    l[2] = J[2] * r[0] + J[3] * r[1];
    l[0] = 1.0 - l[1] - l[2];
  } else {
    const double* J = &jinv_[static_cast<std::size_t>(c) * 9];
    l[1] = J[0] * r[0] + J[1] * r[1] + J[2] * r[2];
    l[2] = J[3] * r[0] + J[4] * r[1] + J[5] * r[2];
    l[3] = J[6] * r[0] + J[7] * r[1] + J[8] * r[2];
    l[0] = 1.0 - l[1] - l[2] - l[3];
  }
  return l;
}

bool PointLocator::inside(const std::array<double, 4>& l) const {
  for (int i = 0; i < nv_; ++i)
    if (l[i] < -tol_) return false;
  return true;
}

PointLocation PointLocator::locate(const Vec3& x) const {
  PointLocation out;
  int b[3] = {0, 0, 0};
  for (int k = 0; k < dim_; ++k) {
    double s = (x[k] - lo_[k]) * inv_h_;
    if (s < -1e-9 * n_[k] || s > n_[k] * (1 + 1e-9)) return out;
    b[k] = std::clamp(static_cast<int>(s), 0, n_[k] - 1);
  }
  std::size_t bin = b[0] + static_cast<std::size_t>(n_[0]) * (b[1] + static_cast<std::size_t>(n_[1]) * b[2]);
  if (bin_rep_[bin] >= 0 && walk_from(bin_rep_[bin], x, out)) return out;
  for (Index k = bin_offsets_[bin]; k < bin_offsets_[bin + 1]; ++k) {
    Index c = bin_cells_[k];
    auto l = barycentric(c, x);
    if (inside(l)) {
      out.cell = c;
      out.bary = l;
      return out;
    }
  }
  return out;
}

bool PointLocator::walk_from(Index c, const Vec3& x, PointLocation& out) const {
  for (int step = 0; c >= 0 && step < 64; ++step) {
    auto l = barycentric(c, x);
    int worst = 0;
    for (int i = 1; i < nv_; ++i)
      if (l[i] < l[worst]) worst = i;
    if (l[worst] >= -tol_) {
      out.cell = c;
      out.bary = l;
      return true;
    }
    c = neighbour(c, worst);
  }
  return false;  // left the mesh (x outside, or a non-convex domain) or too many steps
}

PointLocation PointLocator::walk(Index start, const Vec3& x) const {
  PointLocation out;
  if (start >= 0 && walk_from(start, x, out)) return out;
  return locate(x);
}

double PointLocator::mean_candidates() const {
  return static_cast<double>(bin_cells_.size()) / std::max<std::size_t>(n_bins(), 1);
}

}  // namespace sortflow
