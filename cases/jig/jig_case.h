// The water-jig case runner, `case.kind = "jig"` (docs/CASES.md §1): a binary bed of beads in a
// tank of water pulsed through the bottom grid, stratifying by density over the cycles.
//
// A run: load the tank mesh; build the fluid problem from [fluid]/[boundary]/[solver] (the
// jig's bottom inflow u_b(t) is set by [jig] inflow_law, stroke h and period T:
// "sine" u_b = (h π/T) sin(2π t/T)); get the initial pile (deposited once per PileSpec and
// cached in jig.pile_dir, so every variant of a sweep starts from the same bed; spheres, or
// rigid clusters for a material with shapes, jig_pile.h); coupled
// steps (coupling::CoupledSolver) for jig.cycles periods; metrics (jig_metrics.h):
//   layers.csv          after each cycle (end of settling, t = kT): cycle, t, layer_bottom,
//                       layer_top, x_L, x_L_mass, n_L, n_H
//   jig_timeseries.csv  every jig.sample_every steps: t, rho_sup, rho_int, rho_ext, ratio,
//                       ke_light, ke_heavy, n_grains, contacts, substeps, newton, ksp, phi_min
//   speed_map.csv       the time-averaged smoothed horizontal speed map per species
//   metrics.csv         r = time-integrated ρ_int/ρ_ext from jig.ratio_start, final ρ̄_sup,
//                       cycles, grains, wall time (read by `sortflow sweep` for its summary)
//   fluid.xdmf/.h5, grains.xdmf/.h5 every output.interval, pearson with jig.measured_profile.
// Keys: `sortflow check CASE --keys`.
#pragma once

namespace sortflow::jig {

/// Adds runner kind "jig" to sortflow::case_runners().
void register_jig_case();

}  // namespace sortflow::jig
