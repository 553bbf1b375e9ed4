// Conservation inside a coupled run (docs/MODEL.md §3.1, §3.4, §1): 40 glass beads of 3 mm with
// random initial velocities (so φ changes quickly, ∂φ/∂t ≠ 0) in a 6 × 8 × 6 cm box of
// water, walls on five sides and an open top (pressure), 20 coupled steps of 2 ms. After
// every step:
//  * volume: Σ_i V_i (1 − φ_i) = Σ_p V_p to 1e-12 relative (floor 0.05: nothing clamped);
//  * momentum exchange: Σ_i V_i f_i (CoupledSolver::reaction_density) = −Σ_p F_drag,p to
//    1e-12 relative to Σ_p |F_drag,p|;
//  * fluid mass balance: FluidSolver::mass_balance() = ∫∂φ/∂t dΩ + Σ_groups ∫u_n dΓ = 0 to
//    1e-9 of the gross rate R = Σ_i V_i |φ_i^{n+1} − φ_i^n| / Δt (the continuity equation
//    tested with q = 1 is linear in u and free of stabilisation, so a direct solve meets it
//    to round-off); the flux out of the open top must vanish to the same tolerance, since
//    the grains only displace water inside the box (∫∂φ/∂t = 0 while no grain leaves).
#include "coupling_test_util.h"

#include <cmath>
#include <cstdio>
#include <random>

#include "contact_nscd/grain_fill.h"
#include "coupling/coupled_solver.h"

using coupling_test::PetscListener;
CATCH_REGISTER_LISTENER(PetscListener)

using namespace sortflow;

TEST_CASE("grain volume, momentum exchange and fluid mass are conserved in a coupled run", "[coupling][conservation]") {
  Mesh mesh = make_box_mesh(3, {6, 8, 6}, Vec3(0.06, 0.08, 0.06));
  fluid::FluidProblem pb = coupling_test::water_box(3);
  for (auto& b : pb.boundaries)
    if (b.group == "top") b.kind = fluid::BoundaryKind::pressure;
  fluid::FluidSolver fluid(mesh, pb);
  nscd::NscdSettings ns;
  ns.n_threads = 1;
  nscd::GrainSystem grains(3, ns);
  const int glass = grains.laws().add_material({"glass", 2500.0});
  const int wall = grains.laws().add_material({"wall", 1.0});
  grains.laws().set(glass, glass, nscd::PairLaw{0.0, 0.3, 0.0});
  grains.laws().set(glass, wall, nscd::PairLaw{0.0, 0.3, 0.0});
  const int box = grains.obstacles().add_group("box", wall);
  grains.obstacles().add_box_container(Vec3::Zero(), Vec3(0.06, 0.08, 0.06), {"-x", "+x", "-y", "+y", "-z", "+z"}, box);
  nscd::FillSpec fs;
  fs.lo = Vec3(0.004, 0.02, 0.004);
  fs.hi = Vec3(0.056, 0.07, 0.056);
  fs.r_min = fs.r_max = 1.5e-3;
  fs.n_max = 40;
  fs.seed = 5;
  const auto filled = nscd::random_fill(fs);
  REQUIRE(filled.x.size() == 40);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> uv(-0.3, 0.3);
  double total = 0;
  for (std::size_t i = 0; i < filled.x.size(); ++i) {
    grains.grains().add(filled.x[i], filled.radius[i], 2500.0, glass, Vec3(uv(rng), uv(rng), uv(rng)));
    total += 4.0 / 3.0 * M_PI * std::pow(filled.radius[i], 3);
  }
  coupling::CouplingSettings cs;
  cs.porosity_floor = 0.05;
  coupling::CoupledSolver coupled(mesh, fluid, grains, cs);
  coupled.initialize();
  const double dt = 2e-3;
  const auto& Vi = mesh.nodal_volume();
  std::vector<double> phi_prev = coupled.porosity();
  double worst_vol = 0, worst_mom = 0, worst_mass = 0, worst_top = 0, min_rate = 1e300;
  for (int s = 1; s <= 20; ++s) {
    const auto rep = coupled.step(dt);
    REQUIRE(rep.n_clamped == 0);
    REQUIRE(rep.n_outside == 0);
    const auto& phi = coupled.porosity();
    double solid = 0, rate = 0;
    for (std::size_t i = 0; i < phi.size(); ++i) {
      solid += Vi[i] * (1 - phi[i]);
      rate += Vi[i] * std::abs(phi[i] - phi_prev[i]) / dt;
    }
    phi_prev = phi;
    Vec3 fluid_side = Vec3::Zero(), grain_side = Vec3::Zero();
    double scale = 0;
    const auto& f = coupled.reaction_density();
    for (std::size_t i = 0; i < f.size(); ++i) fluid_side += Vi[i] * f[i];
    for (const auto& F : coupled.drag_force()) {
      grain_side += F;
      scale += F.norm();
    }
    double top = 0;
    for (const auto& b : fluid.boundary_fluxes())
      if (b.group == "top") top = b.flux;
    const double mass = fluid.mass_balance();
    worst_vol = std::max(worst_vol, std::abs(solid - total) / total);
    worst_mom = std::max(worst_mom, (fluid_side + grain_side).norm() / scale);
    if (s > 1) {  // step 1: φ⁰ = φ¹ (no displacement yet)
      worst_mass = std::max(worst_mass, std::abs(mass) / rate);
      worst_top = std::max(worst_top, std::abs(top) / rate);
      min_rate = std::min(min_rate, rate);
    }
    if (s % 5 == 0)
      std::printf("step %2d: |solid - V|/V %.2e  |sum f V + sum F|/sum|F| %.2e  sum|F| %.3e N  mass balance %.2e  "
                  "top flux %.2e  gross dphi/dt rate %.3e m^3/s\n",
                  s, std::abs(solid - total) / total, (fluid_side + grain_side).norm() / scale, scale, mass, top, rate);
  }
  std::printf("worst: volume %.2e, momentum %.2e, mass balance / rate %.2e, top flux / rate %.2e (min rate %.3e)\n",
              worst_vol, worst_mom, worst_mass, worst_top, min_rate);
  CHECK(min_rate > 1e-3 * total / dt);  // ∂φ/∂t exercised: > 0.1 % of the grain volume per step
  CHECK(worst_vol < 1e-12);
  CHECK(worst_mom < 1e-12);
  CHECK(worst_mass < 1e-9);
  CHECK(worst_top < 1e-9);
}
