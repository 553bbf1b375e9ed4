// The axisymmetric geometry (x the axis, y = r) and the eddy viscosity (RANS, docs/MODEL.md §1.3):
//   * manufactured solution in axisymmetric form on [0, 1]² (the axis y = 0 `slip`, the other
//     sides the exact velocity, Nitsche C = 100), n = 8..128: r-weighted norms, rates asserted
//     on the two finest meshes as for the planar MMS (velocity L2 ≥ 1.8, H1 ≥ 0.9, pressure ≥ 1);
//   * the same with a non-uniform eddy viscosity (nodal ν_T, μ_eff = μ(1 + 2x + r²)), and the
//     planar 2D MMS field with it (n = 8..64): the rates of a constant viscosity;
//   * Hagen–Poiseuille flow in a pipe (exact): u_x = U(1 − r²/R²), −dp/dx = 4μU/R², the flux
//     πR²U/2 and the wall force 4πμUL of the full revolution;
//   * the Taylor test of the axisymmetric Jacobian (automatic differentiation + r-weighted
//     facets), and of the planar Jacobian with an eddy viscosity (ν_T frozen: slope 2);
//   * plane Poiseuille with a uniform ν_T: the exact solution with μ_eff = μ + ρν_T;
//   * a round jet with the `uniform` closure against Schlichting's closed form with ν → ν + ν_T.
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include "core/point_locator.h"
#include "tests/verification/fluid_fem/fluid_test_util.h"
#include "tests/verification/fluid_fem/mms.h"

using namespace fluid_test;
using sortflow::Index;
using sortflow::Vec3;

namespace {

/// ψ = r² sin(πx) cos(πr): u_x = (1/r)∂_rψ, u_r = −(1/r)∂_xψ (divergence-free, u_r = 0 and
/// ∂_r u_x = 0 on the axis: smooth in 3D); p = cos(πx) cos(πr).
AxisymmetricManufactured make_axisymmetric_mms() {
  const double pi = M_PI;
  AxisymmetricManufactured m;
  m.rho = 1.0;
  m.mu = 0.05;
  m.u = [pi](const Vec3& x) {
    const double sx = std::sin(pi * x[0]), cx = std::cos(pi * x[0]);
    const double sr = std::sin(pi * x[1]), cr = std::cos(pi * x[1]);
    return Vec3(2 * sx * cr - pi * x[1] * sx * sr, -pi * x[1] * cx * cr, 0.0);
  };
  m.p = [pi](const Vec3& x) { return std::cos(pi * x[0]) * std::cos(pi * x[1]); };
  return m;
}

/// ν_T = (μ_eff − μ)/ρ at the nodes (empty without an eddy viscosity).
template <class M>
std::vector<double> nodal_eddy_viscosity(const M& m, const sortflow::Mesh& mesh) {
  if (!m.mu_eff) return {};
  std::vector<double> nu(mesh.n_nodes());
  for (std::size_t i = 0; i < nu.size(); ++i)
    nu[i] = (m.mu_eff(mesh.node(static_cast<Index>(i))) - m.mu) / m.rho;
  return nu;
}

Errors solve_axisymmetric_mms(const AxisymmetricManufactured& m, int n) {
  const sortflow::Mesh mesh = sortflow::make_box_mesh(2, {n, n, 1}, Vec3(1.0, 1.0, 1.0));
  FluidProblem pb;
  pb.geometry = FlowGeometry::axisymmetric;
  pb.properties.density = m.rho;
  pb.properties.viscosity = m.mu;
  auto uex = m.u;
  for (const std::string g : {"left", "right", "top"})
    pb.boundaries.push_back(inflow_fn(g, [uex](const Vec3& x, double) { return uex(x); }));
  pb.boundaries.push_back(slip("bottom"));  // the axis
  pb.momentum_source = [m](const Vec3& x, double) { return m.source(x); };
  pb.mass_source = [m](const Vec3& x, double) { return m.mass_source(x); };
  FluidSolver s(mesh, pb);
  s.set_eddy_viscosity(nodal_eddy_viscosity(m, mesh));
  std::vector<Vec3> u0(mesh.n_nodes());
  std::vector<double> p0(mesh.n_nodes());
  for (std::size_t i = 0; i < u0.size(); ++i) {
    u0[i] = m.u(mesh.node(static_cast<Index>(i)));
    p0[i] = m.p(mesh.node(static_cast<Index>(i)));
  }
  s.set_state(u0, p0);
  const StepReport r = s.solve_steady();
  if (rank() == 0)
    std::printf("  n = %d: %ld dofs, Newton %d, residual %.2e -> %.2e, assembly %.2f s\n", n,
                s.n_dofs(), r.newton_iterations, r.residual0, r.residual, r.assembly_seconds);
  REQUIRE(r.converged);
  return errors(s, m.u, m.p, [](const Vec3& x) { return x[1]; });
}

/// Graded 2D box [0, L] × [0, R]: r = R (a η + (1 − a) η²), η uniform (finer at the axis).
sortflow::Mesh graded_box(int nx, int nr, double x0, double L, double R, double a) {
  const sortflow::Mesh box = sortflow::make_box_mesh(2, {nx, nr, 1}, Vec3(1.0, 1.0, 1.0));
  std::vector<Vec3> nodes(box.nodes());
  for (Vec3& x : nodes) {
    const double eta = x[1];
    x = Vec3(x0 + L * x[0], R * (a * eta + (1 - a) * eta * eta), 0.0);
  }
  std::vector<Index> cells(box.cell(0), box.cell(0) + 3 * box.n_cells());
  std::map<std::string, std::vector<Index>> facets;
  for (const auto& g : box.boundaries()) facets[g.name] = g.facet_nodes;
  return sortflow::Mesh(2, std::move(nodes), std::move(cells), facets);
}

double slope_of(const std::vector<double>& eps, const std::vector<double>& err) {
  const std::size_t k = eps.size() - 1;
  return std::log(err[k - 1] / err[k]) / std::log(eps[k - 1] / eps[k]);
}

/// ‖R(x + εv) − R(x) − εJv‖ for ε = 1e-2 / 4^k; the slope of the last pair.
double taylor(FluidSolver& s, const std::vector<double>& x0, const std::vector<double>& v,
              double dt, const char* label) {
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
    for (std::size_t i = 0; i < R.size(); ++i) sum += std::pow(R[i] - R0[i] - e * Jv[i], 2);
    eps.push_back(e);
    err.push_back(std::sqrt(sum));
  }
  if (rank() == 0) {
    std::printf("Taylor test %s\n", label);
    for (std::size_t i = 0; i < eps.size(); ++i)
      std::printf("  %10.3e %12.4e %6.2f\n", eps[i], err[i],
                  i ? std::log(err[i - 1] / err[i]) / std::log(eps[i - 1] / eps[i]) : 0.0);
  }
  return slope_of(eps, err);
}

