// The [coupling] keys of a case file, declared and read in one place for the runners that
// couple grains and fluid (the coupled and jig runners):
//   drag_law           a name of drag_laws() ("dallavalle"; docs/MODEL.md §3.2)
//   drag_multiplier    C_d (> 0, 1)
//   beta               dallavalle voidage exponent β ([0, 10], 1.8)
//   porosity_floor     lowest φ passed to the fluid ([0.05, 0.95], 0.3)
//   sphere_equivalent  2D only: convert the disk solid fraction to the sphere one (false)
#pragma once

#include "core/case_file.h"
#include "core/case_schema.h"
#include "coupling/coupled_solver.h"

namespace sortflow::coupling {

/// Declare [coupling]; `two_d_keys`: also sphere_equivalent (runners that run in 2D).
void declare_coupling_keys(CaseSchema& s, bool two_d_keys);
/// The settings of the [coupling] keys declared with the same `two_d_keys`; gravity from
/// the fluid (m/s²).
CouplingSettings coupling_settings(const Case& c, const Vec3& gravity, bool two_d_keys);

}  // namespace sortflow::coupling
