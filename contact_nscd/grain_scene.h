// The grain scene of a case file, read in one place for every runner that has grains (the
// grains, coupled and jig runners, next the sorter): materials, contact laws by name,
// obstacles with their kinematic drivers, and fills.
//
// Keys (see `sortflow check CASE --keys`; unit, default):
//   [materials.<name>] density (kg/m^3, required; unused for obstacle materials)
//   [contact.<name>]   law (a name of contact_laws(), required), materials = [a, b] (the
//                      pair; omitted: the law of every pair not set), e, mu, mu_r (the law's
//                      parameters; the law's defaults when omitted)
//   [obstacles.<name>] kind = mesh | plane | box | plate | wall | cylinder, material (required);
//                      mesh: groups (mesh boundary groups); plane: point, normal;
//                      box: lo, hi, faces (the inner walls, default all);
//                      plate (two-sided rectangle), wall (one-sided, pushing to the side of
//                      edge1 x edge2): corner, edge1, edge2 (m, orthogonal, non-zero),
//                      plate half_thickness (m, 0); cylinder (finite, solid): centre, axis,
//                      radius, length (m, > 0), caps (true: the end disks push); 3D only;
//                      driver (a name of kinematic_drivers(), "none") and the driver's keys
//   [shapes.<name>], materials' shape / shapes / shape_fractions: rigid clusters
//                      (shape_keys.h; runners with SceneOptions::clusters)
//   [fill.<name>]      material, diameter = [min, max] (m; spheres only: clusters take their
//                      shapes' size, at seeded uniformly random orientations), kind = lattice | random
//                      (lattice), lo, hi (the fill box, m), spacing (m, 0: 1.05 d_max + 2
//                      jitter), jitter (m, 0), count (0: fill the box), velocity (m/s, 0);
//                      seed case.seed + the fill's index
// Runners with a shorthand of their own (the jig's five jig.friction.* coefficients, the
// coupled runner's grains.friction / grains.restitution) fill the same law table: the
// shorthand holds when the case has no [contact.*] table; with [contact.*] tables the law
// table comes from them alone and giving the shorthand too is an error
// (check_law_shorthand).
//
// Kinematic drivers (obstacles.<name>.driver), a registry so that a new motion is one entry:
//   none
//   belt          velocity (m/s): a surface velocity, the geometry stays (a conveyor belt)
//   oscillation   frequency (Hz), amplitude (m), direction, phase (rad, 0); or per-corner
//                 amplitudes: corner_amplitudes = [A00, A10, A01, A11] (m) at the plate
//                 corners plate_origin, + plate_edge1, + plate_edge2, + both (edge vectors,
//                 m), interpolated bilinearly over the plate and clamped outside it
//   translation   velocity (m/s), t_start, t_end (s, 0 and 1e300): a lifted container
//   rotation      angular_velocity (rad/s), axis_point (m; default a cylinder's centre): a
//                 turning surface, the geometry stays (a head pulley)
// (kinematic_driver.h has the motions' maths.)
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "contact_nscd/grain_fill.h"
#include "contact_nscd/grain_system.h"
#include "contact_nscd/kinematic_driver.h"
#include "core/case_file.h"
#include "core/case_schema.h"
#include "core/mesh.h"
#include "core/registry.h"

namespace sortflow::nscd {

/// A kinematic driver by name: its keys under obstacles.<name>., their checks, the driver.
struct DriverKind {
  std::string doc;
  /// Declare the keys it reads (`prefix` is "obstacles.*.").
  std::function<void(CaseSchema&, const std::string& prefix)> declare;
  /// Checks beyond the schema (`prefix` is "obstacles.<name>."); throws InputError.
  std::function<void(const Case&, const std::string& prefix)> check;
  /// The driver (nullptr: the obstacle does not move).
  std::function<std::unique_ptr<KinematicDriver>(const Case&, const std::string& prefix)> make;
};

/// The registry: "none", "belt", "oscillation", "translation", "rotation".
Registry<DriverKind>& kinematic_drivers();

/// Which parts of the scene a runner reads.
struct SceneOptions {
  bool obstacles = true;  ///< [obstacles.*]
  bool fills = true;      ///< [fill.*]
  /// Materials may have shapes ([shapes.*]: rigid clusters); false: a shape is refused.
  bool clusters = false;
  /// The materials the runner adds, in this order (empty: every [materials.*], file order).
  std::vector<std::string> materials;
  /// Materials the runner adds without a [materials.*] table (e.g. "wall"), after the others.
  std::vector<std::string> implicit_materials;
};

/// Declare [materials.*], [contact.*] and, as `opt` says, [obstacles.*] and [fill.*].
void declare_grain_scene(CaseSchema& s, const SceneOptions& opt);
/// Checks beyond the schema (materials named, law parameters, obstacle and fill geometry
/// against `dim` and the mesh if any); throws InputError.
void check_grain_scene(const Case& c, const Mesh* mesh, int dim, const SceneOptions& opt);
/// With [contact.*] tables present, none of the `shorthand` keys may be given.
void check_law_shorthand(const Case& c, const std::vector<std::string>& shorthand);
/// True if the case has [contact.*] tables (then they alone make the law table).
bool has_contact_tables(const Case& c);

/// The scene's materials (SceneOptions::materials, then the implicit ones) into the table.
void add_scene_materials(const Case& c, const SceneOptions& opt, ContactLawTable& laws);
/// The [contact.*] tables into the table: the default law first, then the pairs.
void add_contact_laws(const Case& c, ContactLawTable& laws);
/// The [obstacles.*] into the system (mesh groups need `mesh`).
void add_obstacles(const Case& c, const Mesh* mesh, GrainSystem& sys);
/// The [fill.*] grains into the system.
void add_fills(const Case& c, GrainSystem& sys);
/// The largest bounding radius of a material's shapes (0: a material of spheres).
double cluster_radius(const Case& c, const std::string& material, const std::vector<ClusterShape>& shapes);
/// A rotation drawn uniformly (Shoemake 1992) from three uniform numbers in [0, 1).
Eigen::Quaterniond uniform_rotation(double u1, double u2, double u3);
/// Grains of `material` at the centres of a fill: spheres of the fill's radii, or, for a
/// material with shapes, clusters of shapes drawn by its fractions at uniformly random
/// orientations (seeded by `seed`); the shapes must be in `sys` (read_shapes order).
void add_fill_grains(const Case& c, GrainSystem& sys, const FilledGrains& f, std::uint64_t seed,
                     const std::string& material, const Vec3& v0);
/// Everything above in that order (the grains runner).
void build_grain_scene(const Case& c, const Mesh* mesh, const SceneOptions& opt, GrainSystem& sys);

/// A vector key of 2 or 3 numbers as a Vec3 (z = 0 in 2D).
Vec3 vec3(const std::vector<double>& v);

}  // namespace sortflow::nscd