/// Schlichting's laminar round jet of kinematic momentum flux K in a fluid of viscosity ν:
/// u_x = 3K/(8πνx) / (1 + ξ²/4)², u_r = (1/4)√(3K/π)/x (ξ − ξ³/4)/(1 + ξ²/4)²,
/// ξ = (1/4)√(3K/π) r/(νx) (Schlichting & Gersten, Boundary-Layer Theory, §7.2.6).
Vec3 schlichting(const Vec3& x, double K, double nu) {
  const double c = 0.25 * std::sqrt(3 * K / M_PI), xi = c * x[1] / (nu * x[0]);
  const double den = (1 + xi * xi / 4) * (1 + xi * xi / 4);
  return Vec3(3 * K / (8 * M_PI * nu * x[0]) / den, c / x[0] * (xi - xi * xi * xi / 4) / den, 0.0);
}

void report_and_check(const char* title, const std::vector<int>& ns, const std::vector<Errors>& e) {
  if (rank() == 0) {
    std::printf("%s\n  %4s %12s %5s %12s %5s %12s %5s\n", title, "n",
                "|u|L2", "rate", "|u|H1", "rate", "|p|L2", "rate");
    for (std::size_t i = 0; i < ns.size(); ++i)
      std::printf("  %4d %12.4e %5.1f %12.4e %5.1f %12.4e %5.1f\n", ns[i], e[i].u_l2,
                  i ? rate(e[i - 1].u_l2, e[i].u_l2) : 0.0, e[i].u_h1,
                  i ? rate(e[i - 1].u_h1, e[i].u_h1) : 0.0, e[i].p_l2,
                  i ? rate(e[i - 1].p_l2, e[i].p_l2) : 0.0);
    std::fflush(stdout);
  }
  const std::size_t k = ns.size() - 1;
  CHECK(rate(e[k - 1].u_l2, e[k].u_l2) >= 1.8);
  CHECK(rate(e[k - 1].u_h1, e[k].u_h1) >= 0.9);
  CHECK(rate(e[k - 1].p_l2, e[k].p_l2) >= 1.0);
  for (std::size_t i = 1; i < ns.size(); ++i) {
    CHECK(rate(e[i - 1].u_l2, e[i].u_l2) >= 1.5);
    CHECK(rate(e[i - 1].u_h1, e[i].u_h1) >= 0.9);
  }
}

