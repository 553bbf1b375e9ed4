// The jet field for the valve bar (issue 18 item 4): a fluid run with a [jet] writes, at its
// end, the field of its nozzle in the format the one-way coupling loads
// (coupling::OneWayField::load, coupling/one_way_field.h), so that a sorter case places one
// copy per valve along the bar:
//
//   <out>/jet_field.h5 (+ jet_field.xdmf for ParaView): the mesh and one step with the final
//   velocity and pressure (and k, ε, ν_T for k–ε), the XdmfFieldWriter layout; and the group
//   /jet whose attributes are the nozzle's frame (coupling::JetFrame, write_jet_frame):
//     axisymmetric     1 for a 2D x–r field (fluid.geometry = "axisymmetric"), 0 for 3D
//     origin           the centre of the exit group in the field's coordinates (m): the
//                      length-weighted mean x of the exit segment on the axis (y = 0) for an
//                      axisymmetric field, the area-weighted centroid of the exit faces in 3D
//     axis             the unit jet direction, minus the mean outward normal of the exit
//                      faces (the axisymmetric field's must be +x)
//     exit_diameter    d_eq, the exit the fluid imposed (m); nozzle_diameter: d_e (m)
//     exit_velocity    U_eq (m/s)
//     density, viscosity  the air the fluid computed with (kg/m³, Pa s)
//
// Key: output.jet_field (boolean, true): write it (only runs with a [jet]). A planar 2D run
// has no such field (a planar slot jet is not the nozzle of a valve bar): the run says so
// and writes none. The field is the last one the run computed: a steady run's converged field
// (or the last pseudo-step's if it stopped at time.end first, which the run reports).
#pragma once

#include <filesystem>
#include <vector>

#include "core/case_schema.h"
#include "core/mesh.h"
#include "coupling/one_way_field.h"
#include "fluid_fem/fluid_solver.h"
#include "fluid_fem/jet_keys.h"
#include "fluid_fem/turbulence_k_epsilon.h"

namespace sortflow::cases {

/// Declare output.jet_field.
void declare_jet_export_keys(CaseSchema& s);

/// The nozzle frame of a jet run on `mesh` (exit group of `jet`), with the exit, the air
/// and the geometry of `problem`. Throws RunError if the exit group has no facets, or an
/// axisymmetric exit is not normal to the axis.
coupling::JetFrame jet_frame(const Mesh& mesh, const fluid::FluidProblem& problem,
                             const fluid::JetSettings& jet);

/// Write <dir>/jet_field.h5 + .xdmf (the header comment) from the fluid's current state;
/// `ke`: the k–ε model if the run has one. Rank 0 only (the fluid's fields are gathered).
void export_jet_field(const std::filesystem::path& dir, const Mesh& mesh,
                      const fluid::FluidSolver& fluid, const fluid::JetSettings& jet,
                      const fluid::KEpsilon* ke);

}  // namespace sortflow::cases
