// Porosity from grains (docs/MODEL.md §3.1): each grain p (volume V_p) is located in its cell
// and its volume spread to the cell's nodes with the P1 shape functions,
//
//     φ_i = 1 − Σ_p V_p N_i(x_p) / V_i,      V_i = ∫ N_i dΩ  (Mesh::nodal_volume),
//
// so that Σ_i V_i (1 − φ_i) = Σ_p V_p exactly before clamping. φ_i is then clamped to
// [floor, 1] (floor default 0.3, valid (0, 1)) and the clamped nodes counted. The same
// weights spread grain quantities (drag coefficients, forces) to nodal densities:
// a_i = Σ_p a_p N_i(x_p) / V_i, whose integral Σ_i a_i V_i = Σ_p a_p.
//
// Location: each grain's cell is remembered by grain id (the grain solver reorders
// grains), the next location walks from it (PointLocator::walk), falling back to the
// binned grid. Grains outside the mesh are skipped and counted.
//
// 2D: V_p is the disk area π r² by default; with `sphere_equivalent` the nodal solid
// fraction ε = 1 − φ is converted to the 3D fraction of a sphere packing with the same
// arrangement, ε₃ = (2/√(π√3)) ε₂^(3/2) (maps the densest disk packing π/(2√3) to the
// densest sphere packing π/(3√2)).
#pragma once

#include <vector>

#include "core/checkpoint.h"
#include "core/mesh.h"
#include "core/point_locator.h"

namespace sortflow::coupling {

class PorosityProjection {
 public:
  PorosityProjection(const Mesh& mesh, const PointLocator& locator, double floor = 0.3,
                     bool sphere_equivalent = false);

  /// Locate every grain (x: centres, ids: stable grain ids used to remember the cell).
  void locate(const std::vector<Vec3>& x, const std::vector<Index>& ids);
  const std::vector<PointLocation>& locations() const { return loc_; }
  Index n_outside() const { return n_outside_; }

  /// φ at the nodes from the grain volumes of the last locate(); returns φ (size n_nodes).
  std::vector<double> porosity(const std::vector<double>& volumes);
  /// Nodes clamped to the floor by the last porosity() call.
  Index n_clamped() const { return n_clamped_; }
  /// Σ_i V_i (1 − φ_i) of the unclamped field of the last porosity() call.
  double unclamped_solid_volume() const { return solid_volume_; }

  /// Nodal density Σ_p a_p N_i(x_p) / V_i of a per-grain quantity (last locate()).
  std::vector<double> spread(const std::vector<double>& per_grain) const;
  std::vector<Vec3> spread(const std::vector<Vec3>& per_grain) const;

  double floor() const { return floor_; }
  /// Checkpoints: the last locations and the remembered cell of each grain id.
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

 private:
  template <class T>
  std::vector<T> spread_impl(const std::vector<T>& a, const T& zero) const;
  const Mesh& mesh_;
  const PointLocator& locator_;
  double floor_;
  bool sphere_equivalent_;
  std::vector<PointLocation> loc_;
  std::vector<Index> cell_of_id_;
  Index n_outside_ = 0, n_clamped_ = 0;
  double solid_volume_ = 0.0;
};

}  // namespace sortflow::coupling
