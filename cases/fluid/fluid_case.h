// The fluid-only case runner, `case.kind = "fluid"`: a complete `sortflow run` from a case
// file with a mesh, boundary kinds per physical group, fluid properties, time stepping,
// solver options, probes and output (no grains; φ ≡ 1).
//
// Keys (see `sortflow check --keys`): the fluid's sections of fluid_fem/fluid_keys.h
// ([mesh], [fluid], [boundary.<group>], [solver], [[probes]]) and [time] dt / end /
// scheme = backward_euler | bdf2 | steady / steady_tolerance.
//
// Output folder: fluid.h5/.xdmf (u, p, φ every output.interval), probes.csv, boundary.csv
// (per group: flux ∫u_n and force), solver.csv (Newton/KSP history, mass balance,
// divergence), and a phase timing table on stdout.
#pragma once

namespace sortflow::cases {

/// Adds runner kind "fluid" to sortflow::case_runners().
void register_fluid_case();

}  // namespace sortflow::cases
