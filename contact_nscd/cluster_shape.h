// Shapes of non-spherical grains: rigid clusters of (possibly overlapping) member spheres, their
// mass properties, and the shape library's generators (docs/MODEL.md §2.4, issue 17).
//
// A ClusterShape is the body-frame description of one shape, computed once per shape and
// shared by every grain of that shape: member centres and radii in the PRINCIPAL frame of the
// union (origin at the union's centre of mass, axes the principal axes of inertia, sorted by
// increasing moment, right-handed: body x is the axis of least inertia, the long axis of a
// cylinder; body z the axis of largest inertia, a plate's normal), the union's volume, principal
// moments per unit density, surface area, volume-equivalent diameter, Wadell sphericity and a
// table of the projected area for the crosswise sphericity seen by a slip velocity.
//
// Mass properties of the union U = ∪ B_i (overlaps counted once), per unit density (m = ρ V,
// I = ρ J), are computed by union_moments():
//
// * one member: V = 4/3 π r³, J = 2/5 V r² 1, A = 4 π r² (exact);
// * two members (exact): disjoint (d ≥ r1 + r2): the sum, with the parallel-axis theorem;
//   one inside the other (d ≤ |r1 - r2|): the larger ball; otherwise the union is the solid of
//   revolution about the line of centres (x from c1 towards c2, d = |c2 - c1|) whose cross
//   section is the larger of the two disks, i.e. ball 1's for x < a and ball 2's for x > a, with
//   the plane of the intersection circle at a = (d² + r1² - r2²) / (2 d). With, for a ball of
//   radius R sliced on u ∈ [u0, u1] (u along the axis from its centre),
//     V  = π [R² u - u³/3],              ∫u dV      = π [R² u²/2 - u⁴/4],
//     ∫u² dV = π [R² u³/3 - u⁵/5],        ∫ρ² dV     = π/2 [R⁴ u - 2 R² u³/3 + u⁵/5]
//   (ρ the distance from the axis), the union is ball 1 on [-r1, a] plus ball 2 on
//   [a - d, r2] (shifted by d), its centroid x_c = ∫x dV / V, the axial moment J_a = ∫ρ² dV and
//   the transverse moment about the centroid J_t = ∫(x - x_c)² dV + J_a / 2. Equivalently
//   V = V1 + V2 - V_lens, V_lens = π (r1 + r2 - d)² (d² + 2 d (r1 + r2) - 3 (r1 - r2)²) / (12 d)
//   (the two spherical caps of the lens, of heights h1 = r1 - a, h2 = r2 - d + a; the tests
//   check the union against this cap decomposition). Exposed areas (Archimedes):
//   A = 2 π r1 (r1 + a) + 2 π r2 (r2 + d - a).
// * three or more members: a boundary quadrature. By the divergence theorem, for f homogeneous
//   of degree k in y = x - o, ∫_U f dV = 1/(k + 3) ∮_∂U f (y·n) dA, so V, ∫y dV and ∫y yᵀ dV
//   (and the area A = ∮ dA) are integrals over the union's boundary: the parts of each member
//   sphere outside every other member ball. On sphere i (x = c_i + r_i ω, n = ω) that exposed
//   set is the unit sphere minus the caps {ω·u_ij > cos α_ij}, cos α_ij = (d² + r_i² - r_j²) /
//   (2 d r_i), of the balls j it meets. It is integrated in polar coordinates (θ, φ) about a
//   pole chosen far from every cap circle: for each azimuth φ the exposed polar arcs are
//   computed exactly (the caps cut each meridian in closed-form intervals) and integrated with
//   an n_polar-point Gauss–Legendre rule (the integrand is a trigonometric polynomial of degree
//   4 in θ); the azimuthal integrand is analytic except at the azimuths where a meridian is
//   tangent to a cap circle (square-root behaviour) or passes through an exposed intersection
//   point of two circles (a kink), so φ is split at those azimuths, the pieces are bisected to
//   at most π/16 and graded towards nearby breakpoints, and each is integrated with n_azimuth
//   Gauss–Legendre points after a map φ - φa ∝ t² at a square-root end (the cosine map
//   φ = φa + (φb - φa)(1 - cos πt)/2 at two), which makes the square roots analytic; without
//   breakpoints (all circles centred on the pole) the periodic trapezoidal rule is used.
//   Isolated members are added exactly.
//   Accuracy (defaults; tests/verification/contact_nscd/test_cluster_mass_properties.cpp):
//   relative error of V, A, the centroid (relative to V^(1/3)) and the inertia tensor below
//   1e-10 (stated); measured <= 1e-13 against the exact two-sphere union, the exact union of
//   sphere rings without triple overlaps (inclusion–exclusion of lenses), the exact union of a
//   20-sphere chain, and the same quadrature at higher resolution or in a rotated frame on
//   seeded fragments and random clusters (n_azimuth = n_polar = 8 still gives ~1e-8). Cost:
//   ~30-50 ms for a 20-member fragment, ~1 s for a 99-member plate (it grows like N³).
//
// Crosswise sphericity (Hölzer & Sommerfeld 2008): φ⊥(d) = (π d_eq² / 4) / A⊥(d), A⊥ the area of
// the shape's shadow on the plane normal to d, i.e. the area of the union of the members'
// projected disks, computed exactly by projected_area() (the union-of-disks area by Green's
// theorem over the exposed circle arcs). ClusterShape keeps A⊥ (m²) on a table of directions
// of the body frame, using A⊥(-d) = A⊥(d): the three cube faces of the major axis k (d folded so
// d_k > 0), each an n × n grid in (σ, τ) with u = d_(k+1)/d_k = σ|σ|, v = d_(k+2)/d_k = τ|τ|
// (σ, τ uniform in [-1, 1]), interpolated bilinearly in (σ, τ). The warp puts the body axes at
// face centres and the body's principal planes on grid lines, where a cluster's A⊥ has its cone
// points and creases (a cylinder seen end-on: A⊥ grows like |tilt|; a plate seen edge-on): in
// (σ, τ) those become C¹ and the interpolation stays second order. A query costs a comparison,
// a division and two square roots, about 10 ns. Accuracy with the default n = 33 (3267
// directions): the interpolated A⊥ within 1e-2 (relative, stated) of the exact one; measured at
// 2000 (20000) random directions on cylinders of 4 and 20 spheres, a plate, fragments and a
// pair: worst <= 5.1e-3 (5.5e-3), mean <= 4e-4; the error falls like 1/n². Exact for a sphere.
//
// Sphericity (Wadell): ψ = π d_eq² / A, d_eq = (6 V / π)^(1/3). A is the area of the union of
// the members, so a cluster's ψ is that of its bumpy surface, not of the body it imitates.
//
// Input validation (always on): at least one member, finite centres, radii finite and > 0,
// generator parameters as documented per function; violations throw std::invalid_argument with
// a message naming the member / row / file and line (the case reader turns it into an
// InputError naming the key).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/types.h"