/// A smooth positive eddy viscosity: μ_eff = μ (1 + 2 x + r²), up to 4μ (ν_T from 0 to 3ν).
std::function<double(const Vec3&)> variable_viscosity(double mu) {
  return [mu](const Vec3& x) { return mu * (1.0 + 2.0 * x[0] + x[1] * x[1]); };
}

}  // namespace

TEST_CASE("MMS axisymmetric", "[verification][axisymmetric]") {
  const AxisymmetricManufactured m = make_axisymmetric_mms();
  // the velocity rate approaches 2 from below (1.6, 1.8, 1.9 from n = 16 on): the finest pair,
  // 64 -> 128, is the asymptotic one
  const std::vector<int> ns = {8, 16, 32, 64, 128};
  std::vector<Errors> e;
  for (int n : ns) e.push_back(solve_axisymmetric_mms(m, n));
  report_and_check("MMS axisymmetric (r-weighted norms)", ns, e);
}

// ν_T nodal, μ_eff per cell (the mean of its P1 interpolant): the same rates expected, the
// cell mean being a second-order quadrature of ∫_K μ_eff D(u):∇w.
TEST_CASE("MMS axisymmetric, non-uniform eddy viscosity", "[verification][axisymmetric][eddy]") {
  AxisymmetricManufactured m = make_axisymmetric_mms();
  m.mu_eff = variable_viscosity(m.mu);
  const std::vector<int> ns = {8, 16, 32, 64, 128};
  std::vector<Errors> e;
  for (int n : ns) e.push_back(solve_axisymmetric_mms(m, n));
  report_and_check("MMS axisymmetric, eddy viscosity mu_eff = mu (1 + 2x + r^2)", ns, e);
}

TEST_CASE("MMS 2D planar, non-uniform eddy viscosity", "[verification][eddy]") {
  // the planar MMS field of test_fluid_mms.cpp (φ = 1), source at the quadrature points
  const double pi = M_PI;
  Manufactured m;
  m.dim = 2;
  m.u = [pi](const Vec3& x) {
    return Vec3(std::sin(pi * x[0]) * std::cos(pi * x[1]), -std::cos(pi * x[0]) * std::sin(pi * x[1]), 0);
  };
  m.p = [pi](const Vec3& x) { return std::cos(pi * x[0]) * std::cos(pi * x[1]); };
  m.phi = [](const Vec3&) { return 1.0; };
  m.mu_eff = variable_viscosity(m.mu);
  const std::vector<int> ns = {8, 16, 32, 64};
  std::vector<Errors> e;
  for (int n : ns) {
    const sortflow::Mesh mesh = sortflow::make_box_mesh(2, {n, n, 1}, Vec3(1.0, 1.0, 1.0));
    FluidProblem pb;
    pb.properties.density = m.rho;
    pb.properties.viscosity = m.mu;
    auto uex = m.u;
    for (const auto& g : box_groups(2))
      pb.boundaries.push_back(inflow_fn(g, [uex](const Vec3& x, double) { return uex(x); }));
    pb.momentum_source = [m](const Vec3& x, double) { return m.source(x); };
    FluidSolver s(mesh, pb);
    s.set_eddy_viscosity(nodal_eddy_viscosity(m, mesh));
    std::vector<Vec3> u0(mesh.n_nodes());
    for (std::size_t i = 0; i < u0.size(); ++i) u0[i] = m.u(mesh.node(static_cast<Index>(i)));
    s.set_state(u0, {});
    REQUIRE(s.solve_steady().converged);
    e.push_back(errors(s, m.u, m.p));
  }
  report_and_check("MMS 2D planar, eddy viscosity mu_eff = mu (1 + 2x + y^2)", ns, e);
}

