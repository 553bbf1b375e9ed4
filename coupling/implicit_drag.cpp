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
  if (grain.shape.sphericity > 0.0) {  // a cluster: its own shape, seen along its slip
    in.sphericity = grain.shape.sphericity;
    in.crosswise_sphericity = grain.shape.crosswise_sphericity;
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

double grain_volume(const nscd::GrainSystem& grains, Index p) {
  if (const int k = grains.grains().shape[p]; k >= 0) return grains.shapes()[k].volume;
  const double r = grains.grains().radius[p];
  return grains.dim() == 2 ? M_PI * r * r : 4.0 / 3.0 * M_PI * r * r * r;
}

DragGrain drag_grain(const nscd::GrainSystem& grains, Index p, double inv_mass, const Vec3& slip) {
  const auto& g = grains.grains();
  const int k = g.shape[p];
  if (k < 0) return {g.radius[p], g.material[p], inv_mass};
  const nscd::ClusterShape& shape = grains.shapes()[k];
  const Vec3 d_body = g.q[p].conjugate() * (slip.squaredNorm() > 0 ? slip : Vec3(0.0, -1.0, 0.0));
  DragGrain dg{0.5 * shape.equivalent_diameter, g.material[p], inv_mass};
  dg.shape = GrainShape{shape.sphericity, shape.crosswise_sphericity(d_body)};
  return dg;
}

}  // namespace sortflow::coupling
