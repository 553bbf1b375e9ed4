#include "coupling/implicit_drag.h"

#include <algorithm>

namespace sortflow::coupling {

ImplicitDrag::ImplicitDrag(ImplicitDragSettings settings)
    : settings_(std::move(settings)), law_(drag_laws().get(settings_.law)(settings_.drag)) {}

double ImplicitDrag::law_gamma(const DragGrain& grain, double slip, double phi) const {
  DragInput in;
  in.density = settings_.density;
  in.viscosity = settings_.viscosity;
  in.porosity = std::max(phi, settings_.porosity_floor);
  in.diameter = 2.0 * grain.radius;
  in.slip = slip;
  if (grain.material >= 0 && grain.material < static_cast<int>(settings_.shapes.size())) {
    in.sphericity = settings_.shapes[grain.material].sphericity;
    in.crosswise_sphericity = settings_.shapes[grain.material].crosswise_sphericity;
  }
  double gamma = law_->gamma(in);
  if (settings_.dim == 2)
    gamma *= 3.0 / (4.0 * grain.radius);  // sphere drag per unit disk thickness
  return gamma;
}

double ImplicitDrag::coefficient(const DragGrain& grain, double slip_free, double phi,
                                 double dt) const {
  const double im = grain.inv_mass;
  double gamma = law_gamma(grain, slip_free, phi);
  for (int it = 1; it < n_passes; ++it)
    gamma = law_gamma(grain, slip_free / (1.0 + gamma * dt * im), phi);
  return gamma / (1.0 + gamma * dt * im);
}

}  // namespace sortflow::coupling