TEST_CASE("Hagen-Poiseuille pipe", "[verification][axisymmetric]") {
  // pipe radius R = 0.5, length L = 2, U = 1, μ = 0.01 (Re = ρUR/μ = 50); ends: the profile
  // imposed (inflow kind), wall at r = R (C = 1000), the axis slip.
  const double R = 0.5, L = 2.0, U = 1.0, mu = 0.01, rho = 1.0;
  const sortflow::Mesh mesh = sortflow::make_box_mesh(2, {64, 16, 1}, Vec3(L, R, 0));
  FluidProblem pb;
  pb.geometry = FlowGeometry::axisymmetric;
  pb.properties.density = rho;
  pb.properties.viscosity = mu;
  pb.properties.gravity = Vec3::Zero();
  pb.boundaries = {slip("bottom"), wall("top", 1000.0), inflow("left", "1-4*y*y"),
                   inflow("right", "-(1-4*y*y)")};
  FluidSolver s(mesh, pb);
  const StepReport r = s.solve_steady();
  REQUIRE(r.converged);
  double err = 0.0, p1 = 0.0, p2 = 0.0;
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    const Vec3& x = mesh.node(static_cast<Index>(i));
    const Vec3 ue(U * (1 - x[1] * x[1] / (R * R)), 0, 0);
    err = std::max(err, (s.velocity(static_cast<Index>(i)) - ue).norm() / U);
    if (std::abs(x[1]) < 1e-12 && std::abs(x[0] - 0.5) < 1e-9) p1 = s.pressure(static_cast<Index>(i));
    if (std::abs(x[1]) < 1e-12 && std::abs(x[0] - 1.5) < 1e-9) p2 = s.pressure(static_cast<Index>(i));
  }
  const double G = p1 - p2, G_exact = 4 * mu * U / (R * R);
  double q_in = 0.0, f_wall = 0.0, area = 0.0;
  for (const auto& b : s.boundary_fluxes()) {
    if (b.group == "left") q_in = -b.flux;
    if (b.group == "top") {
      f_wall = b.force[0];
      area = b.area;
    }
  }
  const double q_exact = M_PI * R * R * U / 2, f_exact = 4 * M_PI * mu * U * L;
  if (rank() == 0)
    std::printf(
        "Hagen-Poiseuille (64x16): max |u - u_exact|/U = %.2e, -dp/dx = %.6e (exact %.6e), "
        "Q = %.6e (exact %.6e), wall force %.6e (exact %.6e), wall area %.6f (2 pi R L = %.6f), "
        "|div u| %.2e, Newton %d\n",
        err, G, G_exact, q_in, q_exact, f_wall, f_exact, area, 2 * M_PI * R * L, s.divergence_l2(),
        r.newton_iterations);
  // P1 interpolation of the parabola: (h²/8)|u''| = (1/32)²/8 · 8 ≈ 1e-3 of U; 1 % as the
  // planar channel test
  CHECK(err < 0.01);
  CHECK(std::abs(G / G_exact - 1) < 0.01);
  // the imposed flux integrates u r (cubic) with the 2-point Gauss rule: exact to round-off
  CHECK(std::abs(q_in / q_exact - 1) < 1e-10);
  CHECK(std::abs(area / (2 * M_PI * R * L) - 1) < 1e-12);
  // wall force from the one-sided P1 gradient in the wall cells: relative error h/(2R) =
  // 1/32 (under-estimate); 4 %
  CHECK(std::abs(f_wall / f_exact - 1) < 0.04);
}

