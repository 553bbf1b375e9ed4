// The [coupling] keys of a case file, declared and read in one place for the runners that
// couple grains and fluid (the coupled and jig runners):
//   drag_law           a name of drag_laws() ("dallavalle"; docs/MODEL.md §3.2)
//   drag_multiplier    C_d (> 0, 1)
//   beta               dallavalle voidage exponent β ([0, 10], 1.8)
//   porosity_floor     lowest φ passed to the fluid ([0.05, 0.95], 0.3)
//   sphere_equivalent  2D only: convert the disk solid fraction to the sphere one (false)
//
// The [one_way] keys: grains in a given air field that they do not change (OneWayField,
// OneWayCoupling, one_way_field.h), for a runner of dry grains (the grains runner: the field's
// drag, gravity and buoyancy replace its gravity-only step). Without one_way.field nothing
// changes. The other keys have no schema default (they exist only with a field); when absent:
//   field            an HDF5 field file (jet_field.h5 of a fluid run with a [jet], or any
//                    fluid.h5), relative to the case file
//   step             its output step (−1, the last)
//   drag_law         a name of drag_laws() ("dallavalle"); drag_multiplier C_d (1); beta (1.8)
//   density          the air's ρ (kg/m³; the field's /jet frame, else 1.225)
//   viscosity        the air's μ (Pa s; the field's /jet frame, else 1.79e-5)
//   buoyancy         add −ρ V g (true)
// [[one_way.copies]], each a copy of the field (none: the field as it is, always on):
//   origin           a jet copy's nozzle exit centre (m; with axis), else a translation offset
//   axis             the jet copy's direction (any length > 0; needs the field's /jet frame)
//   on, off          its on-intervals [on_i, off_i) (s; equal lengths, on_i <= off_i; none:
//                    always on)
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "core/case_file.h"
#include "core/case_schema.h"
#include "coupling/coupled_solver.h"
#include "coupling/one_way_field.h"

namespace sortflow::coupling {

/// Declare [coupling]; `two_d_keys`: also sphere_equivalent (runners that run in 2D).
void declare_coupling_keys(CaseSchema& s, bool two_d_keys);
/// The settings of the [coupling] keys declared with the same `two_d_keys`; gravity from
/// the fluid (m/s²).
CouplingSettings coupling_settings(const Case& c, const Vec3& gravity, bool two_d_keys);

/// Declare [one_way] and [[one_way.copies]].
void declare_one_way_keys(CaseSchema& s);

/// A field and the coupling of a runner's grains to it (the field outlives the coupling).
struct OneWayRun {
  OneWayRun(OneWayField f, nscd::GrainSystem& grains, OneWaySettings settings)
      : field(std::move(f)), coupling(field, grains, std::move(settings)) {}
  OneWayField field;
  OneWayCoupling coupling;
};

/// The field of one_way.field with its copies, or none without it; throws InputError naming
/// the key, value and file:line on a bad value (the file, a copy for the grains' dimension
/// `dim`: jet copies need the file's /jet frame and 3D grains, translation copies the field's
/// dimension; on/off lengths and order).
std::optional<OneWayField> one_way_field_from_case(const Case& c, int dim);
/// The run of the case's [one_way] on `grains` with `gravity`, or nullptr without one_way.field.
std::unique_ptr<OneWayRun> one_way_from_case(const Case& c, nscd::GrainSystem& grains, const Vec3& gravity);
/// One line for the run's banner: the file, the copies, the air and the drag law.
std::string describe(const OneWayRun& run, const Case& c);

}  // namespace sortflow::coupling
