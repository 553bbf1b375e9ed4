// Convergence of the stabilised P1–P1 VANS discretisation on manufactured solutions, 2D
// (unit square, 4 meshes) and 3D (unit cube, 3 meshes), with φ ≡ 1 and with a non-uniform
// porosity field (VANS terms: u⊗u/φ, 2μφD(u/φ), φ∇p). Steady Navier–Stokes (ρ = 1, μ = 0.05),
// velocity imposed weakly (inflow kind, Nitsche C = 100) on the whole boundary, mean-zero
// pressure. The same solutions have u·n = 0 on the box's faces, so they are also solved with
// the whole boundary a `wall` of velocity v_w = u/φ (Nitsche C = 100, no continuity flux), in
// both wall forms of docs/MODEL.md §1.1: "paper" (normal part held with 2C, tangential with C,
// the default) and "isotropic" (both with C); the same rates are asserted for every boundary
// kind and form (the Nitsche term is consistent in either form, so the form changes only the
// error constant, not the order). 2D: n = 8..64, source evaluated at the quadrature points; 3D: n = 6, 12, 24,
// source as the nodal force field. Rates asserted on the two finest meshes. Expected: velocity L2
// rate ≈ 2, H1 ≈ 1, pressure L2 ≥ 1 (PSPG equal order).
#include <cmath>
#include <cstdio>

#include "tests/verification/fluid_fem/fluid_test_util.h"
#include "tests/verification/fluid_fem/mms.h"

using namespace fluid_test;
using sortflow::Vec3;

namespace {

/// How the exact velocity is imposed on the box's boundary.
enum class Imposed { inflow, wall_paper, wall_isotropic };
const char* name(Imposed b) {
  return b == Imposed::inflow ? "inflow" : b == Imposed::wall_paper ? "wall, paper form"
                                                                    : "wall, isotropic form";
}

/// v_w = u/φ of make_mms as expressions of (x, y, z), for the wall kind (u = φ v_w).
VectorExpression wall_velocity(int dim, bool porous) {
  std::string phi = "1";
  if (porous)
    phi = dim == 2 ? "(0.9-0.4*sin(pi*x)*sin(pi*y)+0.05*x)"
                   : "(0.9-0.4*sin(pi*x)*sin(pi*y)*sin(pi*z)+0.05*x)";
  if (dim == 2)
    return {expr("sin(pi*x)*cos(pi*y)/" + phi), expr("-cos(pi*x)*sin(pi*y)/" + phi), expr("0")};
  return {expr("2*sin(pi*x)*cos(pi*y)*cos(pi*z)/" + phi),
          expr("-cos(pi*x)*sin(pi*y)*cos(pi*z)/" + phi),
          expr("-cos(pi*x)*cos(pi*y)*sin(pi*z)/" + phi)};
}

Manufactured make_mms(int dim, bool porous) {
  const double pi = M_PI;
  Manufactured m;
  m.dim = dim;
  if (dim == 2) {
    m.u = [pi](const Vec3& x) {
      return Vec3(std::sin(pi * x[0]) * std::cos(pi * x[1]),
                  -std::cos(pi * x[0]) * std::sin(pi * x[1]), 0);
    };
    m.p = [pi](const Vec3& x) { return std::cos(pi * x[0]) * std::cos(pi * x[1]); };
  } else {
    m.u = [pi](const Vec3& x) {
      const double sx = std::sin(pi * x[0]), cx = std::cos(pi * x[0]), sy = std::sin(pi * x[1]),
                   cy = std::cos(pi * x[1]), sz = std::sin(pi * x[2]), cz = std::cos(pi * x[2]);
      return Vec3(2 * sx * cy * cz, -cx * sy * cz, -cx * cy * sz);
    };
    m.p = [pi](const Vec3& x) {
      return std::cos(pi * x[0]) * std::cos(pi * x[1]) * std::cos(pi * x[2]);
    };
  }
  if (porous)
    m.phi = [pi, dim](const Vec3& x) {
      double s = std::sin(pi * x[0]) * std::sin(pi * x[1]);
      if (dim == 3) s *= std::sin(pi * x[2]);
      return 0.9 - 0.4 * s + 0.05 * x[0];
    };
  else
    m.phi = [](const Vec3&) { return 1.0; };
  return m;
}

// The source enters as the analytic callback (evaluated at the quadrature points) in 2D and
// as the nodal volume-force field f (its P1 interpolant, O(h²) in L2) in 3D, which is cheaper.
Errors solve_mms(const Manufactured& m, int n, double L, bool nodal, Imposed imposed,
                 bool porous) {
  const int d = m.dim;
  const sortflow::Mesh mesh = sortflow::make_box_mesh(d, {n, n, d == 3 ? n : 1}, Vec3(L, L, L));
  FluidProblem pb;
  pb.properties.density = m.rho;
  pb.properties.viscosity = m.mu;
  auto uex = m.u;
  for (const auto& g : box_groups(d)) {
    if (imposed == Imposed::inflow) {
      pb.boundaries.push_back(inflow_fn(g, [uex](const Vec3& x, double) { return uex(x); }));
      continue;
    }
    BoundaryCondition w = wall(g, 100.0, wall_velocity(d, porous));
    w.penalty_form =
        imposed == Imposed::wall_paper ? WallPenaltyForm::paper : WallPenaltyForm::isotropic;
    pb.boundaries.push_back(w);
  }
  if (!nodal) pb.momentum_source = [m](const Vec3& x, double) { return m.source(x); };
  FluidSolver s(mesh, pb);
  if (nodal) {
    std::vector<Vec3> f(mesh.n_nodes());
    for (std::size_t i = 0; i < f.size(); ++i)
      f[i] = m.source(mesh.node(static_cast<sortflow::Index>(i)));
    s.set_volume_force(f);
  }
  std::vector<double> phi(mesh.n_nodes());
  for (std::size_t i = 0; i < phi.size(); ++i)
    phi[i] = m.phi(mesh.node(static_cast<sortflow::Index>(i)));
  s.set_porosity(phi, phi);
  // Newton starts from the nodal interpolant (the discrete solution is unique; this only
  // saves iterations).
  std::vector<Vec3> u0(mesh.n_nodes());
  std::vector<double> p0(mesh.n_nodes());
  for (std::size_t i = 0; i < u0.size(); ++i) {
    u0[i] = m.u(mesh.node(static_cast<sortflow::Index>(i)));
    p0[i] = m.p(mesh.node(static_cast<sortflow::Index>(i)));
  }
  s.set_state(u0, p0);
  const StepReport r = s.solve_steady();
  if (rank() == 0)
    std::printf(
        "  n = %d: %ld dofs, Newton %d (KSP %d), residual %.2e -> %.2e, assembly %.2f s, solve "
        "%.2f s\n",
        n, s.n_dofs(), r.newton_iterations, r.ksp_iterations, r.residual0, r.residual,
        r.assembly_seconds, r.solve_seconds);
  REQUIRE(r.converged);
  return errors(s, m.u, m.p);
}

void study(int dim, bool porous, const std::vector<int>& ns, double L, bool nodal,
           Imposed imposed = Imposed::inflow) {
  const Manufactured m = make_mms(dim, porous);
  std::vector<Errors> e;
  for (int n : ns) e.push_back(solve_mms(m, n, L, nodal, imposed, porous));
  if (rank() == 0) {
    std::printf("MMS %dD %s, %s, box side %g\n  %4s %12s %5s %12s %5s %12s %5s\n", dim,
                porous ? "non-uniform phi" : "phi = 1", name(imposed), L, "n", "|u|L2", "rate",
                "|u|H1", "rate", "|p|L2", "rate");
    for (std::size_t i = 0; i < ns.size(); ++i) {
      if (i == 0)
        std::printf("  %4d %12.4e %5s %12.4e %5s %12.4e %5s\n", ns[i], e[i].u_l2, "-", e[i].u_h1,
                    "-", e[i].p_l2, "-");
      else
        std::printf("  %4d %12.4e %5.1f %12.4e %5.1f %12.4e %5.1f\n", ns[i], e[i].u_l2,
                    rate(e[i - 1].u_l2, e[i].u_l2), e[i].u_h1, rate(e[i - 1].u_h1, e[i].u_h1),
                    e[i].p_l2, rate(e[i - 1].p_l2, e[i].p_l2));
    }
    std::fflush(stdout);
  }
  // asymptotic rates: the two finest meshes
  const std::size_t k = ns.size() - 1;
  CHECK(rate(e[k - 1].u_l2, e[k].u_l2) >= 1.8);
  CHECK(rate(e[k - 1].u_h1, e[k].u_h1) >= 0.9);
  CHECK(rate(e[k - 1].p_l2, e[k].p_l2) >= 1.0);
  // sanity on the coarser pairs (pre-asymptotic in 3D: 1.6 from 6 to 12)
  for (std::size_t i = 1; i < ns.size(); ++i) {
    CHECK(rate(e[i - 1].u_l2, e[i].u_l2) >= 1.5);
    CHECK(rate(e[i - 1].u_h1, e[i].u_h1) >= 0.9);
  }
}

}  // namespace

