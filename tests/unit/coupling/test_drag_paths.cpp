// One drag path: the two-way coupled step (CoupledSolver) and the one-way coupling
// (OneWayCoupling) give the same drag force for the same grain in the same flow, in 2D and 3D,
// for a sphere and for a shaped grain (holzer_sommerfeld, C_d = 1.3): a fluid at rest in
// pressure (p ≡ 0, so no pressure force) with a uniform velocity U, the same U as a one-way
// field (buoyancy off), grains at interior points with a velocity. Both paths predict
// ṽ = v + Δt g and apply γ̃ (u/φ − ṽ) with γ̃ from ImplicitDrag; they differ only by the
// rounding of the interpolated φ ≈ 1 (tolerance 1e-13 relative). The drag is also checked
// against ImplicitDrag called directly.
#define CATCH_CONFIG_EXTERNAL_INTERFACES
#include <petscsys.h>

#include <catch2/catch.hpp>

#include <cstdio>

#include "coupling/coupled_solver.h"
#include "coupling/one_way_field.h"

using namespace sortflow;
using namespace sortflow::coupling;

namespace {

struct PetscListener : Catch::TestEventListenerBase {
  using TestEventListenerBase::TestEventListenerBase;
  void testRunStarting(Catch::TestRunInfo const&) override { PetscInitializeNoArguments(); }
  void testRunEnded(Catch::TestRunStats const&) override { PetscFinalize(); }
};

fluid::FluidProblem water_box(int dim) {
  fluid::FluidProblem p;
  p.properties.density = 1000.0;
  p.properties.viscosity = 1e-3;
  p.properties.gravity = Vec3(0, -9.81, 0);
  std::vector<std::string> groups = {"left", "right", "bottom", "top"};
  if (dim == 3) groups.insert(groups.end(), {"front", "back"});
  for (const auto& g : groups) {
    fluid::BoundaryCondition b;
    b.group = g;
    b.kind = fluid::BoundaryKind::wall;
    p.boundaries.push_back(b);
  }
  return p;
}

void add_grains(nscd::GrainSystem& grains, int dim) {
  grains.laws().add_material({"glass", 2500.0});
  grains.laws().add_material({"flake", 1400.0});
  const double z = dim == 3 ? 0.55 : 0.0;
  grains.grains().add(Vec3(0.31, 0.42, z), 1e-3, 2500.0, 0,
                      Vec3(0.0, -0.05, dim == 3 ? 0.02 : 0.0));
  grains.grains().add(Vec3(0.68, 0.27, z), 2e-3, 1400.0, 1, Vec3(0.03, 0.01, 0.0));
}

}  // namespace

CATCH_REGISTER_LISTENER(PetscListener)

TEST_CASE("the two-way and one-way paths give the same drag for the same grain and slip",
          "[drag][implicit]") {
  for (int dim : {2, 3}) {
    INFO("dim " << dim);
    Mesh mesh = make_box_mesh(dim, {2, 2, dim == 3 ? 2 : 0}, Vec3(1.0, 1.0, dim == 3 ? 1.0 : 0.0));
    const Vec3 U(0.2, 0.1, dim == 3 ? -0.05 : 0.0);
    const Vec3 g(0, -9.81, 0);
    const std::vector<GrainShape> shapes = {GrainShape{}, GrainShape{0.75, 0.6}};
    const double dt = 1e-3;
    nscd::NscdSettings ns;
    ns.n_threads = 1;

    // Two-way path (its drag-field and grain-force phases; the fluid is given: two_way = false).
    fluid::FluidSolver fluid(mesh, water_box(dim));
    fluid.set_state(std::vector<Vec3>(mesh.n_nodes(), U), std::vector<double>(mesh.n_nodes(), 0.0));
    nscd::GrainSystem grains_2(dim, ns);
    add_grains(grains_2, dim);
    CouplingSettings cs;
    cs.drag_law = "holzer_sommerfeld";
    cs.drag.multiplier = 1.3;
    cs.gravity = g;
    cs.two_way = false;
    CoupledSolver two(mesh, fluid, grains_2, cs, shapes);
    two.step(dt);

    // One-way path.
    OneWayField field(mesh, std::vector<Vec3>(mesh.n_nodes(), U));
    nscd::GrainSystem grains_1(dim, ns);
    add_grains(grains_1, dim);
    OneWaySettings os;
    os.drag_law = "holzer_sommerfeld";
    os.drag.multiplier = 1.3;
    os.density = 1000.0;
    os.viscosity = 1e-3;
    os.gravity = g;
    os.buoyancy = false;  // p ≡ 0 on the two-way side
    os.shapes = shapes;
    OneWayCoupling one(field, grains_1, os);
    one.step(dt);

    nscd::GrainSystem ref(dim, ns);
    add_grains(ref, dim);
    for (Index p = 0; p < 2; ++p) {
      INFO("grain " << p);
      REQUIRE(two.force_ids()[p] == p);
      const Vec3 f2 = two.drag_force()[p], f1 = one.drag_force()[p];
      const auto& r = ref.grains();
      const Vec3 w = U - (r.v[p] + dt * g);
      const Vec3 f = two.drag().force({r.radius[p], r.material[p], r.inv_mass[p]}, w, 1.0, dt);
      std::printf("dim %d grain %d: |F| two-way %.15e, one-way %.15e N (rel. diff %.1e)\n", dim, p,
                  f2.norm(), f1.norm(), (f2 - f1).norm() / f1.norm());
      CHECK(f1.norm() > 0.0);
      CHECK((f2 - f1).norm() <= 1e-13 * f1.norm());
      CHECK((f1 - f).norm() <= 1e-13 * f.norm());
    }
    // The shaped grain (material 1) is not a sphere on either path.
    const auto& r = ref.grains();
    const double s = (U - (r.v[1] + dt * g)).norm();
    CHECK(one.drag().coefficient({r.radius[1], 1, r.inv_mass[1]}, s, 1.0, dt) >
          one.drag().coefficient({r.radius[1], 0, r.inv_mass[1]}, s, 1.0, dt));
  }
}
