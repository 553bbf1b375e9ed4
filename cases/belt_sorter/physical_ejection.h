// Physical ejection (docs/CASES.md §2.8): the air jets of the valve bar as one nozzle's field
// (a fluid run's jet_field.h5, docs/CASES.md §2.7) copied to every valve and switched with it,
// one-way coupled to the grains (coupling/one_way_field.h).
//
// Valve k's copy is a switched jet copy with its nozzle exit at (x_b, y_k, nozzle_z) blowing
// along `axis` (x_b the bar, y_k the valve's centre, valve_bar.h); where copies overlap the
// larger velocity wins (OneWayField). Before each step from t0 to t1 = t0 + dt, copy k is
// switched on iff valve k is open at t1 in the live timeline (the field is sampled at the end of
// the step, OneWayCoupling). The live timeline is the driving model's: each reject grain's
// window is added when the camera detects it (its opening starts at least `valves.delay` later,
// so after the step in which it was added). The step is then OneWayCoupling's: gravity,
// buoyancy in air and the implicit drag of the chosen law (`difelice` by default, or
// `holzer_sommerfeld` with the grains' shapes) in the air of the field's frame, then the NSCD
// step. Every grain feels the air: still air (u = 0) where no open copy reaches.
//
// Keys [ejection] (kind = "physical"): field (path of the jet field, required), model (the
// prediction model driving the valves, "area_scan"; not "ideal", which needs the future),
// nozzle_z (m, -0.05), axis ([0, 0, 1]), drag_law ("difelice").
#pragma once

#include <memory>
#include <string>

#include "cases/belt_sorter/valve_bar.h"
#include "contact_nscd/grain_system.h"
#include "coupling/one_way_field.h"

namespace sortflow::belt_sorter {

struct PhysicalEjectionSpec {
  std::string field;  ///< path of the jet field (HDF5 with a /jet frame)
  std::string model = "area_scan";
  double nozzle_z = -0.05;    ///< m
  Vec3 axis = Vec3(0, 0, 1);  ///< jet direction
  std::string drag_law = "difelice";
};

class PhysicalEjection {
 public:
  /// `field` with its jet frame; one switched copy per valve of `bar` at x_bar (m).
  PhysicalEjection(coupling::OneWayField field, const ValveBarSpec& bar, double x_bar,
                   const PhysicalEjectionSpec& spec, nscd::GrainSystem& sys, const Vec3& gravity);
  /// Switches each valve's copy to its state at t (s) in `timeline`.
  void switch_valves(const ValveTimeline& timeline, double t);
  /// One step of dt from t0 (s): the valves switched at t0 + dt, then the one-way step.
  void step(const ValveTimeline& timeline, double t0, double dt);
  const coupling::OneWayField& field() const { return *field_; }
  const coupling::OneWayCoupling& coupling() const { return *coupling_; }

 private:
  std::unique_ptr<coupling::OneWayField> field_;  ///< on the heap: the coupling refers to it
  std::unique_ptr<coupling::OneWayCoupling> coupling_;
};

}  // namespace sortflow::belt_sorter
