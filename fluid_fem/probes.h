// Probes: u, p and φ at fixed points, one CSV row per step (columns t, then per probe
// <name>_ux, _uy, [_uz], _p, _phi). Points are located once with core/PointLocator.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/output.h"
#include "core/point_locator.h"
#include "fluid_fem/fluid_solver.h"

namespace sortflow::fluid {

struct Probe {
  std::string name;
  Vec3 x = Vec3::Zero();
};

class ProbeSet {
 public:
  /// Throws InputError (naming the probe) if a point lies outside the mesh.
  ProbeSet(const Mesh& mesh, std::vector<Probe> probes);
  std::size_t size() const { return probes_.size(); }
  std::vector<std::string> columns(int dim) const;
  /// One row: t and the sampled values.
  std::vector<double> row(const FluidSolver& fluid, double t) const;
  const PointLocation& location(std::size_t i) const { return where_[i]; }

 private:
  std::vector<Probe> probes_;
  std::vector<PointLocation> where_;
};

}  // namespace sortflow::fluid