namespace sortflow::nscd {

/// One member sphere of a cluster: centre (m) and radius (m, > 0).
struct SphereMember {
  Vec3 centre = Vec3::Zero();
  double radius = 0.0;
};
using Members = std::vector<SphereMember>;

/// Resolution of the union quadrature (three or more members) and of the projected-area table.
/// The defaults give the accuracies stated above; the quadrature's cost grows linearly with
/// n_azimuth and n_polar, the table's like n_projection².
struct MassQuadrature {
  int n_azimuth = 16;     ///< Gauss points per azimuthal piece (>= 2)
  int n_polar = 16;       ///< Gauss points per exposed polar arc (>= 2)
  int n_projection = 33;  ///< directions per side of the projected-area table (odd, >= 3)
};

/// Volume moments of a union of balls, per unit density, in the frame of the input members.
struct UnionMoments {
  double volume = 0.0;           ///< m^3
  Vec3 centroid = Vec3::Zero();  ///< m
  Mat3 inertia = Mat3::Zero();   ///< tensor about the centroid, ∫(|y|² 1 - y yᵀ) dV (m^5)
  double area = 0.0;             ///< surface area of the union (m^2)
};

/// The union's moments: exact for one or two members, union_moments_quadrature() for more.
UnionMoments union_moments(const Members& members, const MassQuadrature& q = {});
/// The boundary quadrature for any number of members (exact for isolated members); used by
/// union_moments() for three or more and exposed so its accuracy can be measured on two.
UnionMoments union_moments_quadrature(const Members& members, const MassQuadrature& q = {});
/// Exact area (m^2) of the members' shadow on the plane normal to `direction` (any length > 0).
double projected_area(const Members& members, const Vec3& direction);

/// Projected area of a shape as a function of direction, tabulated (see the header comment).
class ProjectedAreaTable {
 public:
  ProjectedAreaTable() = default;
  /// Tabulate projected_area(members, d) on 3 cube faces of n × n directions (n odd, >= 3).
  ProjectedAreaTable(const Members& members, int n);
  /// Interpolated projected area (m^2) normal to `direction` (any length > 0).
  double operator()(const Vec3& direction) const;
  /// The table's direction for node (i, j) of cube face `face` (0, 1, 2: x, y, z major).
  static Vec3 node_direction(int n, int face, int i, int j);
  int grid_size() const { return n_; }

