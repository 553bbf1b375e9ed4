// Obstacles: rigid, kinematically driven surfaces the grains cannot cross (docs/MODEL.md §2).
//
// Primitives, each belonging to a group (a name, a material, a driver):
//   Plane     point p and unit normal n pointing to the grains' side; gap = (x - p).n - r.
//   Triangle  (3D) three vertices and the normal n_in pointing to the grains' side (one-sided:
//             a grain whose centre is behind the plane of a face is not in contact with that
//             face). The closest point q of the triangle to the centre x gives
//             gap = |x - q| - r and normal (x - q)/|x - q|, whether q lies on the face, an edge
//             or a vertex (Ericson, Real-Time Collision Detection, §5.1.5).
//   Segment   (2D) two vertices, same rules.
// Edges and vertices are shared between the primitives of all groups built from one mesh:
// an edge (vertex) contact is kept only if the feature is *sharp* (a boundary edge, or a
// convex dihedral seen from the grains' side, by more than 1e-6 rad) and only by its owner
// primitive (the first one holding it), so a grain on a flat triangulated floor or in a
// concave corner gets exactly the face contacts, and a grain on a convex edge exactly one.
//
// Built from a gmsh boundary physical group (facet normals point out of the fluid domain,
// so n_in = -facet_normal) or from analytic planes and box containers (the inner faces of
// an axis-aligned box, any subset of its 2d faces, e.g. open at the top).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "contact_nscd/kinematic_driver.h"
#include "core/mesh.h"
#include "core/types.h"

namespace sortflow::nscd {

struct ObstacleGroup {
  std::string name;
  int material = 0;                         ///< index into the ContactLawTable
  std::unique_ptr<KinematicDriver> driver;  ///< null: fixed
};

struct Plane {
  Vec3 p0, n;  ///< rest point, unit normal (to the grains' side)
  Vec3 p;      ///< current point
  int group = 0;
};

struct Triangle {
  std::array<Index, 3> v;  ///< vertex indices; edge k joins v[k] and v[(k+1)%3]
  Vec3 n_in;               ///< unit normal to the grains' side (rest; drivers translate)
  int group = 0;
  std::array<bool, 3> use_edge{};    ///< this triangle reports contacts on edge k
  std::array<bool, 3> use_vertex{};  ///< this triangle reports contacts on vertex k
};

struct Segment {
  std::array<Index, 2> v;
  Vec3 n_in;
  int group = 0;
  std::array<bool, 2> use_vertex{};
};

/// Closest point of a primitive to a grain centre, with the feature it lies on.
struct ClosestPoint {
  Vec3 q;
  bool valid = false;  ///< false: the feature is not reported by this primitive, or one-sided
};

class Obstacles {
 public:
  explicit Obstacles(int dim = 3) : dim_(dim) {}
  int dim() const { return dim_; }

  /// Add a group; returns its index.
  int add_group(const std::string& name, int material,
                std::unique_ptr<KinematicDriver> driver = nullptr);
  int group_index(const std::string& name) const;  ///< -1 if absent
  const ObstacleGroup& group(int g) const { return groups_[g]; }
  int n_groups() const { return static_cast<int>(groups_.size()); }

  void add_plane(const Vec3& point, const Vec3& normal, int group);
  /// Inner faces of the box [lo, hi]; `faces` lists the walls to build among
  /// "-x" "+x" "-y" "+y" "-z" "+z" (2D: x and y only).
  void add_box_container(const Vec3& lo, const Vec3& hi, const std::vector<std::string>& faces,
                         int group);
  /// Triangles (3D) or segments (2D) of a mesh boundary group; vertices shared with earlier
  /// groups from the same mesh (by node index) are merged.
  void add_boundary(const Mesh& mesh, const BoundaryGroup& bg, int group);
  /// The same from raw node coordinates; `source` identifies the node numbering (vertices
  /// with the same source and node index are the same topological vertex).
  void add_facets(const std::vector<Vec3>& nodes, const BoundaryGroup& bg, int group,
                  const void* source);
  /// A triangle or segment given by coordinates (n_in from the right-hand rule in 3D,
  /// or the left normal of (a -> b) in 2D; `flip` reverses it).
  void add_triangle(const Vec3& a, const Vec3& b, const Vec3& c, int group, bool flip = false);
  void add_segment(const Vec3& a, const Vec3& b, int group, bool flip = false);
  /// Recompute which edges and vertices are sharp and who owns them; called by GrainSystem
  /// before a step when primitives were added (vertices given by coordinates are merged when
  /// their coordinates are equal, mesh vertices when they are the same node).
  void finalize();
  bool finalized() const { return finalized_; }

  /// Move the geometry to time t (drivers that move geometry).
  void update(double t);
  double time() const { return t_; }
  /// Velocity of the obstacle point q (current position) of group g over [t, t + h], its
  /// tangential surface velocity included for a contact of normal n.
  Vec3 point_velocity(int g, const Vec3& q, const Vec3& n, double h) const;
  /// Largest displacement of any vertex or plane since `t_ref` (bound used by detection).
  double max_displacement_since(double t_ref) const;
  /// Largest obstacle speed at time t (for the sub-step rule), including surface velocities.
  double max_speed(double t, double h) const;

  ClosestPoint closest_on_triangle(Index k, const Vec3& x) const;
  ClosestPoint closest_on_segment(Index k, const Vec3& x) const;

  const std::vector<Plane>& planes() const { return planes_; }
  const std::vector<Triangle>& triangles() const { return triangles_; }
  const std::vector<Segment>& segments() const { return segments_; }
  const std::vector<Vec3>& vertices() const { return vertex_; }
  Vec3 vertex(Index k) const { return vertex_[k]; }

 private:
  Index vertex_for(const void* mesh, Index node, const Vec3& pos, int group);
  int dim_;
  bool finalized_ = true;
  double t_ = 0.0;
  std::vector<ObstacleGroup> groups_;
  std::vector<Plane> planes_;
  std::vector<Triangle> triangles_;
  std::vector<Segment> segments_;
  std::vector<Vec3> vertex0_, vertex_;
  std::vector<int> vertex_group_;
  std::vector<std::pair<const void*, Index>> vertex_source_;
};

}  // namespace sortflow::nscd
