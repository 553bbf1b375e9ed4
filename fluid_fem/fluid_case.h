// The fluid-only case runner, `case.kind = "fluid"`: a complete `sortflow run` from a case
// file with a mesh, boundary kinds per physical group, fluid properties, time stepping,
// solver options, probes and output (no grains; φ ≡ 1).
//
// Keys (see `sortflow check --keys`): [mesh] file / parameters / size_factor;
// [fluid] density / viscosity / gravity / initial_velocity / initial_pressure;
// [boundary.<group>] kind = wall | slip | inflow | pressure and per kind penalty,
// normal_penalty, symmetric, velocity (wall), normal_velocity / tangential_velocity (inflow),
// pressure (pressure); [time] dt / end / scheme = backward_euler | bdf2 | steady /
// steady_tolerance; [solver] newton = converged | one_step, newton_max_iterations,
// newton_rtol, newton_atol, line_search, max_step_reductions, petsc_options, pspg, supg, lsic,
// drag_in_tau, element_size; [[probes]] name, x.
//
// Output folder: fluid.h5/.xdmf (u, p, φ every output.interval), probes.csv, boundary.csv
// (per group: flux ∫u_n and force), solver.csv (Newton/KSP history, mass balance,
// divergence), and a phase timing table on stdout.
//
// The coupled runners reuse declare_fluid_keys / fluid_problem_from_case /
// check_fluid_boundaries so that [fluid], [boundary] and [solver] mean the same everywhere.
#pragma once

#include "core/case_file.h"
#include "core/case_schema.h"
#include "core/mesh.h"
#include "fluid_fem/fluid_problem.h"

namespace sortflow::fluid {

/// Adds runner kind "fluid" to sortflow::case_runners().
void register_fluid_case();

/// Declare [mesh], [fluid], [boundary.*], [solver] keys (not [time], [[probes]]).
void declare_fluid_keys(CaseSchema& schema);
/// The mesh the case names; `smoke` doubles the size factor (coarser).
MeshSource mesh_source_from_case(const Case& c, bool smoke);
/// Every [boundary.<g>] must be a group of the mesh and every mesh group must have a kind;
/// throws InputError naming key, value and file:line.
void check_fluid_boundaries(const Case& c, const Mesh& mesh);
/// The FluidProblem of the case (scheme from time.scheme).
FluidProblem fluid_problem_from_case(const Case& c, int dim);

}  // namespace sortflow::fluid
