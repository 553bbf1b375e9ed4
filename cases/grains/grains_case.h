// The dry-run case runner, `case.kind = "grains"`: grains and obstacles
// advanced by GrainSystem from a case file alone (no fluid): a pile deposited in a box, grains
// carried by a belt, fed onto a vibrating plate.
//
// Keys (see `sortflow check --keys`; unit, default):
//   [grains]       dim (2 | 3, 3; must match [mesh]), gravity (m/s^2, [0, -9.81, 0])
//   [mesh]         optional: file (.geo or .msh), parameters.*, size_factor (core/case_mesh.h)
//   [materials.*], [contact.*], [obstacles.*] with their drivers, [fill.*]: the grain scene
//                  (contact_nscd/grain_scene.h)
//   [time]         dt (s, 1e-3: the step; sub-steps inside), end (s, 1)
//   [nscd]         the solver keys of contact_nscd/nscd_keys.h with the dry-run defaults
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

namespace sortflow::cases {

/// Adds runner kind "grains" to sortflow::case_runners().
void register_grains_case();

}  // namespace sortflow::cases
