// Unstructured simplex meshes: 2D triangles or 3D tetrahedra, with named physical groups.
//
// Nodes are stored with 3 coordinates (z = 0 in 2D). Cells are simplices of d+1 nodes,
// positively oriented (det J > 0). Boundary facets (segments in 2D, triangles in 3D) are
// grouped by gmsh physical-group name and each knows the cell it bounds and its outward
// normal. After loading, nodes are renumbered by reverse Cuthill–McKee and cells are
// sorted by their lowest node, so that neighbouring data sit close in memory.
#pragma once

#include <array>
#include <map>
#include <string>
#include <vector>

#include "core/types.h"

namespace sortflow {

/// A named set of boundary facets (a gmsh physical group of dimension d-1).
struct BoundaryGroup {
  std::string name;
  int tag = 0;                       ///< gmsh physical tag
  std::vector<Index> facet_nodes;    ///< n_facets * d node indices
  std::vector<Index> facet_cell;     ///< the cell each facet bounds
  std::vector<Vec3> facet_normal;    ///< unit outward normal
  std::vector<double> facet_measure; ///< length (2D) or area (3D)
  std::size_t n_facets() const { return facet_cell.size(); }
};

class Mesh {
 public:
  Mesh() = default;
  /// Build from raw arrays (cells re-oriented positively, facets matched to cells).
  /// `boundary_facets`: per group name, a flat list of facet node indices (d per facet).
  Mesh(int dim, std::vector<Vec3> nodes, std::vector<Index> cells,
       const std::map<std::string, std::vector<Index>>& boundary_facets,
       std::vector<std::string> domain_groups = {});

  int dim() const { return dim_; }
  /// Nodes per cell: d + 1.
  int n_cell_nodes() const { return dim_ + 1; }
  std::size_t n_nodes() const { return nodes_.size(); }
  std::size_t n_cells() const { return cells_.size() / (dim_ + 1); }
  const Vec3& node(Index i) const { return nodes_[i]; }
  const std::vector<Vec3>& nodes() const { return nodes_; }
  /// The d+1 node indices of cell c.
  const Index* cell(Index c) const { return &cells_[static_cast<std::size_t>(c) * (dim_ + 1)]; }
  const std::vector<Index>& cells() const { return cells_; }
  double cell_volume(Index c) const { return volume_[c]; }
  /// Element diameter h: the longest edge of the cell.
  double cell_diameter(Index c) const { return diameter_[c]; }

  const std::vector<BoundaryGroup>& boundaries() const { return boundaries_; }
  /// The boundary group of that name, or nullptr.
  const BoundaryGroup* boundary(const std::string& name) const;
  std::vector<std::string> boundary_names() const;
  const std::vector<std::string>& domain_groups() const { return domain_groups_; }

  /// Lumped nodal volume V_i = ∫ N_i dΩ (used by the porosity projection).
  const std::vector<double>& nodal_volume() const { return nodal_volume_; }
  /// Node-to-node adjacency in CSR form (includes the diagonal), for preallocation.
  const std::vector<Index>& adjacency_offsets() const { return adj_offsets_; }
  const std::vector<Index>& adjacency() const { return adj_; }
  /// Bounding box of all nodes.
  Vec3 lower() const { return lo_; }
  Vec3 upper() const { return hi_; }

  /// Renumber nodes by reverse Cuthill–McKee and sort cells by lowest node.
  /// Returns the bandwidth of the node graph after renumbering.
  Index renumber();
  /// Bandwidth of the node graph (max |i - j| over mesh edges).
  Index bandwidth() const;

 private:
  void compute_geometry();
  void build_adjacency();
  int dim_ = 0;
  std::vector<Vec3> nodes_;
  std::vector<Index> cells_;
  std::vector<double> volume_, diameter_, nodal_volume_;
  std::vector<BoundaryGroup> boundaries_;
  std::vector<std::string> domain_groups_;
  std::vector<Index> adj_offsets_, adj_;
  Vec3 lo_ = Vec3::Zero(), hi_ = Vec3::Zero();
};

/// Where a mesh comes from: a .msh (gmsh v4) file or a .geo meshed at load time.
struct MeshSource {
  std::string file;                          ///< .msh or .geo path
  std::map<std::string, double> parameters;  ///< .geo DefineConstant overrides (-setnumber)
  double size_factor = 1.0;                  ///< gmsh Mesh.MeshSizeFactor
  int order = 1;
};

/// Load (and for .geo, generate) a mesh with gmsh; throws InputError on a missing file or a
/// mesh without a domain. Renumbers nodes for locality.
Mesh load_mesh(const MeshSource& source);

/// A structured simplex mesh of the box [0, L]^d split in n[i] intervals per direction
/// (for tests and benchmarks). Boundary groups: "left", "right", "bottom", "top" and in 3D
/// "front" (z = 0) and "back" (z = L_z). Triangles alternate diagonals; tetrahedra are the
/// 6-tet Kuhn split of each hexahedron.
Mesh make_box_mesh(int dim, std::array<int, 3> n, Vec3 lengths);

}  // namespace sortflow
