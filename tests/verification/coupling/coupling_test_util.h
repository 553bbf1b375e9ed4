// Shared set-up of the coupling verification tests: PETSc start-up (a Catch2 listener) and
// a closed box of water with walls on every side. Include in one .cpp per executable.
#pragma once

#define CATCH_CONFIG_EXTERNAL_INTERFACES
#include <petscsys.h>

#include <catch2/catch.hpp>

#include "core/mesh.h"
#include "fluid_fem/fluid_problem.h"

namespace coupling_test {

struct PetscListener : Catch::TestEventListenerBase {
  using TestEventListenerBase::TestEventListenerBase;
  void testRunStarting(Catch::TestRunInfo const&) override { PetscInitializeNoArguments(); }
  void testRunEnded(Catch::TestRunStats const&) override { PetscFinalize(); }
};

inline sortflow::fluid::FluidProblem water_box(int dim, double C = 100.0) {
  using namespace sortflow::fluid;
  FluidProblem p;
  p.properties.density = 1000.0;
  p.properties.viscosity = 1e-3;
  p.properties.gravity = sortflow::Vec3(0, -9.81, 0);
  std::vector<std::string> groups = {"left", "right", "bottom", "top"};
  if (dim == 3) groups.insert(groups.end(), {"front", "back"});
  for (const auto& g : groups) {
    BoundaryCondition b;
    b.group = g;
    b.kind = BoundaryKind::wall;
    b.penalty = C;
    p.boundaries.push_back(b);
  }
  p.newton.one_step = true;
  return p;
}

}  // namespace coupling_test
