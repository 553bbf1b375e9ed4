// The [turbulence] section of a case file for the k–ε model (turbulence_k_epsilon.h), declared
// and read in one place, in the style of fluid_keys.h:
//   [turbulence] intensity, length_scale, reference_velocity, inflow_k, inflow_epsilon
//   (inflow data, every inflow group), ambient_k, ambient_epsilon, sustain_ambient,
//   pope_correction, pope_c3, pope_chi_max, wall = "zero_flux", bound_fraction,
//   local_time_scale, steady_tolerance, picard_iterations, petsc_options.
// The condition of each physical group follows its [boundary.<group>] kind: inflow → inflow
// (Dirichlet k, ε), wall → wall (zero flux), slip → symmetry (zero flux), pressure → open
// (zero diffusive flux, ambient values where the flow enters). Units, defaults and ranges:
// `sortflow check CASE --keys`; the model: docs/MODEL.md §1.3.1.
#pragma once

#include "core/case_file.h"
#include "core/case_schema.h"
#include "fluid_fem/turbulence_k_epsilon.h"

namespace sortflow::fluid {

/// What a runner needs to drive the model: its options and the steady/Picard controls.
struct KEpsilonSettings {
  KEpsilonOptions options;
  /// Steady runs: stop when the relative nodal change of k and ε per pseudo-step is below this.
  double steady_tolerance = 1e-6;
  /// Re-linearisations of k, ε per (pseudo-)time step (1: linearised implicit Euler).
  int picard_iterations = 1;
};

/// Declare the [turbulence] keys of the k–ε model.
void declare_k_epsilon_keys(CaseSchema& schema);
/// The k–ε settings of a validated case: fluid.density / fluid.viscosity, the [turbulence]
/// keys and one condition per [boundary.<group>]. `axisymmetric` comes from the fluid's own
/// key. Throws InputError naming key, value and file:line (e.g. an inflow group without
/// turbulence.length_scale).
KEpsilonSettings read_k_epsilon_options(const Case& c, bool axisymmetric);

}  // namespace sortflow::fluid
