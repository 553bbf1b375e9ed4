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
//   Finite primitives (3D), analytic, each with its rest placement (docs/MODEL.md §2):
//   Plate     a two-sided rectangle: corner o, orthogonal edges L1 e1, L2 e2 (unit e1, e2),
//             normal n = e1 x e2, half-thickness h >= 0 (the rectangle swept by a ball of
//             radius h: a rounded slab). With the local coordinates s = (x-o).e1,
//             u = (x-o).e2, w = (x-o).n and m = o + clamp(s, 0, L1) e1 + clamp(u, 0, L2) e2
//             the nearest point of the mid-surface: over the face (s, u inside) the normal is
//             sign(w) n and the gap |w| - h - r; over the rim (edges, corners) the normal is
//             (x - m)/|x - m| and the gap |x - m| - h - r. A grain touches either face.
//   Wall      a one-sided rectangle (h = 0) pushing only to its front side n = e1 x e2: the
//             same closest point, reported only when w > 0 (face) or w >= 0 (rim), like a
//             mesh triangle: a grain coming from behind passes (until its centre crosses).
//   Cylinder  axis centre c, unit axis a, length L, radius R, solid: with s = (x-c).a and
//             rho the radial distance, over the side (|s| <= L/2) normal the radial unit
//             vector and gap rho - R - r; beyond an end, with caps and rho <= R, normal
//             sign(s) a and gap |s| - L/2 - r; otherwise the rim circle's nearest point m
//             (gap |x - m| - r). A centre inside takes the nearest of side and caps.
//   A finite primitive moves rigidly with the driver displacement d of its point nearest the
//   grain (evaluated at that point's rest position): exact for translations, uniform
//   oscillations, belts and rotations (the geometry stays); for per-corner amplitudes the
//   normal stays the rest normal (the plate's tilt, O(amplitude / length), is neglected).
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
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "contact_nscd/kinematic_driver.h"
#include "core/mesh.h"
#include "core/types.h"

namespace sortflow::nscd {

/// What a contact row (a detection candidate) joins a grain to.
enum class ContactKind : std::uint8_t {
  grain = 0,
  plane = 1,
  triangle = 2,
  segment = 3,
  finite = 4  ///< a plate, wall or cylinder (Obstacles::finites())
};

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

enum class FiniteKind : std::uint8_t { plate = 0, wall = 1, cylinder = 2 };

/// A finite analytic primitive in its rest placement (see the header comment).
struct Finite {
  FiniteKind kind = FiniteKind::plate;
  Vec3 o;       ///< plate, wall: the corner; cylinder: the axis centre (m)
  Vec3 e1, e2;  ///< plate, wall: unit edge directions; cylinder: e1 the unit axis, e2 unused
  Vec3 n;       ///< plate, wall: unit normal e1 x e2 (a wall's front side)
  double l1 = 0.0, l2 = 0.0;     ///< plate, wall: edge lengths; cylinder: length, radius (m)
  double half_thickness = 0.0;   ///< plate: h (m)
  bool caps = true;              ///< cylinder: the end disks push
  int group = 0;
};

/// A grain centre's contact with a primitive: the surface point q, the unit normal n (from
/// the obstacle to the grain) and the centre's distance along n to the surface (gap =
/// dist - r; negative: the centre is inside).
struct ObstacleContact {
  Vec3 q, n;
  double dist = 0.0;
  double gap = 0.0;    ///< dist - r (Obstacles::contact only)
  bool valid = false;  ///< false: not reported (one-sided, or a feature not owned)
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
  /// A two-sided plate (edge1, edge2: orthogonal, non-zero, m; half_thickness >= 0, m).
  void add_plate(const Vec3& corner, const Vec3& edge1, const Vec3& edge2, double half_thickness,
                 int group);
  /// A one-sided wall; its front side is edge1 x edge2.
  void add_wall(const Vec3& corner, const Vec3& edge1, const Vec3& edge2, int group);
  /// A solid cylinder (axis non-zero; length, radius > 0, m); caps: the end disks push.
  void add_cylinder(const Vec3& centre, const Vec3& axis, double length, double radius, bool caps,
                    int group);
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
  /// Largest displacement of any vertex, plane or finite primitive since `t_ref` (bound used
  /// by detection).
  double max_displacement_since(double t_ref) const;
  /// Largest obstacle speed at time t (for the sub-step rule), including surface velocities.
  double max_speed(double t, double h) const;
  /// Largest speed of a finite primitive's geometry over [t, t + h] (0 without them).
  double max_finite_speed(double t, double h) const;