 private:
  int n_ = 0;
  std::vector<double> area_;  ///< area_[(face * n_ + i) * n_ + j]
};

/// The body-frame description of one shape (see the header comment).
struct ClusterShape {
  std::string name;
  std::vector<Vec3> offsets;    ///< member centres in the body (principal) frame (m)
  std::vector<double> radii;    ///< member radii (m)
  double volume = 0.0;          ///< V of the union (m^3)
  Vec3 inertia = Vec3::Zero();  ///< principal moments per unit density, ascending (m^5): I = ρ J
  double area = 0.0;            ///< surface area of the union (m^2)
  double equivalent_diameter = 0.0;  ///< d_eq = (6 V / π)^(1/3) (m)
  double sphericity = 0.0;           ///< ψ = π d_eq² / A (-, in (0, 1])
  double bounding_radius = 0.0;      ///< max_i |offset_i| + r_i (m)
  /// Where the body frame sits in the frame the members were given in:
  /// x_input = input_centroid + body_to_input * x_body (a proper rotation).
  Vec3 input_centroid = Vec3::Zero();
  Mat3 body_to_input = Mat3::Identity();
  ProjectedAreaTable projection;  ///< A⊥ over body-frame directions

  Index size() const { return static_cast<Index>(radii.size()); }
  /// A⊥ (m^2) normal to a body-frame direction (interpolated).
  double projected_area(const Vec3& direction_body) const { return projection(direction_body); }
  /// φ⊥ = (π d_eq² / 4) / A⊥(d) for a body-frame direction d (any length > 0).
  double crosswise_sphericity(const Vec3& direction_body) const;
};

/// Mass properties, principal frame and projection table of the union of `members` (given in
/// any frame). Throws std::invalid_argument on invalid members (message names the member).
ClusterShape make_cluster_shape(std::string name, const Members& members,
                                const MassQuadrature& q = {});

/// Cylinder of `length` and `diameter` (m, length >= diameter > 0) as n_spheres equal spheres
/// of the cylinder's diameter, centres evenly spaced on the z axis from -(L - D)/2 to (L - D)/2
/// so the end spheres are flush with the end faces (the union is L long and D wide, with
/// rounded ends). n_spheres >= 2, or 1 when length == diameter; the spacing s = (L - D)/(n - 1)
/// must not exceed D (touching or overlapping spheres). The union is smaller than the solid
/// cylinder: V = π r² (L - 2 r) + 4/3 π r³ - (n - 1) π s³/12 (r = D/2; hemispherical ends and
/// grooves between neighbours), A = 2 π r L; the 3 × 9 mm cylinder of 20 spheres has 11.4 % less
/// volume, 16 % less axial and 27 % less transverse inertia than the solid one (tested).
Members cylinder_members(double length, double diameter, int n_spheres);
/// Plate a × b × c (m, a, b >= c > 0): spheres of diameter c on a grid in the mid-plane z = 0,
/// n_a × n_b centres evenly spaced over [-(a - c)/2, (a - c)/2] × [-(b - c)/2, (b - c)/2] so
/// the outer spheres are flush with the edges, n_a = ceil((a - c) / (max_spacing c)) + 1
/// (likewise n_b): neighbours at most max_spacing · c apart (max_spacing in (0, 1], default 0.5:
/// they overlap by at least half a diameter). The 2 × 5 × 6 mm plate: 5 × 4 = 20 spheres, whose
/// union (rounded edges) has 77 % of the box's volume.
Members plate_members(double a, double b, double c, double max_spacing = 0.5);
/// Irregular fragment: n_spheres spheres inside the ellipsoid of semi-axes `semi_axes` (m, > 0,
/// along x, y, z), chosen greedily from seeded random candidates (centres uniform in the
/// ellipsoid, radius a random fraction in [0.55, 0.95) of the centre's distance to the surface),
/// each the candidate covering most of the not yet covered part of the ellipsoid (estimated on
/// the candidates) among those overlapping an earlier sphere by at least a quarter of the
/// smaller radius (so the union is connected); then scaled about the origin so the union's
/// volume is target_volume (m^3, >= 0; 0 keeps the size). Deterministic for a seed.
Members fragment_members(std::uint64_t seed, int n_spheres, const Vec3& semi_axes,
                         double target_volume, const MassQuadrature& q = {});
/// Members from a CSV file: a header line `x,y,z,r` then one row x,y,z,r (m) per member;
/// blank lines and `#` comments are skipped. Errors name the file and line.
Members members_from_csv(const std::string& path);
/// Members from an inline table of rows (x, y, z, r) (m). Errors name the row (1-based).
Members members_from_table(const std::vector<std::array<double, 4>>& rows);

/// One line for the run banner: name, members, V, d_eq, ψ, principal J (= I / ρ).
std::string describe(const ClusterShape& shape);

}  // namespace sortflow::nscd