TEST_CASE("Taylor test axisymmetric and eddy viscosity", "[verification][axisymmetric]") {
  std::mt19937 gen(11);
  std::uniform_real_distribution<double> Uni(-1.0, 1.0);
  for (double mu : {0.5, 1e-4}) {
    const sortflow::Mesh mesh = sortflow::make_box_mesh(2, {5, 4, 1}, Vec3(1.0, 0.8, 0.0));
    FluidProblem pb;
    pb.geometry = FlowGeometry::axisymmetric;
    pb.properties.density = 1.3;
    pb.properties.viscosity = mu;
    pb.properties.gravity = Vec3(-9.81, 0.0, 0.0);
    BoundaryCondition w = wall("top", 30.0, {expr("0.4"), expr("0"), expr("0")});
    w.symmetric = true;
    pb.boundaries = {slip("bottom"), w, inflow("left", "0.8+0.2*y", 40.0),
                     pressure("right", "0.5*y")};
    pb.momentum_source = [](const Vec3& x, double) { return Vec3(x[1], 1.0 + x[0], 0.0); };
    FluidSolver s(mesh, pb);
    const std::size_t n = mesh.n_nodes();
    std::vector<double> x0(n * 3), v(x0.size());
    for (std::size_t i = 0; i < n; ++i) {
      const bool axis = mesh.node(static_cast<Index>(i))[1] == 0.0;
      for (int k = 0; k < 3; ++k) {
        x0[i * 3 + k] = (k == 0 ? 1.0 : (k == 2 ? 2.0 : 0.2)) + 0.3 * Uni(gen);
        v[i * 3 + k] = Uni(gen);
      }
      if (axis) x0[i * 3 + 1] = v[i * 3 + 1] = 0.0;  // u_r = 0 on the axis (pinned)
    }
    CHECK(std::abs(taylor(s, x0, v, 0.01, mu > 0.1 ? "axisymmetric, low Re_h" : "axisymmetric, high Re_h") - 2.0) <= 0.1);
    // with an eddy viscosity: the Jacobian at frozen ν_T
    std::vector<double> nu_t(n);
    for (std::size_t i = 0; i < n; ++i) nu_t[i] = 0.2 * (1.0 + 0.5 * Uni(gen));
    s.set_eddy_viscosity(nu_t);
    CHECK(std::abs(taylor(s, x0, v, 0.01, "axisymmetric, eddy viscosity") - 2.0) <= 0.1);
  }
  // planar 2D and 3D with an eddy viscosity, both the uniform-φ and the quadrature kernels
  for (int dim : {2, 3})
    for (bool porous : {false, true}) {
      const sortflow::Mesh mesh =
          sortflow::make_box_mesh(dim, {5, 4, dim == 3 ? 3 : 1}, Vec3(1.0, 0.8, 0.6));
      FluidProblem pb;
      pb.properties.density = 1.3;
      pb.properties.viscosity = 1e-3;
      pb.boundaries = {wall("bottom", 30.0), slip("top", 20.0), inflow("left", "0.8+0.2*y", 40.0),
                       pressure("right", "0.5*y")};
      if (dim == 3) pb.boundaries.insert(pb.boundaries.end(), {wall("front", 10.0), slip("back")});
      FluidSolver s(mesh, pb);
      const std::size_t n = mesh.n_nodes();
      std::vector<double> phi(n), nu_t(n), x0(n * (dim + 1)), v(x0.size());
      for (std::size_t i = 0; i < n; ++i) {
        phi[i] = porous ? 0.7 + 0.2 * Uni(gen) : 1.0;
        nu_t[i] = 0.05 * (1.0 + 0.5 * Uni(gen));
        for (int k = 0; k <= dim; ++k) {
          x0[i * (dim + 1) + k] = (k == 0 ? 1.0 : (k == dim ? 2.0 : 0.2)) + 0.3 * Uni(gen);
          v[i * (dim + 1) + k] = Uni(gen);
        }
      }
      s.set_porosity(phi, phi);
      s.set_eddy_viscosity(nu_t);
      char label[64];
      std::snprintf(label, sizeof label, "%dD planar, eddy viscosity, phi %s", dim,
                    porous ? "non-uniform" : "1");
      CHECK(std::abs(taylor(s, x0, v, 0.01, label) - 2.0) <= 0.1);
    }
}

