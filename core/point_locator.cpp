#include "core/point_locator.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

namespace sortflow {

namespace {

/// The face of the cell of nodes cn opposite local node `skip` (d = 2, 3): a hash and its
/// sorted nodes (the third -1 in 2D).
std::pair<std::uint64_t, std::array<Index, 3>> face_key(const Index* cn, int d, int skip) {
  Index f[3] = {-1, -1, -1};
  int k = 0;
  for (int j = 0; j <= d; ++j)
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
}

}  // namespace

PointLocator::PointLocator(const Mesh& mesh, double tolerance)
    : mesh_(mesh), dim_(mesh.dim()), nv_(mesh.dim() + 1), tol_(tolerance) {
  build_inverse_jacobians();
  build_neighbours();
  build_bins();
  build_representatives();
}

/// Per cell: x_0 and J⁻¹ (row-major), J = [x_1 − x_0 .. x_d − x_0], so that
/// (λ_1..λ_d) = J⁻¹ (x − x_0).
void PointLocator::build_inverse_jacobians() {
  const std::size_t nc = mesh_.n_cells();
  jinv_.resize(nc * dim_ * dim_);
  origin_.resize(nc);
  for (std::size_t c = 0; c < nc; ++c) {
    const Index* cn = mesh_.cell(c);
    origin_[c] = mesh_.node(cn[0]);
    if (dim_ == 2) {
      Eigen::Matrix2d J;
      for (int k = 0; k < 2; ++k) J.col(k) = (mesh_.node(cn[k + 1]) - origin_[c]).head<2>();
      Eigen::Matrix2d Ji = J.inverse();
      for (int i = 0; i < 4; ++i) jinv_[c * 4 + i] = Ji(i / 2, i % 2);
    } else {
      Mat3 J;
      for (int k = 0; k < 3; ++k) J.col(k) = mesh_.node(cn[k + 1]) - origin_[c];
      Mat3 Ji = J.inverse();
      for (int i = 0; i < 9; ++i) jinv_[c * 9 + i] = Ji(i / 3, i % 3);
    }
  }
}

/// The cell across each face: faces matched exactly, hashed to candidates, then the sorted
/// node triples compared.
void PointLocator::build_neighbours() {
  const std::size_t nc = mesh_.n_cells();
  neighbours_.assign(nc * nv_, -1);
  std::unordered_map<std::uint64_t,
                     std::vector<std::pair<std::array<Index, 3>, std::pair<Index, int>>>>
      faces;
  for (std::size_t c = 0; c < nc; ++c)
    for (int f = 0; f < nv_; ++f) {
      auto [h, nodes] = face_key(mesh_.cell(c), dim_, f);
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
}

/// Bins of about two cells across (edge h = 2 (|box| / n_cells)^(1/d)): each bin remembers
/// one cell near its centre, from which a query walks (1-2 steps typically); its list of the
/// cells whose bounding box overlaps it (CSR) is the fallback.
void PointLocator::build_bins() {
  const std::size_t nc = mesh_.n_cells();
  const int d = dim_;
  lo_ = mesh_.lower();
  Vec3 ext = mesh_.upper() - mesh_.lower();
  double box = 1.0;
  for (int k = 0; k < d; ++k) box *= std::max(ext[k], 1e-300);
  double h = std::max(2.0 * std::pow(box / std::max<std::size_t>(nc, 1), 1.0 / d), 1e-300);
  inv_h_ = 1.0 / h;
  for (int k = 0; k < 3; ++k)
    n_[k] = k < d ? std::max(1, static_cast<int>(std::ceil(ext[k] * inv_h_))) : 1;
  const std::size_t nb = static_cast<std::size_t>(n_[0]) * n_[1] * n_[2];
  std::vector<Index> count(nb + 1, 0);
  for_each_overlap([&](std::size_t b, Index) { ++count[b + 1]; });
  for (std::size_t i = 0; i < nb; ++i) count[i + 1] += count[i];
  bin_offsets_ = count;
  bin_cells_.resize(count[nb]);
  std::vector<Index> fill(bin_offsets_);
  for_each_overlap([&](std::size_t b, Index c) { bin_cells_[fill[b]++] = c; });
}

/// f(bin, cell) for every cell and every bin its bounding box overlaps, cell by cell.
template <class F>
void PointLocator::for_each_overlap(F&& f) const {
  std::array<int, 3> b0, b1;
  for (std::size_t c = 0; c < mesh_.n_cells(); ++c) {
    overlapped_bins(static_cast<Index>(c), b0, b1);
    for (int k = b0[2]; k <= b1[2]; ++k)
      for (int j = b0[1]; j <= b1[1]; ++j)
        for (int i = b0[0]; i <= b1[0]; ++i)
          f(i + static_cast<std::size_t>(n_[0]) * (j + static_cast<std::size_t>(n_[1]) * k),
            static_cast<Index>(c));
  }
}

/// The range of bins [b0, b1] (per axis, inclusive) the bounding box of cell c overlaps.
void PointLocator::overlapped_bins(Index c, std::array<int, 3>& b0, std::array<int, 3>& b1) const {
  const Index* cn = mesh_.cell(c);
  Vec3 a = mesh_.node(cn[0]), b = a;
  for (int j = 1; j < nv_; ++j) {
    a = a.cwiseMin(mesh_.node(cn[j]));
    b = b.cwiseMax(mesh_.node(cn[j]));
  }
  for (int k = 0; k < 3; ++k) {
    if (k >= dim_) {
      b0[k] = b1[k] = 0;
      continue;
    }
    b0[k] = std::clamp(static_cast<int>(std::floor((a[k] - lo_[k]) * inv_h_)), 0, n_[k] - 1);
    b1[k] = std::clamp(static_cast<int>(std::floor((b[k] - lo_[k]) * inv_h_)), 0, n_[k] - 1);
  }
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
  std::size_t bin =
      b[0] + static_cast<std::size_t>(n_[0]) * (b[1] + static_cast<std::size_t>(n_[1]) * b[2]);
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
