// Point location in a simplex mesh: which cell contains x, and x's barycentric coordinates.
//
// Two queries:
//  * locate(x): a uniform grid of bins over the mesh bounding box (bin edge ≈ two cells);
//    each bin remembers the cell nearest its centre, and a query walks from it (below);
//    if the walk leaves the mesh (non-convex domains), the cells whose bounding box
//    overlaps the bin are tested one by one with the precomputed inverse Jacobians.
//  * walk(start, x): from a cell guess (a grain's cell at the previous step), step across
//    the face with the most negative barycentric coordinate; falls back to locate() after
//    a bounded number of steps. O(1) for points that moved little.
// Barycentric λ_i = N_i(x), the P1 shape functions, so the same numbers serve the
// porosity projection and the interpolation of fluid fields. A point on a face or within
// `tolerance` (relative, default 1e-10) outside the mesh is attributed to a neighbouring cell.
#pragma once

#include <array>
#include <vector>

#include "core/mesh.h"
#include "core/types.h"

namespace sortflow {

struct PointLocation {
  Index cell = -1;               ///< -1: outside the mesh
  std::array<double, 4> bary{};  ///< λ_0..λ_d (P1 shape-function values at x)
  bool found() const { return cell >= 0; }
};

class PointLocator {
 public:
  explicit PointLocator(const Mesh& mesh, double tolerance = 1e-10);

  PointLocation locate(const Vec3& x) const;
  PointLocation walk(Index start, const Vec3& x) const;
  /// Barycentric coordinates of x in cell c (may be negative outside).
  std::array<double, 4> barycentric(Index c, const Vec3& x) const;
  /// Cell across local face f (opposite local node f) of cell c, or -1 on the boundary.
  Index neighbour(Index c, int f) const {
    return neighbours_[static_cast<std::size_t>(c) * nv_ + f];
  }

  std::size_t n_bins() const { return bin_offsets_.size() - 1; }
  double mean_candidates() const;

 private:
  bool inside(const std::array<double, 4>& l) const;
  bool walk_from(Index start, const Vec3& x, PointLocation& out) const;
  void build_inverse_jacobians();
  void build_neighbours();
  void build_bins();
  void build_representatives();
  template <class F>
  void for_each_overlap(F&& f) const;
  void overlapped_bins(Index c, std::array<int, 3>& b0, std::array<int, 3>& b1) const;
  const Mesh& mesh_;
  int dim_, nv_;
  double tol_;
  std::vector<double> jinv_;  ///< per cell: d×d inverse Jacobian, row-major
  std::vector<Vec3> origin_;  ///< per cell: node 0
  std::vector<Index> neighbours_;
  Vec3 lo_;
  std::array<int, 3> n_{1, 1, 1};
  double inv_h_ = 1.0;
  std::vector<Index> bin_offsets_, bin_cells_, bin_rep_;
};

}  // namespace sortflow
