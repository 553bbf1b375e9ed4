// Closed-form flows: Poiseuille channel (2D) and square duct (3D, Fourier-series solution)
// within 1 %; hydrostatic columns (open top and closed box) exact to round-off; Nitsche wall
// regimes on a channel (shear) flow, in both wall forms: the wall slip decreases monotonically
// to 0 as C grows and is large for C = 1.
#include <cmath>
#include <cstdio>

#include "tests/verification/fluid_fem/fluid_test_util.h"

using namespace fluid_test;
using sortflow::Index;
using sortflow::Vec3;

namespace {

/// Square duct |y'| < a, |z'| < a: u(y', z') for −dp/dx = G (White, Viscous Fluid Flow, 3-48).
double duct_velocity(double y, double z, double a, double G, double mu) {
  double s = 0.0;
  for (int n = 1; n < 80; n += 2) {
    const double k = n * M_PI / (2 * a);
    s += ((n / 2) % 2 == 0 ? 1.0 : -1.0) / (n * n * n) *
         (1.0 - std::cosh(k * z) / std::cosh(k * a)) * std::cos(k * y);
  }
  return 16.0 * a * a * G / (mu * M_PI * M_PI * M_PI) * s;
}

struct ChannelResult {
  double max_rel_error = 0, dpdx_rel_error = 0, u_max = 0;
};

}  // namespace

TEST_CASE("Poiseuille channel 2D", "[verification][poiseuille]") {
  // u = 4 U y (H − y)/H², −dp/dx = 8 μ U / H²; ends: the profile imposed (inflow kind)
  const double H = 1.0, L = 2.0, U = 1.0, mu = 0.01, rho = 1.0;
  const sortflow::Mesh mesh = sortflow::make_box_mesh(2, {32, 16, 1}, Vec3(L, H, 0));
  FluidProblem pb;
  pb.properties.density = rho;
  pb.properties.viscosity = mu;
  pb.boundaries = {wall("bottom", 1000.0), wall("top", 1000.0), inflow("left", "4*y*(1-y)"),
                   inflow("right", "-4*y*(1-y)")};
  FluidSolver s(mesh, pb);
  const StepReport r = s.solve_steady();
  REQUIRE(r.converged);
  double err = 0.0;
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    const Vec3& x = mesh.node(static_cast<Index>(i));
    const Vec3 ue(4 * U * x[1] * (H - x[1]) / (H * H), 0, 0);
    err = std::max(err, (s.velocity(static_cast<Index>(i)) - ue).norm() / U);
  }
  // pressure gradient from nodes at x = 0.5 and 1.5 on the centre line
  double p1 = 0, p2 = 0;
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    const Vec3& x = mesh.node(static_cast<Index>(i));
    if (std::abs(x[1] - 0.5) < 1e-9 && std::abs(x[0] - 0.5) < 1e-9)
      p1 = s.pressure(static_cast<Index>(i));
    if (std::abs(x[1] - 0.5) < 1e-9 && std::abs(x[0] - 1.5) < 1e-9)
      p2 = s.pressure(static_cast<Index>(i));
  }
  const double G = (p1 - p2) / 1.0, G_exact = 8 * mu * U / (H * H);
  if (rank() == 0)
    std::printf(
        "Poiseuille 2D (32x16, Re = %.0f): max |u - u_exact|/U = %.2e, -dp/dx = %.6e "
        "(exact %.6e, rel. error %.2e), Newton %d\n",
        rho * U * H / mu, err, G, G_exact, std::abs(G / G_exact - 1), r.newton_iterations);
  CHECK(err < 0.01);
  CHECK(std::abs(G / G_exact - 1) < 0.01);
}

TEST_CASE("Poiseuille square duct 3D", "[verification][poiseuille]") {
  const double a = 0.5, G = 1.0, mu = 0.1, rho = 1.0, L = 1.0;
  const sortflow::Mesh mesh = sortflow::make_box_mesh(3, {20, 20, 20}, Vec3(L, 2 * a, 2 * a));
  auto exact = [=](const Vec3& x, double) {
    return Vec3(duct_velocity(x[1] - a, x[2] - a, a, G, mu), 0, 0);
  };
  FluidProblem pb;
  pb.properties.density = rho;
  pb.properties.viscosity = mu;
  pb.boundaries = {wall("bottom", 1000.0),
                   wall("top", 1000.0),
                   wall("front", 1000.0),
                   wall("back", 1000.0),
                   inflow_fn("left", exact, 1000.0),
                   inflow_fn("right", exact, 1000.0)};
  FluidSolver s(mesh, pb);
  const StepReport r = s.solve_steady();
  REQUIRE(r.converged);
  const double umax = duct_velocity(0, 0, a, G, mu);
  double err = 0.0, pa = 0, pb2 = 0;
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    const Vec3& x = mesh.node(static_cast<Index>(i));
    err = std::max(err, (s.velocity(static_cast<Index>(i)) - exact(x, 0)).norm() / umax);
    if (std::abs(x[1] - a) < 1e-9 && std::abs(x[2] - a) < 1e-9) {
      if (std::abs(x[0] - 0.25) < 1e-9) pa = s.pressure(static_cast<Index>(i));
      if (std::abs(x[0] - 0.75) < 1e-9) pb2 = s.pressure(static_cast<Index>(i));
    }
  }
  const double Gh = (pa - pb2) / 0.5;
  if (rank() == 0)
    std::printf(
        "Poiseuille duct 3D (20x20x20, u_max = %.4f): max |u - u_exact|/u_max = %.2e, "
        "-dp/dx = %.5f (exact %.5f, rel. error %.2e), Newton %d, KSP %d\n",
        umax, err, Gh, G, std::abs(Gh / G - 1), r.newton_iterations, r.ksp_iterations);
  CHECK(err < 0.01);
  CHECK(std::abs(Gh / G - 1) < 0.01);
}

