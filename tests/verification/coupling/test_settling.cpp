// Terminal settling of one sphere in a large closed box of water (two-way coupled), for
// d = 1, 3, 10 mm glass and a 10 mm POM bead: the slip speed |u/φ − v| at the end must match,
// within 1 %, the terminal speed that solves the drag law by hand,
//     (ρ_p − ρ) V g = γ(w, φ) w       (Newton's method on w, φ = the porosity at the grain),
// and the approach in time must follow the ODE m dv/dt = (ρ_p − ρ) V g − γ(v) v integrated
// here with RK4 (within 3 % at t = one relaxation time).
#include "coupling_test_util.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "coupling/coupled_solver.h"

using coupling_test::PetscListener;
CATCH_REGISTER_LISTENER(PetscListener)

using namespace sortflow;

namespace {

double hand_terminal(const coupling::DragLaw& law, double rho_p, double d, double phi) {
  coupling::DragInput in{1000.0, 1e-3, phi, d, 0.1, 1, 1};
  const double V = M_PI * d * d * d / 6, W = (rho_p - 1000.0) * V * 9.81;
  double w = 0.1;
  for (int it = 0; it < 100; ++it) {  // Newton on f(w) = γ(w) w − W, derivative by differences
    in.slip = w;
    double f = law.gamma(in) * w - W;
    in.slip = w * (1 + 1e-7);
    double df = (law.gamma(in) * w * (1 + 1e-7) - W - f) / (w * 1e-7);
    double nw = w - f / df;
    if (std::abs(nw - w) < 1e-14 * w) break;
    w = std::max(nw, 0.1 * w);
  }
  return w;
}

double ode_speed(const coupling::DragLaw& law, double rho_p, double d, double phi, double t_end) {
  coupling::DragInput in{1000.0, 1e-3, phi, d, 0.0, 1, 1};
  const double V = M_PI * d * d * d / 6, m = rho_p * V, W = (rho_p - 1000.0) * V * 9.81;
  auto acc = [&](double v) {
    in.slip = std::abs(v);
    return (W - law.gamma(in) * v) / m;
  };
  double v = 0, h = t_end / 4000;
  for (int i = 0; i < 4000; ++i) {
    double k1 = acc(v), k2 = acc(v + 0.5 * h * k1), k3 = acc(v + 0.5 * h * k2), k4 = acc(v + h * k3);
    v += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return v;
}

}  // namespace

TEST_CASE("terminal settling velocity of one sphere", "[coupling][settling]") {
  struct Run {
    const char* name;
    double d, rho;
  };
  for (Run run : {Run{"glass 1 mm", 1e-3, 2500}, Run{"glass 3 mm", 3e-3, 2500}, Run{"glass 10 mm", 1e-2, 2500},
                  Run{"POM 10 mm", 1e-2, 1410}}) {
    Mesh mesh = make_box_mesh(3, {5, 10, 5}, Vec3(0.3, 0.6, 0.3));
    fluid::FluidSolver fluid(mesh, coupling_test::water_box(3));
    nscd::NscdSettings ns;
    ns.n_threads = 1;  // one grain: no OpenMP regions
    nscd::GrainSystem grains(3, ns);
    int mat = grains.laws().add_material({"bead", run.rho});
    (void)mat;
    grains.grains().add(Vec3(0.151, 0.58, 0.149), run.d / 2, run.rho, 0);
    coupling::CouplingSettings cs;
    coupling::CoupledSolver coupled(mesh, fluid, grains, cs);
    coupled.initialize();
    auto law = coupling::drag_laws().get("dallavalle")({1.0, 1.8});

    const double w_guess = hand_terminal(*law, run.rho, run.d, 1.0);
    const double tau = w_guess / ((run.rho - 1000) / run.rho * 9.81);  // relaxation time scale
    const double dt = std::min(2e-3, tau / 20);
    const int n_tau = static_cast<int>(std::round(tau / dt));
    const int n_steps = static_cast<int>(std::ceil(5 * tau / dt));
    double v_at_tau = 0;
    auto t0 = std::chrono::steady_clock::now();
    for (int s = 1; s <= n_steps; ++s) {
      auto rep = coupled.step(dt);
      REQUIRE(rep.n_outside == 0);
      if (s == n_tau) v_at_tau = -grains.grains().v[0].y();
    }
    double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // Slip and porosity at the grain at the end.
    PointLocator loc(mesh);
    auto where = loc.locate(grains.grains().x[0]);
    auto smp = fluid.sample(where.cell, where.bary);
    const double phi = smp.phi;
    const double slip = (smp.u / phi - grains.grains().v[0]).norm();
    std::printf("%d steps of %.2e s, %.3f s per step; grad p / (rho g) = %.5f, fluid force / (rho V g) = %.5f\n", n_steps, dt, wall / n_steps,
                -smp.grad_p.y() / 9810.0, coupled.fluid_force()[0].y() / (9810.0 * M_PI * std::pow(run.d, 3) / 6));
    const double w_hand = hand_terminal(*law, run.rho, run.d, phi);
    const double v_ode = ode_speed(*law, run.rho, run.d, phi, n_tau * dt);
    const double v_end = -grains.grains().v[0].y();
    std::printf("%-12s phi %.5f  slip %.5f m/s  hand %.5f m/s  (%.2f %%)  grain v %.5f  v(tau) %.5f  ode %.5f (%.2f %%)\n",
                run.name, phi, slip, w_hand, 100 * (slip / w_hand - 1), v_end, v_at_tau, v_ode,
                100 * (v_at_tau / v_ode - 1));
    CHECK(slip == Approx(w_hand).epsilon(0.01));
    CHECK(v_at_tau == Approx(v_ode).epsilon(0.03));
  }
}
