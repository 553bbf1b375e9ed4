// Taylor test of the Newton Jacobian: for a state x and direction v,
//   e(ε) = ‖R(x + εv) − R(x) − ε J(x) v‖ = O(ε²)
// so the observed slope log e(ε)/log ε must be 2 (± 0.1). Done on the assembled global
// system (cells + every boundary kind: wall with wall velocity and the symmetric term,
// slip, inflow, pressure), with non-uniform φ and ∂φ/∂t, a drag field γ (also in τ) and a
// volume force, in the low-cell-Reynolds branch of τ_c (ν large) and the high one; and with
// uniform φ and no drag, where the cells take the closed-form kernel cell_kernel_uniform.
#include <cmath>
#include <cstdio>
#include <random>

#include "tests/verification/fluid_fem/fluid_test_util.h"

using namespace fluid_test;
using sortflow::Vec3;

namespace {

double taylor_slope(int dim, double mu, bool drag, const char* label, bool uniform_phi = false) {
  const sortflow::Mesh mesh =
      sortflow::make_box_mesh(dim, {5, 4, dim == 3 ? 3 : 1}, Vec3(1.0, 0.8, 0.6));
  FluidProblem pb;
  pb.properties.density = 1.3;
  pb.properties.viscosity = mu;
  pb.properties.gravity = Vec3(0.3, -9.81, dim == 3 ? 0.2 : 0.0);
  pb.stabilisation.drag_in_tau = drag;
  BoundaryCondition w = wall("bottom", 30.0, {expr("0.4"), expr("0"), expr("0.1*x")});
  w.symmetric = true;
  w.normal_penalty = 50.0;
  pb.boundaries.push_back(w);
  pb.boundaries.push_back(slip("top", 20.0));
  pb.boundaries.push_back(inflow("left", "0.8+0.2*y", 40.0));
  pb.boundaries.back().tangential_velocity = {expr("0"), expr("0.3"), expr("0.1")};
  pb.boundaries.push_back(pressure("right", "0.5*y"));
  if (dim == 3) {
    pb.boundaries.push_back(wall("front", 10.0));
    pb.boundaries.push_back(slip("back"));
  }
  FluidSolver s(mesh, pb);
  const std::size_t n = mesh.n_nodes();
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::vector<double> phi(n), phi_old(n), gamma(n);
  std::vector<Vec3> f(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& x = mesh.node(static_cast<sortflow::Index>(i));
    phi[i] = uniform_phi ? 0.8 : 0.7 + 0.2 * std::sin(3 * x[0] + 2 * x[1]) + 0.05 * U(gen);
    phi_old[i] = phi[i] + 0.02 * U(gen);
    gamma[i] = drag ? 50.0 * (1.0 + 0.5 * U(gen)) : 0.0;
    f[i] = Vec3(U(gen), U(gen), dim == 3 ? U(gen) : 0.0);
  }
  s.set_porosity(phi, phi_old);
  s.set_drag_coefficient(gamma);
  s.set_volume_force(f);
  // state: a mean flow to the right (positive outflow, |u_f| > 0) plus noise
  std::vector<double> x0(n * (dim + 1)), v(x0.size());
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k <= dim; ++k) {
      const double base = k == 0 ? 1.0 : (k == dim ? 2.0 : 0.2);
      x0[i * (dim + 1) + k] = base + 0.3 * U(gen);
      v[i * (dim + 1) + k] = U(gen);
    }
  const double dt = 0.01;
  s.set_raw_state(x0);
  const std::vector<double> R0 = s.residual(dt);
  const std::vector<double> Jv = s.jacobian_times(v);
  std::vector<double> eps, err;
  for (double e = 1e-2; e > 1e-5; e /= 4) {
    std::vector<double> x(x0);
    for (std::size_t i = 0; i < x.size(); ++i) x[i] += e * v[i];
    s.set_raw_state(x);
    const std::vector<double> R = s.residual(dt);
    double sum = 0.0;
    for (std::size_t i = 0; i < R.size(); ++i) {
      const double d = R[i] - R0[i] - e * Jv[i];
      sum += d * d;
    }
    eps.push_back(e);
    err.push_back(std::sqrt(sum));
  }
  if (rank() == 0) {
    std::printf("Taylor test %dD %s (mu = %g, drag %s, phi %s)\n  %10s %12s %6s\n", dim, label,
                mu, drag ? "on, in tau" : "off", uniform_phi ? "uniform" : "non-uniform", "eps",
                "error", "slope");
    for (std::size_t i = 0; i < eps.size(); ++i) {
      if (i == 0)
        std::printf("  %10.3e %12.4e %6s\n", eps[i], err[i], "-");
      else
        std::printf("  %10.3e %12.4e %6.2f\n", eps[i], err[i],
                    std::log(err[i - 1] / err[i]) / std::log(eps[i - 1] / eps[i]));
    }
    std::fflush(stdout);
  }
  const std::size_t k = eps.size() - 1;
  return std::log(err[k - 1] / err[k]) / std::log(eps[k - 1] / eps[k]);
}

}  // namespace

TEST_CASE("Taylor test 2D", "[verification][taylor]") {
  CHECK(std::abs(taylor_slope(2, 0.5, false, "low Re_h") - 2.0) <= 0.1);
  CHECK(std::abs(taylor_slope(2, 0.5, true, "low Re_h") - 2.0) <= 0.1);
  CHECK(std::abs(taylor_slope(2, 1e-4, true, "high Re_h") - 2.0) <= 0.1);
}

TEST_CASE("Taylor test 3D", "[verification][taylor]") {
  CHECK(std::abs(taylor_slope(3, 0.5, false, "low Re_h") - 2.0) <= 0.1);
  CHECK(std::abs(taylor_slope(3, 0.5, true, "low Re_h") - 2.0) <= 0.1);
  CHECK(std::abs(taylor_slope(3, 1e-4, true, "high Re_h") - 2.0) <= 0.1);
}

// Uniform φ and no drag: the cells take the closed-form kernel (cell_kernel_uniform).
TEST_CASE("Taylor test uniform phi", "[verification][taylor]") {
  for (int dim : {2, 3}) {
    CHECK(std::abs(taylor_slope(dim, 0.5, false, "low Re_h", true) - 2.0) <= 0.1);
    CHECK(std::abs(taylor_slope(dim, 1e-4, false, "high Re_h", true) - 2.0) <= 0.1);
  }
}
