#include "fluid_fem/probes.h"

#include "core/input_error.h"

namespace sortflow::fluid {

ProbeSet::ProbeSet(const Mesh& mesh, std::vector<Probe> probes) : probes_(std::move(probes)) {
  PointLocator locator(mesh);
  std::vector<std::string> errors;
  for (std::size_t i = 0; i < probes_.size(); ++i) {
    if (probes_[i].name.empty()) probes_[i].name = "probe" + std::to_string(i);
    where_.push_back(locator.locate(probes_[i].x));
    if (!where_.back().found())
      errors.push_back("probes." + std::to_string(i) + ".x: point (" +
                       std::to_string(probes_[i].x[0]) + ", " + std::to_string(probes_[i].x[1]) +
                       ", " + std::to_string(probes_[i].x[2]) + ") is outside the mesh");
  }
  if (!errors.empty()) throw InputError(errors);
}

std::vector<std::string> ProbeSet::columns(int dim) const {
  std::vector<std::string> c{"t"};
  const char* comp[] = {"_ux", "_uy", "_uz"};
  for (const auto& p : probes_) {
    for (int k = 0; k < dim; ++k) c.push_back(p.name + comp[k]);
    c.push_back(p.name + "_p");
    c.push_back(p.name + "_phi");
  }
  return c;
}

std::vector<double> ProbeSet::row(const FluidSolver& fluid, double t) const {
  std::vector<double> r{t};
  for (const auto& w : where_) {
    const PointSample s = fluid.sample(w.cell, w.bary);
    for (int k = 0; k < fluid.dim(); ++k) r.push_back(s.u[k]);
    r.push_back(s.p);
    r.push_back(s.phi);
  }
  return r;
}

}  // namespace sortflow::fluid
