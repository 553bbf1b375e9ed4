// Contact detection on a uniform cell grid (docs/MODEL.md §2.3).
//
// Cells are cubes (squares in 2D) of side >= 2 r_max + alert over the grains' bounding box
// (enlarged if the grid would exceed ~2 cells per grain). Grains are sorted by cell
// (counting sort, cells in x-fastest order) and, if `sort_by_cell`, permuted in memory so
// that neighbours in space are neighbours in the arrays. Candidates are the pairs whose gap
// |x_i - x_j| - r_i - r_j < alert (half stencil: each pair once), and the grain-obstacle
// pairs whose gap to a plane, triangle, segment or finite primitive is < alert.
//
// Verlet rule: the candidate list stays valid while no pair not in it can close during the
// next sub-step, i.e. while 2 D + 4 v_max h + D_obs + V_fin h < alert, with D the largest
// grain displacement since the build, D_obs the obstacles' largest displacement since the
// build and V_fin the finite primitives' largest speed (their motion during the coming
// sub-step: a lifted gate or a moving plate is not missed); otherwise `needs_rebuild` is true.
//
// Parameters: alert (m, > 0; default 0.25 r_min in GrainSystem), sort_by_cell (default true).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "contact_nscd/grains.h"
#include "contact_nscd/obstacles.h"

namespace sortflow::nscd {

struct Candidate {
  Index a, b;  ///< grains (b = -1 for an obstacle)
  Index prim;  ///< primitive index (planes/triangles/segments) for obstacles
  ContactKind kind;
};

class ContactDetection {
 public:
  /// Build the candidate list (may permute `grains`: see sort_by_cell).
  void build(Grains& grains, const Obstacles& obs, double alert, bool sort_by_cell,
             std::vector<Candidate>& out);
  bool needs_rebuild(const Grains& grains, const Obstacles& obs, double alert, double h,
                     double v_max) const;
  /// Largest grain displacement since the last build (m).
  double max_displacement(const Grains& grains) const;
  long n_builds() const { return n_builds_; }
  /// Up to this many grains the grain pairs and the fixed finite primitives' candidates are
  /// found by sorting, above it through the grid's cells (the same candidates in the same
  /// order either way; default 2048, where the grid's search goes parallel; tests set it).
  void set_sweep_limit(Index n) { sweep_limit_ = n; }
  double cell_size() const { return cell_; }
  /// Checkpoints: the Verlet reference (positions and time of the last build) and the grid.
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

 private:
  /// The grid over the grains' bounding box (lo_, cell_, nc_ cells per axis): cells of side
  /// 2 r_max + alert, enlarged by 1.5 while there would be more than ~2 cells per grain.
  void make_grid(const Grains& grains, double alert);
  /// The cell coordinate of x along axis k (clamped to the grid).
  long cell_coord(const Vec3& x, int k) const;
  /// Each grain's cell (x fastest) and the grains counting-sorted by cell (start_: CSR offsets
  /// into order_); with `permute`, the grains permuted into that order.
  void sort_into_cells(Grains& grains, bool permute);
  /// The grain pairs closer than alert (half stencil: each pair once), in parallel over
  /// contiguous chunks of grains (deterministic concatenation).
  void find_grain_pairs(const Grains& grains, double alert, std::vector<Candidate>& out);
  /// cell_xyz_ from cell_of_ (the sorted paths test cell coordinates, not indices).
  void decode_cells();
  /// find_grain_pairs for up to sweep_limit grains: the same list by a sort along the
  /// longest axis (the grid of a sparse stream over a large machine has few, large cells).
  void sweep_grain_pairs(const Grains& grains, double alert, std::vector<Candidate>& out);
  /// find_mesh_contacts' candidates of fixed finite primitive k (bounds blo, bhi).
  void fixed_finite_contacts(const Grains& grains, const Obstacles& obs, Index k, const Vec3& blo,
                             const Vec3& bhi, double pad, double alert,
                             std::vector<Candidate>& out) const;
  /// Every grain against every plane.
  void find_plane_contacts(const Grains& grains, const Obstacles& obs, double alert,
                           std::vector<Candidate>& out) const;
  /// Triangles, segments and finite primitives: the grains of the cells their inflated
  /// bounding box overlaps.
  void find_mesh_contacts(const Grains& grains, const Obstacles& obs, double alert,
                          std::vector<Candidate>& out) const;
  /// fn(i) for every grain i of the cells the box [blo, bhi] overlaps.
  template <class Fn>
  void for_grains_in_box(const Vec3& blo, const Vec3& bhi, int dim, Fn&& fn) const;

  std::vector<Vec3> x_build_;
  double t_build_ = 0.0;
  double cell_ = 0.0;
  Vec3 lo_ = Vec3::Zero();
  std::array<long, 3> nc_{1, 1, 1};
  long n_builds_ = 0;
  std::vector<Index> cell_of_, start_, order_;
  std::vector<std::vector<Candidate>> local_;  ///< per-thread candidate lists (kept)
  Index sweep_limit_ = 2048;
  std::vector<std::pair<double, Index>> sweep_;  ///< (coordinate, position in order_)
  std::vector<std::pair<Index, Index>> found_;   ///< pairs of positions in order_
  std::vector<std::array<int, 3>> cell_xyz_;     ///< each grain's cell coordinates (sorted paths)
};

}  // namespace sortflow::nscd
