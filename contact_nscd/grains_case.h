// The dry-run case runner, `case.kind = "grains"` (issue 4 item 7): grains and obstacles
// advanced by GrainSystem from a case file alone (no fluid): a pile deposited in a box, grains
// carried by a belt, fed onto a vibrating plate.
//
// Keys (see `sortflow check --keys`; unit, default):
//   [grains]       dim (2 | 3, 3; must match [mesh]), gravity (m/s^2, [0, -9.81, 0])
//   [materials.<name>] density (kg/m^3, required; unused for obstacle materials)
//   [contact.<name>]   law (a name of contact_laws(), required), materials = [a, b] (the pair;
//                      omitted: the law of every pair not set), e, mu, mu_r (the law's
//                      parameters, the law's defaults when omitted)
//   [mesh]         optional: file (.geo or .msh), parameters.*, size_factor (1; --smoke: x2)
//   [obstacles.<name>] kind = mesh | plane | box, material (required);
//                      mesh: groups (mesh boundary groups); plane: point, normal;
//                      box: lo, hi, faces (the inner walls, default all);
//                      driver = none | belt | oscillation | translation (none);
//                      belt: velocity (surface velocity, m/s); oscillation: frequency (Hz),
//                      amplitude (m), direction, phase (rad, 0); translation: velocity (m/s),
//                      t_start, t_end (s)
//   [fill.<name>]  material, diameter = [min, max] (m), kind = lattice | random (lattice),
//                  lo, hi (the fill box, m), spacing (m, 0: 1.05 d_max + 2 jitter),
//                  jitter (m, 0), count (0: fill the box), velocity (m/s, 0), seed offset
//                  (case.seed + k-th fill)
//   [time]         dt (s, 1e-3: the step; sub-steps inside), end (s, 1)
//   [nscd]         the solver keys of nscd_keys.h: tol (m, 1e-6), slop (0.5), requeue (0.2),
//                  check_friction (true), overlap_correction (position), n_min (1),
//                  max_pops_per_contact (400), solver (queue | gauss_seidel), threads (1; 0:
//                  all cores), max_splits (3), alert (m, 0: auto)
//   [output]       interval (s), grains (true: grains.xdmf), contacts (false: contacts.csv,
//                  the contact network at every output time)
// --smoke: at most 250 steps.
//
// Output folder: grains.h5/.xdmf (positions, velocity, angular velocity, radius, material, id
// every output.interval), grains.csv (per step: contacts, sub-steps, pops per contact, max
// interpenetration, splits, warnings, rebuilds, kinetic energy, v_max, mean velocity, lowest
// and highest grain point along -gravity, mean contact force on each obstacle group),
// optional contacts.csv, and a phase timing table on stdout.
#pragma once

namespace sortflow::nscd {

/// Adds runner kind "grains" to sortflow::case_runners().
void register_grains_case();

}  // namespace sortflow::nscd