TEST_CASE("Plane Poiseuille with a uniform eddy viscosity", "[verification][eddy]") {
  // u = 4Uy(H − y)/H² with −dp/dx = 8 μ_eff U/H², μ_eff = μ + ρν_T (ν_T = 0.04, ten times ν):
  // the closure must enter the viscous and Nitsche terms (a laminar μ would give a pressure
  // gradient 11 times smaller)
  const double H = 1.0, U = 1.0, mu = 0.004, rho = 1.0, nu_t = 0.04;
  const sortflow::Mesh mesh = sortflow::make_box_mesh(2, {32, 16, 1}, Vec3(2.0, H, 0));
  FluidProblem pb;
  pb.properties.density = rho;
  pb.properties.viscosity = mu;
  pb.turbulence = Turbulence::uniform;
  pb.eddy_viscosity = expr("0.04");
  pb.boundaries = {wall("bottom", 1000.0), wall("top", 1000.0), inflow("left", "4*y*(1-y)"),
                   inflow("right", "-4*y*(1-y)")};
  FluidSolver s(mesh, pb);
  REQUIRE(s.eddy_viscosity().size() == mesh.n_nodes());
  const StepReport r = s.solve_steady();
  REQUIRE(r.converged);
  double err = 0.0, p1 = 0.0, p2 = 0.0;
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    const Vec3& x = mesh.node(static_cast<Index>(i));
    err = std::max(err, (s.velocity(static_cast<Index>(i)) - Vec3(4 * U * x[1] * (H - x[1]), 0, 0)).norm());
    if (std::abs(x[1] - 0.5) < 1e-9 && std::abs(x[0] - 0.5) < 1e-9) p1 = s.pressure(static_cast<Index>(i));
    if (std::abs(x[1] - 0.5) < 1e-9 && std::abs(x[0] - 1.5) < 1e-9) p2 = s.pressure(static_cast<Index>(i));
  }
  const double G_exact = 8 * (mu + rho * nu_t) * U / (H * H);
  if (rank() == 0)
    std::printf("Poiseuille 2D with nu_T = %g: max |u - u_exact| = %.2e, -dp/dx = %.6e (exact %.6e)\n",
                nu_t, err, p1 - p2, G_exact);
  CHECK(err < 0.01);  // as the laminar channel test
  CHECK(std::abs((p1 - p2) / G_exact - 1) < 0.01);
}

