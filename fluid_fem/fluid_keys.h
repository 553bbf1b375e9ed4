// The fluid's sections of a case file, declared and read in one place for every runner with
// a fluid (the fluid, coupled and jig runners: cases/), so that [fluid], [boundary] and
// [solver] mean the same everywhere:
//   [mesh] file / parameters / size_factor (core/case_mesh.h);
//   [fluid] density / viscosity / gravity / initial_velocity / initial_pressure / geometry
//   (planar | axisymmetric) / turbulence (none | uniform | k_epsilon) / eddy_viscosity (uniform);
//   [boundary.<group>] kind = wall | slip | inflow | pressure and per kind penalty,
//   normal_penalty, penalty_form (wall: paper | isotropic), symmetric, velocity (wall), normal_velocity / normal_velocity_table /
//   tangential_velocity (inflow), pressure (pressure);
//   [solver] newton = converged | one_step, newton_max_iterations, newton_rtol, newton_atol,
//   line_search, max_step_reductions, petsc_options, pspg, supg, lsic, drag_in_tau,
//   element_size;
//   [[probes]] name, x (declare_probe_keys).
// Units, defaults and ranges: `sortflow check CASE --keys`; the model: docs/MODEL.md §1.
#pragma once

#include <vector>

#include "core/case_file.h"
#include "core/case_schema.h"
#include "core/mesh.h"
#include "fluid_fem/fluid_problem.h"
#include "fluid_fem/fluid_solver.h"
#include "fluid_fem/probes.h"

namespace sortflow::fluid {

/// Declare [mesh], [fluid], [boundary.*], [solver] keys (not [time], [[probes]]).
void declare_fluid_keys(CaseSchema& schema);
/// Every [boundary.<g>] must be a group of the mesh and every mesh group must have a kind;
/// throws InputError naming key, value and file:line.
void check_fluid_boundaries(const Case& c, const Mesh& mesh);
/// The FluidProblem of the case (scheme from time.scheme).
FluidProblem fluid_problem_from_case(const Case& c, int dim);
/// What a runner does not drive, refused with the key (InputError): geometry "axisymmetric"
/// unless `axisymmetric`, turbulence "k_epsilon" unless `k_epsilon` (the transport is run by
/// the fluid runner). `runner` names the case kind in the message.
void refuse_fluid_options(const Case& c, const std::string& runner, bool axisymmetric, bool k_epsilon);
/// Declare [[probes]]: x (m, required), name.
void declare_probe_keys(CaseSchema& schema);
/// The [[probes]] of the case.
std::vector<Probe> probes_from_case(const Case& c);
/// u, p at t = 0 from fluid.initial_velocity / fluid.initial_pressure.
void set_initial_state(const Case& c, const Mesh& mesh, FluidSolver& fluid);

}  // namespace sortflow::fluid
