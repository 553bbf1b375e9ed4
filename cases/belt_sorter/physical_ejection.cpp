#include "cases/belt_sorter/physical_ejection.h"

namespace sortflow::belt_sorter {

PhysicalEjection::PhysicalEjection(coupling::OneWayField field, const ValveBarSpec& bar,
                                   double x_bar, const PhysicalEjectionSpec& spec,
                                   nscd::GrainSystem& sys, const Vec3& gravity)
    : field_(std::make_unique<coupling::OneWayField>(std::move(field))) {
  for (int k = 0; k < bar.count; ++k)
    field_->add_switched_copy(Vec3(x_bar, bar.centre(k), spec.nozzle_z), spec.axis, false);
  coupling::OneWaySettings s;
  s.drag_law = spec.drag_law;
  if (const auto& f = field_->jet_frame()) {
    if (f->density > 0) s.density = f->density;
    if (f->viscosity > 0) s.viscosity = f->viscosity;
  }
  s.gravity = gravity;
  coupling_ = std::make_unique<coupling::OneWayCoupling>(*field_, sys, std::move(s));
}

void PhysicalEjection::switch_valves(const ValveTimeline& timeline, double t) {
  for (int k = 0; k < timeline.n_valves() && k < field_->n_copies(); ++k)
    field_->switch_copy(k, timeline.open_during(k, t, t));
}

void PhysicalEjection::step(const ValveTimeline& timeline, double t0, double dt) {
  switch_valves(timeline, t0 + dt);
  coupling_->set_time(t0);
  coupling_->step(dt);
}

}  // namespace sortflow::belt_sorter