TEST_CASE("Round jet, uniform eddy viscosity, against Schlichting", "[verification][jet]") {
  // A virtual nozzle U_e = 1 m/s, d = 0.1 m (K = J/ρ = U_e² π d²/4), air-like ρ = 1, ν = 1e-4,
  // and the uniform closure ν_T = α U_e d with α = 0.016 (the value that gives a round jet's
  // measured spreading, r_1/2/x ≈ 0.094): ν_eff = 1.7e-3 m²/s, U_e d/ν_eff = 59. Schlichting's
  // solution with ν_eff is imposed at x = 10 d (exact velocity, inflow kind), the outer side
  // r = 10 d (≥ 3.3 r_1/2 at the end) and the outlet x = 30 d are open (pressure 0), the axis
  // slip. Graded mesh, 100 × 60 cells, about 10 cells across r_1/2 at the inlet.
  const double Ue = 1.0, d = 0.1, rho = 1.0, nu = 1e-4, alpha = 0.016;
  const double K = Ue * Ue * M_PI * d * d / 4, nu_t = alpha * Ue * d, nu_eff = nu + nu_t;
  const double x0 = 10 * d, x1 = 30 * d, R = 10 * d;
  const sortflow::Mesh mesh = graded_box(100, 60, x0, x1 - x0, R, 0.3);
  FluidProblem pb;
  pb.geometry = FlowGeometry::axisymmetric;
  pb.properties.density = rho;
  pb.properties.viscosity = rho * nu;
  pb.properties.gravity = Vec3::Zero();
  pb.turbulence = Turbulence::uniform;
  pb.eddy_viscosity = expr(std::to_string(nu_t));
  pb.boundaries = {slip("bottom"),
                   inflow_fn("left", [=](const Vec3& x, double) { return schlichting(x, K, nu_eff); }),
                   pressure("top", "0"), pressure("right", "0")};
  FluidSolver s(mesh, pb);
  std::vector<Vec3> u0(mesh.n_nodes());
  for (std::size_t i = 0; i < u0.size(); ++i)
    u0[i] = schlichting(mesh.node(static_cast<Index>(i)), K, nu_eff);
  s.set_state(u0, {});
  const StepReport r = s.solve_steady();
  REQUIRE(r.converged);
  const sortflow::PointLocator loc(mesh);
  auto ux = [&](double x, double rr) {
    const auto l = loc.locate(Vec3(x, rr, 0));
    if (!l.found()) throw std::runtime_error("jet test: sample point outside the mesh");
    return s.sample(l.cell, l.bary).u[0];
  };
  // closed form: u_c = 3K/(8πν_eff x) = B U_e d/x with B = 3U_e d/(32 ν_eff)
  const double B_exact = 3 * Ue * d / (32 * nu_eff);
  const double c = 0.25 * std::sqrt(3 * K / M_PI);
  std::printf(
      "round jet, uniform nu_T = %.4g m^2/s (alpha = nu_T/(U_e d) = %.4f), %zu cells, Newton %d, "
      "%ld assemblies in %.2f s (%.0f ns/cell), solve %.2f s\n",
      nu_t, alpha, mesh.n_cells(), r.newton_iterations, s.n_assemblies(), s.assembly_seconds(),
      1e9 * s.assembly_seconds() / (s.n_assemblies() * double(mesh.n_cells())), r.solve_seconds);
  std::printf("  %6s %10s %10s %8s %10s %8s %10s\n", "x/d", "u_c", "exact", "B", "J/J_in",
              "profile", "r_1/2/x");
  double worst_uc = 0.0, worst_J = 0.0, worst_prof = 0.0, B_far = 0.0;
  std::vector<double> lx, lu;
  for (double xd : {12.5, 15.0, 17.5, 20.0, 22.5, 25.0, 27.5}) {
    const double x = xd * d, uc = ux(x, 0.0), uc_exact = 3 * K / (8 * M_PI * nu_eff * x);
    // momentum flux 2π ∫ ρ u_x² r dr (trapezoid, 2000 intervals), profile error to r = 3 r_1/2
    const int nr = 2000;
    double J = 0.0, prof = 0.0, rhalf = 0.0;
    double prev = 0.0;
    for (int k = 0; k <= nr; ++k) {
      const double rr = R * k / nr, u = ux(x, rr), f = 2 * M_PI * rho * u * u * rr;
      J += (k == 0 || k == nr ? 0.5 : 1.0) * f * R / nr;
      const double xi = c * rr / (nu_eff * x);
      if (xi < 3 * 1.287) prof = std::max(prof, std::abs(u / uc - 1 / std::pow(1 + xi * xi / 4, 2)));
      if (k > 0 && prev >= 0.5 * uc && u < 0.5 * uc)
        rhalf = rr - R / nr * (0.5 * uc - u) / (prev - u);
      prev = u;
    }
    const double B = uc * x / (Ue * d);  // U_e/u_c = x/(B d)
    std::printf("  %6.1f %10.5f %10.5f %8.3f %10.5f %8.4f %10.4f\n", xd, uc, uc_exact, B, J / (rho * K),
                prof, rhalf / x);
    if (xd >= 20.0) B_far += B / 4;  // the mean over x = 20..27.5 d
    worst_uc = std::max(worst_uc, std::abs(uc / uc_exact - 1));
    worst_J = std::max(worst_J, std::abs(J / (rho * K) - 1));
    worst_prof = std::max(worst_prof, prof);
    lx.push_back(std::log(x));
    lu.push_back(std::log(uc));
  }
  // decay exponent: least-squares slope of log u_c against log x
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < lx.size(); ++i) {
    mx += lx[i] / lx.size();
    my += lu[i] / lx.size();
  }
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < lx.size(); ++i) {
    sxy += (lx[i] - mx) * (lu[i] - my);
    sxx += (lx[i] - mx) * (lx[i] - mx);
  }
  const double slope = sxy / sxx;
  std::printf("  B (x = 20..27.5 d) = %.3f, closed form B = 3 U_e d/(32 nu_eff) = %.3f; decay exponent "
              "%.3f; worst |u_c/exact - 1| %.2e, |J/J_in - 1| %.2e, profile %.2e\n",
              B_far, B_exact, slope, worst_uc, worst_J, worst_prof);
  // Schlichting's solution is the boundary-layer limit: the full equations differ by O(S²),
  // S = r_1/2/x ≈ 0.1 (1 %), and P1 on ~10 cells per half-width adds O((h/r_1/2)²) ≈ 1 %:
  // 3 % on u_c (hence on B), the profile (in units of u_c) and the momentum flux; the decay
  // exponent −1 within 0.03.
  CHECK(worst_uc < 0.03);
  CHECK(std::abs(B_far / B_exact - 1) < 0.03);
  CHECK(worst_J < 0.03);
  CHECK(worst_prof < 0.03);
  CHECK(std::abs(slope + 1.0) < 0.03);
}
