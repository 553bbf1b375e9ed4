// Mass conservation with a moving grain phase: a jig-like box (pulsed bottom inflow,
// pressure top, walls) with a porosity field φ(x, t) that changes every step. The
// continuity equation tested with q = 1 gives ∫ ∂φ/∂t dΩ + Σ_Γ ∫ u_n dΓ = 0, which must hold to
// solver tolerance at every step, for full Newton convergence and for one Newton step per
// time step (the q = 1 row is linear), in 2D and 3D.
#include <cmath>
#include <cstdio>

#include "tests/verification/fluid_fem/fluid_test_util.h"

using namespace fluid_test;
using sortflow::Index;
using sortflow::Vec3;

namespace {

void mass_run(int dim, bool one_step) {
  const sortflow::Mesh mesh = dim == 2
                                  ? sortflow::make_box_mesh(2, {12, 14, 1}, Vec3(0.33, 0.35, 0))
                                  : sortflow::make_box_mesh(3, {6, 7, 6}, Vec3(0.33, 0.35, 0.33));
  FluidProblem pb;
  pb.properties.density = 1000.0;
  pb.properties.viscosity = 1e-3;
  pb.properties.gravity = Vec3(0, -9.81, 0);
  pb.newton.one_step = one_step;
  pb.newton.rtol = 1e-10;
  pb.newton.atol = 1e-12;
  for (const auto& g : box_groups(dim)) {
    if (g == "bottom")
      pb.boundaries.push_back(inflow("bottom", "0.07*pi/0.776*sin(2*pi*t/0.776)", 100.0));
    else if (g == "top")
      pb.boundaries.push_back(pressure("top", "0"));
    else
      pb.boundaries.push_back(wall(g, 600.0));
  }
  FluidSolver s(mesh, pb);
  auto phi_at = [](const Vec3& x, double t) {
    return 0.75 +
           0.15 * std::sin(8 * x[0] + 30 * t) * std::cos(6 * x[1] - 20 * t) * std::cos(5 * x[2]);
  };
  const double dt = 5e-3;
  std::vector<double> phi(mesh.n_nodes()), phi_old(mesh.n_nodes());
  for (std::size_t i = 0; i < phi.size(); ++i)
    phi_old[i] = phi_at(mesh.node(static_cast<Index>(i)), 0);
  double worst = 0.0, scale = 0.0;
  for (int k = 1; k <= 10; ++k) {
    for (std::size_t i = 0; i < phi.size(); ++i)
      phi[i] = phi_at(mesh.node(static_cast<Index>(i)), k * dt);
    s.set_porosity(phi, phi_old);
    s.step(dt);
    double phidot = 0.0;
    const auto& V = mesh.nodal_volume();
    for (std::size_t i = 0; i < phi.size(); ++i) phidot += V[i] * (phi[i] - phi_old[i]) / dt;
    double flux = 0.0, fmax = 0.0;
    for (const auto& b : s.boundary_fluxes()) {
      flux += b.flux;
      fmax = std::max(fmax, std::abs(b.flux));
    }
    const double balance = phidot + flux;
    scale = std::max({scale, fmax, std::abs(phidot)});
    worst = std::max(worst, std::abs(balance));
    CHECK(std::abs(s.mass_balance() - balance) <= 1e-14 + 1e-12 * std::abs(phidot));
    phi_old = phi;
  }
  if (rank() == 0)
    std::printf(
        "mass balance %dD (%s): max_steps |int dphi/dt + sum flux| = %.2e (fluxes ~ %.2e), "
        "divergence L2 = %.2e\n",
        dim, one_step ? "one Newton step per step" : "Newton converged", worst, scale,
        s.divergence_l2());
  CHECK(worst <= 1e-9 * scale);
}

}  // namespace

TEST_CASE("mass conservation with time-dependent porosity", "[verification][mass]") {
  mass_run(2, false);
  mass_run(2, true);
  mass_run(3, false);
  mass_run(3, true);
}
