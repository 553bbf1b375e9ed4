// The [shapes.<name>] tables of a case file and the materials' shapes: non-spherical grains
// as rigid clusters of spheres (cluster_shape.h), read in one place for every runner with
// grains (through the grain scene, grain_scene.h).
//
// Keys (unit, default; lengths in m, multiplied by `scale`):
//   [shapes.<name>] kind (required):
//     "spheres"   spheres = [x1, y1, z1, r1, x2, y2, z2, r2, ...] (the member spheres, any frame)
//     "csv"       file (rows x,y,z,r after a header line; relative to the case file)
//     "cylinder"  length, diameter, n_spheres (equal spheres of the diameter, flush ends)
//     "plate"     size = [a, b, c] (c the thickness), max_spacing (0.5: neighbours at most half
//                 a diameter apart)
//     "fragment"  n_spheres, semi_axes = [a, b, c] (the ellipsoid the spheres are fitted in),
//                 volume (m^3, 0: the fitted size), seed (0; the generator's seed is case.seed +
//                 this)
//     scale (1: e.g. 1e-3 for a table in mm)
//   [materials.<name>] shape = "<a shape>", or shapes = ["a", "b", ...] with
//     shape_fractions = [f_a, f_b, ...] (number fractions, > 0, normalised; default equal):
//     the material's grains are clusters of these shapes (a feed of 13 fragment shapes, say).
// Without shape keys a material's grains are spheres of the fills' diameters.
#pragma once

#include <string>
#include <vector>

#include "contact_nscd/cluster_shape.h"
#include "core/case_file.h"
#include "core/case_schema.h"

namespace sortflow::nscd {

/// The shapes of one material (empty: spheres): indices into the case's shapes, and the
/// cumulative number fractions (the last is 1).
struct MaterialShapes {
  std::vector<int> shape;
  std::vector<double> cumulative;
  bool empty() const { return shape.empty(); }
  /// The shape for a uniform number u in [0, 1).
  int pick(double u) const;
};

void declare_shape_keys(CaseSchema& s);
/// Checks beyond the schema (kind-specific keys, materials naming shapes); does not build them.
void check_shape_keys(const Case& c);
/// The case's [shapes.*] in file order (mass properties computed); InputError naming the key.
/// Each distinct shape is built once per process (a cache keyed by its resolved keys): the
/// check and the run of `sortflow run`, and a sweep's variants, share it.
std::vector<ClusterShape> read_shapes(const Case& c);
/// The shapes of [materials.<material>] (indices into read_shapes()'s order).
MaterialShapes material_shapes(const Case& c, const std::string& material);

}  // namespace sortflow::nscd
