// Terminal settling of one rigid cluster in a closed box of water (two-way coupled): a 9 × 3 mm
// cylinder of 7 spheres (cluster_shape.h), POM 1410 kg/m³, falling with its axis horizontal
// (the body x axis along world x, so the slip is along the body y axis: across the cylinder).
// The drag is holzer_sommerfeld with the cluster's volume-equivalent diameter d_eq, its Wadell
// sphericity ψ and the crosswise sphericity φ⊥ of its projection normal to the slip
// (coupling/implicit_drag.h drag_grain). The slip speed at the end must match the terminal
// speed that solves (ρ_p − ρ) V g = γ(w; d_eq, ψ, φ⊥, φ) w by hand (Newton on w, φ the
// porosity at the grain). Tolerance 3 %: the sphere version of this test (test_settling.cpp)
// meets 1 % on the same mesh and step rule; the cluster adds its members' spread porosity
// (its volume over 6 mm instead of one point), which moves φ at the centre by < 1e-3 on these
// 3-cm cells — the drag's φ^(1-χ) then by well under 1 % — and the issue asks for 10 %.
#include "coupling_test_util.h"

#include <cmath>
#include <cstdio>

#include "contact_nscd/cluster_shape.h"
#include "coupling/coupled_solver.h"

using coupling_test::PetscListener;
CATCH_REGISTER_LISTENER(PetscListener)

using namespace sortflow;

namespace {

double hand_terminal(const coupling::DragLaw& law, double rho_p, double volume, coupling::DragInput in) {
  const double W = (rho_p - 1000.0) * volume * 9.81;
  double w = 0.1;
  for (int it = 0; it < 100; ++it) {  // Newton on f(w) = γ(w) w − W, derivative by differences
    in.slip = w;
    const double f = law.gamma(in) * w - W;
    in.slip = w * (1 + 1e-7);
    const double df = (law.gamma(in) * w * (1 + 1e-7) - W - f) / (w * 1e-7);
    const double nw = w - f / df;
    if (std::abs(nw - w) < 1e-14 * w) break;
    w = std::max(nw, 0.1 * w);
  }
  return w;
}

}  // namespace

TEST_CASE("terminal settling velocity of a cylinder cluster (holzer_sommerfeld)", "[coupling][settling][clusters]") {
  const double rho_p = 1410.0;
  Mesh mesh = make_box_mesh(3, {5, 10, 5}, Vec3(0.3, 0.6, 0.3));
  fluid::FluidSolver fluid(mesh, coupling_test::water_box(3));
  nscd::NscdSettings ns;
  ns.n_threads = 1;
  nscd::GrainSystem grains(3, ns);
  grains.laws().add_material({"pom", rho_p});
  const int shape = grains.add_shape(nscd::make_cluster_shape("cyl", nscd::cylinder_members(9e-3, 3e-3, 7)));
  grains.add_cluster(Vec3(0.151, 0.58, 0.149), Eigen::Quaterniond::Identity(), shape, rho_p, 0);
  const nscd::ClusterShape& s = grains.shapes()[shape];
  coupling::CouplingSettings cs;
  cs.drag_law = "holzer_sommerfeld";
  coupling::CoupledSolver coupled(mesh, fluid, grains, cs);
  coupled.initialize();
  auto law = coupling::drag_laws().get("holzer_sommerfeld")({1.0, 1.8});
  const double psi = s.sphericity, phi_cross = s.crosswise_sphericity(Vec3(0, 1, 0));
  coupling::DragInput in{1000.0, 1e-3, 1.0, s.equivalent_diameter, 0.1, psi, phi_cross};

  const double w_guess = hand_terminal(*law, rho_p, s.volume, in);
  const double tau = w_guess / ((rho_p - 1000) / rho_p * 9.81);
  const double dt = std::min(2e-3, tau / 20);
  const int n_steps = static_cast<int>(std::ceil(5 * tau / dt));
  for (int k = 1; k <= n_steps; ++k) REQUIRE(coupled.step(dt).n_outside == 0);
  // The orientation is kept: no torque acts (drag at the centre, no contact).
  CHECK(grains.grains().q[0].angularDistance(Eigen::Quaterniond::Identity()) < 1e-12);
  PointLocator loc(mesh);
  const auto where = loc.locate(grains.grains().x[0]);
  const auto smp = fluid.sample(where.cell, where.bary);
  in.porosity = smp.phi;
  const double slip = (smp.u / smp.phi - grains.grains().v[0]).norm();
  const double w_hand = hand_terminal(*law, rho_p, s.volume, in);
  std::printf("cylinder 9 x 3 mm (7 spheres): V %.4e m3, d_eq %.4f mm, psi %.4f, phi_cross %.4f, phi %.5f: "
              "slip %.5f m/s, hand %.5f m/s (%.2f %%)\n",
              s.volume, 1e3 * s.equivalent_diameter, psi, phi_cross, smp.phi, slip, w_hand, 100 * (slip / w_hand - 1));
  CHECK(slip == Approx(w_hand).epsilon(0.03));
}
