// The sorter's machine (docs/CASES.md "belt_sorter"): its geometry from case keys, built in this
// one file so that the primitives it is made of can change in one place.
//
// Frame: x along the transport direction, y across the belt (0 on its centre line), z up; the
// belt surface is z = 0 from x = 0 (tail) to x = L (head end).
//
//   belt      a two-sided plate of zero thickness, [0, L] x [-W/2, W/2] at z = 0, whose group
//             carries a surface velocity (V, 0, 0) (SurfaceVelocityDriver, "belt"): the geometry
//             does not move, only its tangential velocity acts on the contacts; its head edge
//             x = L is sharp; `thickness` is the depth below which a grain before the head end
//             has fallen off the belt
//   pulley    (pulley_radius R > 0) the head pulley: a solid cylinder of radius R across the
//             belt, its axis at (L, ., -R) (tangent to the belt at the head end), turning at
//             V / R about +y (RotationDriver, "pulley"): its top moves at the belt's speed
//   side      one-sided walls (facing the belt) at y = -W/2 and +W/2: over the belt from the
//   walls     slide's lower edge to the head end, from z = -thickness to `height`; along the
//             slide, `height` above it; under the slide's lower edge, down to z = -thickness
//   slide     a two-sided plate of zero thickness inclined at `angle` (deg) falling in +x, its
//             lower edge `drop` above the belt at x = `end_x`, `length` long, as wide as the belt
//   splitter  a vertical blade (a plate of `thickness`, rounded top) across the bins at
//             x = L + distance, from the bins' floor up to its edge at z = height (< 0: below
//             the belt)
//   bins      "near" between the head end and the splitter, "far" beyond it up to
//             x = L + bins.length; a grain whose top (centre + bounding radius) is below the
//             splitter's edge is in a bin (it can no longer change sides); `accept` names
//             which bin is the accept bin (the other is the reject bin)
//   region    the machine's bounding region: x from the slide's upper end - margin to
//             L + bins.length, |y| <= W/2 + margin, z from bins.floor to the feed's top +
//             margin; a grain outside it, or whose top is below the belt's underside
//             (z = -thickness) before the head end, is "missing"
//
// Keys (unit, default, range; checked before anything is computed, `sortflow check --keys`):
//   [belt]      length (m, 0.4, > 0), width (m, 0.16, > 0), speed (m/s, 1.3, >= 0),
//               thickness (m, 0.01, > 0), pulley_radius (m, 0.03, >= 0; 0: none),
//               side_wall_height (m, 0.03, >= 0; 0: no side walls),
//               material ("belt"), wall_material ("steel")
//   [slide]     length (m, 0.15, > 0), angle (deg, 35, [0, 80]), end_x (m, 0.03, in [0, L)),
//               drop (m, 0.01, >= 0), material ("steel")
//   [splitter]  distance (m, 0.2, in (0, bins.length)), height (m, -0.15, in (bins.floor, 0)),
//               thickness (m, 0.002, > 0), material ("steel")
//   [bins]      length (m, 0.8, > 0), floor (m, -0.4, < splitter.height), accept ("far" | "near")
//   [machine]   margin (m, 0.05, >= 0)
#pragma once

#include <array>
#include <string>

#include "contact_nscd/grain_system.h"
#include "core/case_file.h"
#include "core/case_schema.h"
#include "core/types.h"

namespace sortflow::belt_sorter {

/// Where a grain is, for the sinks.
enum class Place { machine, near_bin, far_bin, missing };

/// The machine's dimensions, read from the keys (all lengths in m, in the frame above).
struct BeltMachine {
  double length = 0.4, width = 0.16, speed = 1.3, thickness = 0.01, wall_height = 0.03;
  double pulley_radius = 0.03;
  double slide_length = 0.15, slide_angle = 35.0, slide_end_x = 0.03, slide_drop = 0.01;
  double splitter_distance = 0.2, splitter_height = -0.15, splitter_thickness = 0.002;
  double bins_length = 0.8, bins_floor = -0.4, margin = 0.05;
  bool accept_far = true;
  double top = 0.3;       ///< highest point of the region before the margin (the feed's top, m)
  double back_x = 1e300;  ///< the feed's back end, if behind the slide's upper end (m)
  std::string belt_material, wall_material, slide_material, splitter_material;

  /// The slide's upper end (x, z) (m).
  double slide_top_x() const;
  double slide_top_z() const;
  /// Height (m) of the slide's top surface at x, or -inf outside its x range.
  double slide_surface(double x) const;
  double splitter_x() const { return length + splitter_distance; }
  /// The place of a grain with centre x and bounding radius r (m).
  Place place(const Vec3& x, double r) const;
  /// "accept" or "reject" for a bin.
  std::string bin_name(Place p) const;
};

/// The vibrating feeder and its batch container (vibrating_feed.h has the keys), two-sided
/// plates of zero thickness: a plate at
/// height z from x = back_x to the discharge edge x = end_x, as wide as `width`, with side walls
/// and a back wall of `wall_height`, all vibrating along (cos angle, 0, sin angle) at `frequency`
/// with `amplitude` or the bilinear corner amplitudes [back -y, front -y, back +y, front +y];
/// the container: four walls, x from container_x0 to container_x1, 1 mm
/// inside the side walls, from `gap` above the plate up `height`, lifted at `lift_speed` from
/// lift_start to lift_end (TranslationDriver).
struct FeederGeometry {
  double back_x = -0.2, end_x = -0.08, z = 0.15, width = 0.16, wall_height = 0.03;
  double angle = 25.0, frequency = 50.0, amplitude = 3e-4;
  bool corners = false;
  std::array<double, 4> corner_amplitudes{};
  double container_x0 = -0.19, container_x1 = -0.13, height = 0.1, gap = 0.001;
  double lift_speed = 0.01, lift_start = 0.3, lift_end = 2.3;
  std::string material = "steel", container_material = "steel";
};

void declare_machine_keys(CaseSchema& s);
/// The machine of the case; `top` the highest point of the feed (m). Throws InputError
/// naming the key for a belt of zero length, a splitter outside the bins, a slide off the belt.
BeltMachine read_machine(const Case& c, double top);
/// Checks the keys beyond the schema (read_machine's checks).
void check_machine(const Case& c, double top);
/// Builds the machine's obstacle groups ("belt", "pulley", "side_walls", "slide", "splitter") in
/// `sys`
/// (its materials must be in sys.laws()).
void build_machine(const BeltMachine& m, nscd::GrainSystem& sys);
/// Builds the feeder's groups ("feeder": plate and walls, vibrating; "container": lifted).
void build_feeder(const FeederGeometry& f, nscd::GrainSystem& sys);
/// The obstacles' surfaces now (cases/common/obstacle_writer.h: plates and walls as two
/// triangles, cylinders as fans) as a legacy VTK polydata file (ParaView), one cell field
/// "group".
void write_machine_vtk(const nscd::Obstacles& obstacles, const std::string& path);

}  // namespace sortflow::belt_sorter