namespace {
void hydrostatic(int dim, bool closed) {
  const double rho = 1000.0, g = 9.81, H = 0.35;
  const Vec3 lengths(0.33, H, 0.33);
  const sortflow::Mesh mesh = sortflow::make_box_mesh(dim, {6, 8, 5}, lengths);
  FluidProblem pb;
  pb.properties.density = rho;
  pb.properties.gravity = Vec3(0, -g, 0);
  for (const auto& grp : box_groups(dim)) {
    if (grp == "top" && !closed)
      pb.boundaries.push_back(pressure("top", "0"));
    else
      pb.boundaries.push_back(wall(grp, 1000.0));
  }
  FluidSolver s(mesh, pb);
  for (int k = 0; k < 3; ++k) s.step(1e-2);
  double umax = 0, perr = 0, mean = 0;
  if (closed) {  // p = ρ g (ȳ − y) with zero mean: ȳ = H/2
    mean = rho * g * H / 2;
  }
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    const Vec3& x = mesh.node(static_cast<Index>(i));
    const double pe = closed ? mean - rho * g * x[1] : rho * g * (H - x[1]);
    umax = std::max(umax, s.velocity(static_cast<Index>(i)).norm());
    perr = std::max(perr, std::abs(s.pressure(static_cast<Index>(i)) - pe));
  }
  if (rank() == 0)
    std::printf(
        "hydrostatic %dD %s: max |u| = %.2e m/s, max |p - p_exact| = %.2e Pa (rho g H = %.1f Pa)\n",
        dim, closed ? "closed box (mean pressure)" : "open top (pressure)", umax, perr,
        rho * g * H);
  CHECK(umax < 1e-11);
  CHECK(perr < 1e-9 * rho * g * H);
}
}  // namespace

TEST_CASE("hydrostatic column", "[verification][hydrostatic]") {
  hydrostatic(2, false);
  hydrostatic(2, true);
  hydrostatic(3, false);
  hydrostatic(3, true);
}

TEST_CASE("Nitsche wall regimes on a channel flow", "[verification][nitsche]") {
  // Channel 4 x 1 with the parabolic profile imposed at both ends; walls with coefficient C,
  // in both wall forms (paper: normal part 2C, the default; isotropic: C). Slip = tangential
  // velocity at the wall nodes in the middle third, relative to U_max. The tangential part is
  // held with C in both forms, so both must show the same regimes.
  const sortflow::Mesh mesh = sortflow::make_box_mesh(2, {32, 8, 1}, Vec3(4.0, 1.0, 0));
  const std::vector<double> Cs = {1, 10, 100, 1e3, 1e4, 1e6};
  for (WallPenaltyForm form : {WallPenaltyForm::paper, WallPenaltyForm::isotropic}) {
    std::vector<double> slips;
    for (double C : Cs) {
      FluidProblem pb;
      pb.properties.density = 1.0;
      pb.properties.viscosity = 0.02;
      pb.boundaries = {wall("bottom", C), wall("top", C), inflow("left", "4*y*(1-y)", 1e4),
                       inflow("right", "-4*y*(1-y)", 1e4)};
      pb.boundaries[0].penalty_form = pb.boundaries[1].penalty_form = form;
      FluidSolver s(mesh, pb);
      const StepReport r = s.solve_steady();
      REQUIRE(r.converged);
      double slip = 0.0;
      for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
        const Vec3& x = mesh.node(static_cast<Index>(i));
        if ((x[1] < 1e-12 || x[1] > 1 - 1e-12) && x[0] > 4.0 / 3 && x[0] < 8.0 / 3)
          slip = std::max(slip, std::abs(s.velocity(static_cast<Index>(i))[0]));
      }
      slips.push_back(slip);
    }
    if (rank() == 0) {
      std::printf("Nitsche wall (%s form): C -> wall slip / U_max\n", to_string(form));
      for (std::size_t i = 0; i < Cs.size(); ++i)
        std::printf("  C = %8.0e  slip = %.3e\n", Cs[i], slips[i]);
    }
    for (std::size_t i = 1; i < Cs.size(); ++i) CHECK(slips[i] < slips[i - 1]);
    CHECK(slips.front() > 0.05);  // C = 1: the fluid slips
    CHECK(slips.back() < 1e-4);   // C = 1e6: no-slip
  }
}
