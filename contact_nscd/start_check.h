// Where the grains start, checked against the obstacles before a run: the likely mistakes
// of a valid case file.
//
// A grain (any member sphere of it) that starts overlapping an obstacle by more than the
// contact tolerance is pushed out in the first step with the velocity that takes; a grain whose
// centre starts behind a plane (on its outer side: a box face placed with the grains behind
// it) is pushed THROUGH it, silently; so is one behind a one-sided wall (within its footprint,
// closer than the wall's larger side) once it reaches the wall. Both are valid input, but seldom what the user meant:
// runners print a warning before they compute (cases/common/run_output.h).
#pragma once

#include <string>
#include <vector>

#include "contact_nscd/grain_system.h"

namespace sortflow::nscd {

/// Per obstacle group: how many grains start overlapping it or behind it.
struct StartPlacement {
  std::string group;     ///< obstacle group name
  long overlapping = 0;  ///< grains overlapping a primitive of the group by more than `depth`
  long behind = 0;       ///< grains whose centre is behind a plane or wall of the group
  double deepest = 0.0;  ///< largest overlap among them (m)
};

/// The groups with at least one grain overlapping (by more than depth, m) or behind. Planes
/// and finite primitives are checked exactly; triangles and segments through a cell grid of the member spheres
/// (closest-point distance, as the contact detection measures it).
std::vector<StartPlacement> start_placement(const GrainSystem& sys, double depth);

/// One line per group, e.g. `obstacle "box": 120 grains start behind a plane (on its outer
/// side): the first step pushes them through it`.
std::vector<std::string> describe(const std::vector<StartPlacement>& placement);

}  // namespace sortflow::nscd
