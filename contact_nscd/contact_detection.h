// Contact detection on a uniform cell grid (MODEL.md §2.3).
//
// Cells are cubes (squares in 2D) of side >= 2 r_max + alert over the grains' bounding box
// (enlarged if the grid would exceed ~2 cells per grain). Grains are sorted by cell
// (counting sort, cells in x-fastest order) and, if `sort_by_cell`, permuted in memory so
// that neighbours in space are neighbours in the arrays. Candidates are the pairs whose gap
// |x_i - x_j| - r_i - r_j < alert (half stencil: each pair once), and the grain-obstacle
// pairs whose gap to a plane, triangle or segment is < alert.
//
// Verlet rule: the candidate list stays valid while no pair not in it can close during the
// next sub-step, i.e. while 2 D + 4 v_max h + D_obs < alert, with D the largest grain
// displacement since the build and D_obs the obstacles' largest displacement; otherwise
// `needs_rebuild` is true.
//
// Parameters: alert (m, > 0; default 0.25 r_min in GrainSystem), sort_by_cell (default true).
#pragma once

#include <cstdint>
#include <vector>

#include "contact_nscd/grains.h"
#include "contact_nscd/obstacles.h"

namespace sortflow::nscd {

enum class ContactKind : std::uint8_t { grain = 0, plane = 1, triangle = 2, segment = 3 };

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
  double cell_size() const { return cell_; }

 private:
  std::vector<Vec3> x_build_;
  double t_build_ = 0.0;
  double cell_ = 0.0;
  long n_builds_ = 0;
  std::vector<Index> cell_of_, start_, order_;
  std::vector<std::vector<Candidate>> local_;  ///< per-thread candidate lists (kept)
};

}  // namespace sortflow::nscd