TEST_CASE("MMS 2D, phi = 1", "[verification][mms2d]") {
  study(2, false, {8, 16, 32, 64}, 1.0, false);
}
TEST_CASE("MMS 2D, non-uniform phi", "[verification][mms2d]") {
  study(2, true, {8, 16, 32, 64}, 1.0, false);
}
TEST_CASE("MMS 3D, phi = 1", "[verification][mms3d]") {
  study(3, false, {6, 12, 24}, 1.0, true);
}
TEST_CASE("MMS 3D, non-uniform phi", "[verification][mms3d]") {
  study(3, true, {6, 12, 24}, 1.0, true);
}

// The whole boundary a wall (u·n = 0 through the continuity equation, u = φ v_w by Nitsche), in
// the paper form (the default) and the isotropic one: the same rates as with the inflow kind.
TEST_CASE("MMS 2D, walls, paper form", "[verification][mms2d]") {
  study(2, false, {8, 16, 32, 64}, 1.0, false, Imposed::wall_paper);
  study(2, true, {8, 16, 32, 64}, 1.0, false, Imposed::wall_paper);
}
TEST_CASE("MMS 2D, walls, isotropic form", "[verification][mms2d]") {
  study(2, false, {8, 16, 32, 64}, 1.0, false, Imposed::wall_isotropic);
  study(2, true, {8, 16, 32, 64}, 1.0, false, Imposed::wall_isotropic);
}
TEST_CASE("MMS 3D, walls, paper form", "[verification][mms3d_wall]") {
  study(3, true, {6, 12, 24}, 1.0, true, Imposed::wall_paper);
}
TEST_CASE("MMS 3D, walls, isotropic form", "[verification][mms3d_wall]") {
  study(3, true, {6, 12, 24}, 1.0, true, Imposed::wall_isotropic);
}