  ClosestPoint closest_on_triangle(Index k, const Vec3& x) const;
  ClosestPoint closest_on_segment(Index k, const Vec3& x) const;
  /// The contact of a grain centre x with finite primitive k at the current time.
  ObstacleContact closest_on_finite(Index k, const Vec3& x) const;
  /// The contact of a grain (centre x, radius r) with primitive `prim` of `kind` (not
  /// grain): its gap set. Planes, triangles and segments as the contact rows have them.
  /// (Inline for planes: the rows of a box-container pile are all plane rows.)
  ObstacleContact contact(ContactKind kind, Index prim, const Vec3& x, double r) const {
    if (kind != ContactKind::plane) return contact_off_plane(kind, prim, x, r);
    const Plane& p = planes_[prim];  // the expressions of the rows before finite primitives
    ObstacleContact c;
    c.n = p.n;
    c.gap = (x - p.p).dot(p.n) - r;
    c.dist = c.gap + r;
    c.q = x - (c.gap + r) * p.n;
    c.valid = true;
    return c;
  }
  /// The group of primitive `prim` of `kind` (not grain).
  int group_of(ContactKind kind, Index prim) const;
  /// The points where a finite primitive's displacement bounds are taken (rest: corners,
  /// end centres and rim points); the bilinear corner amplitudes peak at plate corners.
  /// (Computed once when the primitive is added: the bounds and speeds of every sub-step read
  /// them.)
  const std::vector<Vec3>& finite_samples(Index k) const { return samples_[k]; }
  /// Whether finite primitive k's group has a driver that moves its geometry.
  bool finite_moves(Index k) const {
    const auto& drv = groups_[finites_[k].group].driver;
    return drv && drv->moves_geometry();
  }
  /// Driver displacement at rest point p0 of group g at the current time.
  Vec3 displacement(int g, const Vec3& p0) const;
  /// Current bounding box of finite primitive k (its displaced samples, the cylinder's full
  /// radius around its ends).
  std::pair<Vec3, Vec3> finite_bounds(Index k) const;

  const std::vector<Plane>& planes() const { return planes_; }
  const std::vector<Triangle>& triangles() const { return triangles_; }
  const std::vector<Segment>& segments() const { return segments_; }
  const std::vector<Finite>& finites() const { return finites_; }
  const std::vector<Vec3>& vertices() const { return vertex_; }
  Vec3 vertex(Index k) const { return vertex_[k]; }
  Vec3 rest_vertex(Index k) const { return vertex0_[k]; }

 private:
  Index vertex_for(const void* mesh, Index node, const Vec3& pos, int group);
  void add_rectangle(FiniteKind kind, const Vec3& corner, const Vec3& edge1, const Vec3& edge2,
                     double half_thickness, int group);
  /// The contact of x with finite primitive f in its rest placement.
  static ObstacleContact rest_contact(const Finite& f, const Vec3& x);
  /// Append a finite primitive with its samples and rest bounds.
  void push_finite(const Finite& f);
  /// finite_bounds from the samples, displaced to the current time or at rest.
  std::pair<Vec3, Vec3> finite_bounds_from_samples(Index k, bool displaced) const;
  /// contact() for triangles, segments and finite primitives.
  ObstacleContact contact_off_plane(ContactKind kind, Index prim, const Vec3& x, double r) const;
  int dim_;
  bool finalized_ = true;
  double t_ = 0.0;
  std::vector<ObstacleGroup> groups_;
  std::vector<Plane> planes_;
  std::vector<Triangle> triangles_;
  std::vector<Segment> segments_;
  std::vector<Finite> finites_;
  std::vector<std::vector<Vec3>> samples_;              ///< finite_samples, per finite
  std::vector<std::pair<Vec3, Vec3>> rest_bounds_;       ///< finite_bounds at rest, per finite
  std::vector<Vec3> vertex0_, vertex_;
  std::vector<int> vertex_group_;
  std::vector<std::pair<const void*, Index>> vertex_source_;
};

}  // namespace sortflow::nscd
