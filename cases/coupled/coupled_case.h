// The coupled runner, `case.kind = "coupled"` (issue 5 item 7): grains in a fluid from a
// case file alone — sedimentation in a closed box, a fixed or fluidised bed with a bottom
// inflow (cases/examples/sedimentation.toml, cases/examples/fluidised_bed.toml).
//
// A run: load the mesh; the fluid problem from [fluid]/[boundary]/[solver] (the same keys as
// the fluid runner, fluid_fem/fluid_keys.h), started hydrostatic p = ρ g·(x − x_top) with
// u = 0; grains of one material filled into the box grains.region_lo..region_hi on a
// jittered lattice (or by random sequential addition), colliding with the mesh boundary
// groups grains.obstacle_groups (all groups by default), inelastic with Coulomb friction;
// coupled steps (coupling::CoupledSolver, docs/MODEL.md §3.5) of time.dt until time.end
// (grains.fixed = true: a fixed packed bed, grains not advanced).
//
// Output folder: fluid.h5/.xdmf (u, p, φ) and grains.h5/.xdmf (velocity, radius, material,
// id) every output.interval; coupled.csv every step: step, t, dt, n_grains, contacts,
// substeps, warnings, newton, ksp, step_reductions, mass_balance (∫∂φ/∂t + Σ∫u_n, zero to
// solver tolerance), phi_min, n_clamped, n_outside, max_slip, v_mean_x/y/z, v_max,
// kinetic_energy, height_mean (2 × mean centre height above the lowest mesh point along −g,
// the height of the equivalent uniform bed), height_max (top of the highest grain), and per
// boundary group its volume flux and fluid force; a phase timing table on stdout.
// Keys: `sortflow check CASE --keys`.
#pragma once

namespace sortflow::cases {

/// Adds runner kind "coupled" to sortflow::case_runners().
void register_coupled_case();

}  // namespace sortflow::cases
