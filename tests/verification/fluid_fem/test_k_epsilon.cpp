// Verification of the k–ε transport (fluid_fem/turbulence_k_epsilon.h).
//
// 1. Manufactured solutions, frozen velocity, the full nonlinear model (ν_T = C_μ k²/ε from
//    the discrete k, ε, production from the P1 velocity, ambient sustaining terms), steady
//    (Picard iterations, dt = ∞, to a relative change of 1e-10): 2D planar and 3D (Pope's term
//    on in 3D), and axisymmetric (Pope's term on, axis = symmetry group, r-weighted norms).
//    Dirichlet data on the inflow-kind groups, the outlet x = 1 open (zero diffusive flux; the
//    exact fields have ∂_x k = ∂_x ε = 0 there and u·n > 0, so no backflow term). ρ = 1,
//    μ = 0.01, |u| ≈ 1, ν_T ≈ 0.075: mesh Péclet numbers ≤ 1.6, SUPG active but small.
//    Expected (P1, smooth solution): L2 error O(h²), H1 seminorm O(h). Asserted on the two
//    finest meshes: L2 rate in [1.8, 2.3], H1 rate in [0.9, 1.2] (2D: n = 8..64; axisymmetric:
//    same; 3D: n = 4, 8, 16, pre-asymptotic, L2 rate ≥ 1.7). The positivity bound must be
//    inactive (no bounded node) on the two finest meshes: the SUPG solution is already
//    within a few % of the exact, strictly positive field, far above ½ of the monotone one.
// 2. Decaying homogeneous turbulence (u = 0, uniform k₀ = ε₀ = 1, walls, no sustaining
//    terms): closed form k(t) = k₀ (1 + (C₂−1) ε₀ t/k₀)^(−1/(C₂−1)),
//    ε(t) = ε₀ (1 + (C₂−1) ε₀ t/k₀)^(−C₂/(C₂−1)), at T = 2 k₀/ε₀ with Δt = T/20..T/160.
//    Linearised implicit Euler is first order: rates on the two finest Δt in [0.85, 1.15]; at Δt =
//    T/160 the relative error of k below 2 % and of ε below 6 % (estimate before the run: implicit
//    Euler on y' = −λ y has relative error ≈ ½ Δt ∫λ² dt; ∫(ε/k)² dt ≈ 0.7 for k, times
//    ≈ C₂² for ε: 0.4 % and 1.6 %, with a factor ≤ 3 for the k–ε coupling).
//    With the sustaining terms on, still air at (k_a, ε_a) stays there to round-off.
// 3. Positivity under a discontinuous inflow (k and ε jump by 10⁶ across the inlet), strong
//    convection (ν = 10⁻⁵): the SUPG solution undershoots (it is not monotone), so the bound
//    must act on some nodes, and k, ε > 0 everywhere after every step. Pseudo-time (Δt = 0.05,
//    flow-through time 1) to a steady state: the bound is continuous in φ_H, so the iteration
//    must reach a relative change ≤ 1e-10 within 300 steps with bounded nodes present (a first
//    version that switched bounded nodes to φ_L stalled at 1e-3: a limit cycle).
// 4. A frozen round-jet velocity field on a jet-sized axisymmetric mesh (14.7k nodes), with and
//    without Pope's term: 60 pseudo-time steps, k, ε > 0 and every solve converged; the time
//    per step is printed. No steady state is asserted: with the velocity frozen, production
//    in the shear layer is not limited by the mean flow's response (homogeneous-shear growth:
//    the relative change settles at a constant ≈ 3 % per step, an exponential growth), so the
//    steady jet is a test of the coupled loop.
// k, ε > 0 is checked after every solve of every test.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "fluid_fem/turbulence_k_epsilon.h"
#include "tests/verification/fluid_fem/fluid_test_util.h"

using namespace fluid_test;
using sortflow::Index;
using sortflow::Mesh;
using sortflow::Vec3;

namespace {

using ScalarField = std::function<double(const Vec3&)>;
using VectorField = std::function<Vec3(const Vec3&)>;

/// The manufactured problem: exact k, ε, frozen u and the model's constants.
struct KeManufactured {
  int dim = 2;
  bool axi = false, pope = false;
  double nu = 0.01, ka = 1e-3, ea = 1e-3;  // ambient values: small, sustaining terms on
  sortflow::fluid::KEpsilonConstants C;
  ScalarField k, e;
  VectorField u;

  /// ∇f by central differences (step 1e-4: error ~1e-8).
  Vec3 grad(const ScalarField& f, const Vec3& x) const {
    Vec3 g = Vec3::Zero();
    for (int j = 0; j < dim; ++j) {
      Vec3 dx = Vec3::Zero();
      dx[j] = 1e-4;
      g[j] = (f(x + dx) - f(x - dx)) / 2e-4;
    }
    return g;
  }
  /// 2 D:D and tr(Ω Ω D) of the exact velocity (hoop term u_r/r if axisymmetric).
  void invariants(const Vec3& x, double& s2, double& xp) const {
    Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
    for (int j = 0; j < dim; ++j) {
      Vec3 dx = Vec3::Zero();
      dx[j] = 1e-4;
      G.col(j) = (u(x + dx) - u(x - dx)) / 2e-4;
    }
    if (dim == 2) G.row(2).setZero();
    if (axi) G(2, 2) = u(x)[1] / x[1];
    const Eigen::Matrix3d S = 0.5 * (G + G.transpose()), W = 0.5 * (G - G.transpose());
    s2 = 2.0 * (S.array() * S.array()).sum();
    xp = (W * W * S).trace();
  }
  /// s = u·∇φ − (1/r^a) ∇·(r^a Γ ∇φ) − R(φ): the source that makes (k, ε) exact.
  double source(bool is_k, const Vec3& x) const {
    const ScalarField& f = is_k ? k : e;
    const double sigma = is_k ? C.sigma_k : C.sigma_epsilon;
    auto gamma = [&](const Vec3& y) { return nu + C.c_mu * k(y) * k(y) / e(y) / sigma; };
    double div = 0.0;
    for (int j = 0; j < dim; ++j) {
      Vec3 dx = Vec3::Zero();
      dx[j] = 1e-4;
      div += (gamma(x + dx) * grad(f, x + dx)[j] - gamma(x - dx) * grad(f, x - dx)[j]) / 2e-4;
    }
    if (axi) div += gamma(x) / x[1] * grad(f, x)[1];
    double s2 = 0, xp = 0;
    invariants(x, s2, xp);
    const double kk = k(x), ee = e(x), nut = C.c_mu * kk * kk / ee;
    const double R =
        is_k ? nut * s2 - ee + ea
             : C.c1 * C.c_mu * kk * s2 - C.c2 * ee * ee / kk + C.c2 * ea * ea / ka +
                   (pope ? C.c3 * std::clamp(std::pow(kk / ee, 3) * xp, -1.0, 1.0) * ee * ee / kk
                         : 0.0);
    return u(x).dot(grad(f, x)) - div - R;
  }
};

KeManufactured make_mms(int dim, bool axi) {
  const double pi = M_PI;
  KeManufactured m;
  m.dim = dim;
  m.axi = axi;
  m.pope = axi || dim == 3;
  if (dim == 2) {
    // even in y = r (∂_r = 0 on the axis), ∂_x = 0 at the outlet x = 1
    m.k = [pi](const Vec3& x) { return 1.0 + 0.5 * std::sin(pi * x[0] / 2) * std::cos(pi * x[1]); };
    m.e = [pi](const Vec3& x) { return 1.2 + 0.5 * std::cos(pi * x[0]) * std::cos(pi * x[1]); };
    m.u = [pi](const Vec3& x) {
      return Vec3(1.0 - 0.5 * x[1] * x[1], 0.5 * x[1] * std::sin(pi * x[0]), 0.0);
    };
  } else {
    m.k = [pi](const Vec3& x) {
      return 1.0 + 0.5 * std::sin(pi * x[0] / 2) * std::cos(pi * x[1]) * std::cos(pi * x[2]);
    };
    m.e = [pi](const Vec3& x) {
      return 1.2 + 0.5 * std::cos(pi * x[0]) * std::cos(pi * x[1]) * std::cos(pi * x[2]);
    };
    m.u = [pi](const Vec3& x) {
      return Vec3(1.0 - 0.5 * x[1] * x[1], 0.5 * x[1] * std::sin(pi * x[0]),
                  0.3 * x[2] * std::sin(pi * x[1]));
    };
  }
  return m;
}

struct KeErrors {
  double k_l2 = 0, k_h1 = 0, e_l2 = 0, e_h1 = 0;
  long bounded = 0;
  double min_k = 0, min_e = 0;
  int steps = 0;
};

/// L2 and H1-seminorm errors of a P1 nodal field (r-weighted if axisymmetric).
void field_errors(const Mesh& mesh, bool axi, const std::vector<double>& fh, const ScalarField& f,
                  double& l2, double& h1) {
  const int d = mesh.dim(), nb = d + 1;
  const auto rule = simplex_rule(d, 4);
  l2 = h1 = 0;
  for (Index c = 0; c < static_cast<Index>(mesh.n_cells()); ++c) {
    const Index* cn = mesh.cell(c);
    Eigen::Matrix3d J = Eigen::Matrix3d::Identity();
    for (int a = 1; a < nb; ++a)
      J.col(a - 1).head(d) = (mesh.node(cn[a]) - mesh.node(cn[0])).head(d);
    const Eigen::MatrixXd Ji = Eigen::MatrixXd(J.topLeftCorner(d, d)).inverse();
    Vec3 gh = Vec3::Zero();
    for (int a = 1; a < nb; ++a)
      for (int kk = 0; kk < d; ++kk) gh[kk] += (fh[cn[a]] - fh[cn[0]]) * Ji(a - 1, kk);
    for (const auto& q : rule) {
      Vec3 x = Vec3::Zero();
      double v = 0;
      for (int a = 0; a < nb; ++a) {
        x += q.bary[a] * mesh.node(cn[a]);
        v += q.bary[a] * fh[cn[a]];
      }
      const double w = q.weight * mesh.cell_volume(c) * (axi ? x[1] : 1.0);
      l2 += w * (f(x) - v) * (f(x) - v);
      for (int kk = 0; kk < d; ++kk) {
        Vec3 dx = Vec3::Zero();
        dx[kk] = 1e-5;
        const double g = (f(x + dx) - f(x - dx)) / 2e-5;
        h1 += w * (g - gh[kk]) * (g - gh[kk]);
      }
    }
  }
  l2 = std::sqrt(l2);
  h1 = std::sqrt(h1);
}

KeErrors solve_mms(const KeManufactured& m, int n, double local_time_scale = 0.0,
                   std::vector<double>* k_out = nullptr, std::vector<double>* e_out = nullptr) {
  using namespace sortflow::fluid;
  const int d = m.dim;
  const Mesh mesh = sortflow::make_box_mesh(d, {n, n, d == 3 ? n : 1}, Vec3(1, 1, 1));
  KEpsilonOptions o;
  o.density = 1.0;
  o.viscosity = m.nu;
  o.axisymmetric = m.axi;
  o.pope_correction = m.pope;
  o.ambient_k = m.ka;
  o.ambient_epsilon = m.ea;
  o.local_time_scale = local_time_scale;
  for (const auto& g : box_groups(d)) {
    KEpsilonBoundary bc;
    bc.group = g;
    if (g == "right") {
      bc.kind = KEpsilonBoundaryKind::open;
    } else if (m.axi && g == "bottom") {
      bc.kind = KEpsilonBoundaryKind::symmetry;  // the axis r = 0
    } else {
      bc.kind = KEpsilonBoundaryKind::inflow;
      bc.values = [m](const Vec3& x) { return std::array<double, 2>{m.k(x), m.e(x)}; };
    }
    o.boundaries.push_back(bc);
  }
  o.k_source = [m](const Vec3& x) { return m.source(true, x); };
  o.epsilon_source = [m](const Vec3& x) { return m.source(false, x); };
  KEpsilon ke(mesh, o);
  std::vector<Vec3> u(mesh.n_nodes());
  std::vector<double> k0(mesh.n_nodes(), 1.0), e0(mesh.n_nodes(), 1.2);
  for (std::size_t i = 0; i < u.size(); ++i) u[i] = m.u(mesh.node(static_cast<Index>(i)));
  ke.set_state(k0, e0);
  // Picard to steady state, checking positivity after every iteration
  KeErrors out;
  out.min_k = out.min_e = 1e300;
  for (int s = 0; s < 200; ++s) {
    const KEpsilonReport r = ke.step(u, std::numeric_limits<double>::infinity());
    REQUIRE(r.converged);
    out.min_k = std::min(out.min_k, r.min_k);
    out.min_e = std::min(out.min_e, r.min_epsilon);
    out.bounded = r.n_bounded_k + r.n_bounded_epsilon;  // of the last iteration
    out.steps = s + 1;
    if (std::max(r.change_k, r.change_epsilon) < 1e-10) break;
  }
  if (k_out) *k_out = ke.k();
  if (e_out) *e_out = ke.epsilon();
  field_errors(mesh, m.axi, ke.k(), m.k, out.k_l2, out.k_h1);
  field_errors(mesh, m.axi, ke.epsilon(), m.e, out.e_l2, out.e_h1);
  return out;
}

void convergence(int dim, bool axi, const std::vector<int>& ns, double l2_min) {
  const KeManufactured m = make_mms(dim, axi);
  std::vector<KeErrors> e;
  std::printf(
      "k-epsilon MMS %s%s\n   n  steps  |k|L2      |k|H1      |e|L2      |e|H1    bounded\n",
      dim == 3 ? "3D" : "2D", axi ? " axisymmetric" : (dim == 2 ? " planar" : ""));
  for (int n : ns) {
    e.push_back(solve_mms(m, n));
    const auto& x = e.back();
    std::printf("%4d %6d  %.3e  %.3e  %.3e  %.3e  %ld\n", n, x.steps, x.k_l2, x.k_h1, x.e_l2,
                x.e_h1, x.bounded);
    CHECK(x.min_k > 0);
    CHECK(x.min_e > 0);
  }
  for (std::size_t i = 1; i < e.size(); ++i)
    std::printf("  rates n=%d: k L2 %.1f H1 %.1f   eps L2 %.1f H1 %.1f\n", ns[i],
                rate(e[i - 1].k_l2, e[i].k_l2), rate(e[i - 1].k_h1, e[i].k_h1),
                rate(e[i - 1].e_l2, e[i].e_l2), rate(e[i - 1].e_h1, e[i].e_h1));
  const auto& c = e[e.size() - 2];
  const auto& f = e.back();
  for (double r : {rate(c.k_l2, f.k_l2), rate(c.e_l2, f.e_l2)}) {
    CHECK(r >= l2_min);
    CHECK(r <= 2.3);
  }
  for (double r : {rate(c.k_h1, f.k_h1), rate(c.e_h1, f.e_h1)}) {
    CHECK(r >= 0.9);
    CHECK(r <= 1.2);
  }
  CHECK(c.bounded == 0);
  CHECK(f.bounded == 0);
}

}  // namespace

TEST_CASE("k-epsilon manufactured solution, 2D planar: L2 O(h^2), H1 O(h)", "[ke_mms2d]") {
  convergence(2, false, {8, 16, 32, 64}, 1.8);
}

TEST_CASE("k-epsilon manufactured solution, axisymmetric with Pope's term", "[ke_mms_axi]") {
  convergence(2, true, {8, 16, 32, 64}, 1.8);
}

TEST_CASE("k-epsilon manufactured solution, 3D with Pope's term", "[ke_mms3d]") {
  convergence(3, false, {4, 8, 16}, 1.7);
}

// The local pseudo-time step (KEpsilonOptions::local_time_scale) adds ε/(c k)(φ − φⁿ) to each
// equation: it changes the iterates, not the discrete steady equations (it vanishes at φ = φⁿ).
// Both runs iterate to a relative change of 1e-10 per step, so their fields must agree to within
// that tolerance times the iteration's contraction factor: 1e-7 relative (max-norm) is a safe
// bound for a contraction of up to 0.999 per step.
TEST_CASE("k-epsilon local pseudo-time step: the same steady field", "[ke_local_dt]") {
  const KeManufactured m = make_mms(2, true);
  std::vector<double> k0, e0, k1, e1;
  const KeErrors a = solve_mms(m, 16, 0.0, &k0, &e0);
  const KeErrors b = solve_mms(m, 16, 1.0, &k1, &e1);
  std::printf("local pseudo-time: %d steps (global dt = inf) against %d (c = 1)\n", a.steps, b.steps);
  CHECK(b.min_k > 0);
  CHECK(b.min_e > 0);
  CHECK(b.steps < 200);
  double dk = 0, de = 0, mk = 0, me = 0;
  for (std::size_t i = 0; i < k0.size(); ++i) {
    dk = std::max(dk, std::abs(k1[i] - k0[i]));
    de = std::max(de, std::abs(e1[i] - e0[i]));
    mk = std::max(mk, std::abs(k0[i]));
    me = std::max(me, std::abs(e0[i]));
  }
  std::printf("  max |k1 - k0| / max k = %.2e, max |e1 - e0| / max e = %.2e\n", dk / mk, de / me);
  CHECK(dk / mk < 1e-7);
  CHECK(de / me < 1e-7);
}

namespace {

sortflow::fluid::KEpsilonOptions closed_box(int dim) {
  using namespace sortflow::fluid;
  KEpsilonOptions o;
  o.density = 1.0;
  o.viscosity = 1e-3;
  for (const auto& g : box_groups(dim)) {
    KEpsilonBoundary bc;
    bc.group = g;
    bc.kind = KEpsilonBoundaryKind::wall;
    o.boundaries.push_back(bc);
  }
  return o;
}

}  // namespace

TEST_CASE("k-epsilon decaying homogeneous turbulence: closed form, first order in time",
          "[ke_decay]") {
  using namespace sortflow::fluid;
  const double k0 = 1.0, e0 = 1.0, T = 2.0, c2 = KEpsilonConstants{}.c2;
  const double base = 1.0 + (c2 - 1.0) * e0 * T / k0;
  const double k_ex = k0 * std::pow(base, -1.0 / (c2 - 1.0));
  const double e_ex = e0 * std::pow(base, -c2 / (c2 - 1.0));
  for (int dim : {2, 3}) {
    const Mesh mesh = sortflow::make_box_mesh(dim, {4, 4, dim == 3 ? 4 : 1}, Vec3(1, 1, 1));
    KEpsilonOptions o = closed_box(dim);
    o.sustain_ambient = false;
    std::vector<double> ek, ee;
    std::printf("decay %dD: closed form k(T) = %.6f, eps(T) = %.6f\n", dim, k_ex, e_ex);
    for (int nsteps : {20, 40, 80, 160}) {
      KEpsilon ke(mesh, o);
      ke.set_state(std::vector<double>(mesh.n_nodes(), k0),
                   std::vector<double>(mesh.n_nodes(), e0));
      const std::vector<Vec3> u(mesh.n_nodes(), Vec3::Zero());
      for (int s = 0; s < nsteps; ++s) {
        const KEpsilonReport r = ke.step(u, T / nsteps);
        REQUIRE(r.converged);
        REQUIRE(r.min_k > 0);
        REQUIRE(r.min_epsilon > 0);
      }
      const auto [kmin, kmax] = std::minmax_element(ke.k().begin(), ke.k().end());
      // stays uniform, to the Krylov tolerance (rtol 1e-10 on the residual, times the
      // condition number of the mass + reaction + diffusion matrix, ~10-100)
      CHECK(*kmax - *kmin <= 1e-8 * *kmax);
      ek.push_back(std::abs(*kmax / k_ex - 1.0));
      const double e_num = ke.epsilon()[0];
      ee.push_back(std::abs(e_num / e_ex - 1.0));
      std::printf("  dt = T/%-4d k = %.6f (rel err %.2e)  eps = %.6f (rel err %.2e)\n", nsteps,
                  *kmax, ek.back(), e_num, ee.back());
    }
    for (std::size_t i = 1; i < ek.size(); ++i)
      std::printf("  rates: k %.2f eps %.2f\n", rate(ek[i - 1], ek[i]), rate(ee[i - 1], ee[i]));
    const std::size_t f = ek.size() - 1;  // asymptotic: the two finest steps
    CHECK(rate(ek[f - 1], ek[f]) >= 0.85);
    CHECK(rate(ek[f - 1], ek[f]) <= 1.15);
    CHECK(rate(ee[f - 1], ee[f]) >= 0.85);
    CHECK(rate(ee[f - 1], ee[f]) <= 1.15);
    CHECK(ek.back() < 0.02);
    CHECK(ee.back() < 0.06);
  }
}

TEST_CASE("k-epsilon: still air at the ambient values is an equilibrium", "[ke_decay]") {
  using namespace sortflow::fluid;
  const Mesh mesh = sortflow::make_box_mesh(2, {6, 6, 1}, Vec3(1, 1, 1));
  KEpsilonOptions o = closed_box(2);
  KEpsilon ke(mesh, o);
  const std::vector<Vec3> u(mesh.n_nodes(), Vec3::Zero());
  for (int s = 0; s < 20; ++s) ke.step(u, 0.5);
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    CHECK(ke.k()[i] == Approx(o.ambient_k).epsilon(1e-10));
    CHECK(ke.epsilon()[i] == Approx(o.ambient_epsilon).epsilon(1e-10));
  }
}

TEST_CASE("k-epsilon positivity under a discontinuous inflow", "[ke_positivity]") {
  using namespace sortflow::fluid;
  for (int dim : {2, 3}) {
    const int n = dim == 2 ? 40 : 10;
    const Mesh mesh = sortflow::make_box_mesh(dim, {n, n, dim == 3 ? n : 1}, Vec3(1, 1, 1));
    KEpsilonOptions o;
    o.density = 1.0;
    o.viscosity = 1e-5;
    for (const auto& g : box_groups(dim)) {
      KEpsilonBoundary bc;
      bc.group = g;
      bc.kind = KEpsilonBoundaryKind::symmetry;
      if (g == "right") bc.kind = KEpsilonBoundaryKind::open;
      if (g == "left") {
        bc.kind = KEpsilonBoundaryKind::inflow;
        // k jumps from 1 to the ambient 1e-6 across y = 0.5, eps likewise (nu_T = 0.09)
        bc.values = [](const Vec3& x) {
          return x[1] < 0.5 ? std::array<double, 2>{1.0, 1.0} : std::array<double, 2>{1e-6, 1e-6};
        };
      }
      o.boundaries.push_back(bc);
    }
    KEpsilon ke(mesh, o);
    std::vector<Vec3> u(mesh.n_nodes());
    for (std::size_t i = 0; i < u.size(); ++i) {
      const Vec3& x = mesh.node(static_cast<Index>(i));
      u[i] = Vec3(1.0 + 0.5 * x[1], 0.0, 0.0);  // sheared: production too
    }
    long bounded = 0;
    double min_k = 1e300, min_e = 1e300, change = 1.0;
    int steps = 0;
    for (; steps < 300 && change > 1e-10; ++steps) {
      const KEpsilonReport r = ke.step(u, 0.05);
      REQUIRE(r.converged);
      bounded += r.n_bounded_k + r.n_bounded_epsilon;
      min_k = std::min(min_k, r.min_k);
      min_e = std::min(min_e, r.min_epsilon);
      change = std::max(r.change_k, r.change_epsilon);
      REQUIRE(r.min_k > 0);
      REQUIRE(r.min_epsilon > 0);
    }
    std::printf(
        "positivity %dD: min k %.3e, min eps %.3e, bounded node-steps %ld, max nu_T %.3e, "
        "steady (change %.1e) after %d steps of 0.05\n",
        dim, min_k, min_e, bounded, *std::max_element(ke.nu_t().begin(), ke.nu_t().end()), change,
        steps);
    CHECK(change <= 1e-10);  // the bound is continuous in phi_H: a fixed point exists
    CHECK(bounded > 0);      // the SUPG undershoot was there and the bound handled it
  }
}

namespace {

/// The (x, r) half-plane [0, 60 d] × [0, 15 d] of a round jet (make_box_mesh, nx × nr cells),
/// its left side split into the nozzle exit (r < d/2) and the nozzle plate; "bottom" is the
/// axis, "top" and "right" the open far field.
Mesh jet_mesh(double d, int nx, int nr) {
  const Mesh box = sortflow::make_box_mesh(2, {nx, nr, 1}, Vec3(60 * d, 15 * d, 0));
  std::map<std::string, std::vector<Index>> facets;
  for (const auto& g : box.boundaries()) {
    for (std::size_t f = 0; f < g.n_facets(); ++f) {
      const Index a = g.facet_nodes[2 * f], b = g.facet_nodes[2 * f + 1];
      std::string name = g.name == "bottom" ? "axis" : (g.name == "left" ? "plate" : "far");
      if (g.name == "left" && std::max(box.node(a)[1], box.node(b)[1]) <= 0.5 * d + 1e-12)
        name = "nozzle";
      facets[name].push_back(a);
      facets[name].push_back(b);
    }
  }
  return Mesh(2, box.nodes(), box.cells(), facets);
}

}  // namespace

TEST_CASE("k-epsilon on a frozen round-jet field: positive, timings", "[ke_jet]") {
  // Air (ρ = 1.2, μ = 1.8e-5), d = 5 mm, U_e = 50 m/s (Re = 1.7e4); the frozen velocity is the
  // measured self-similar round jet (Hussein et al. 1994: U_e/u_c = (x − x₀)/(5.8 d), Gaussian
  // profile of half-width r½ = 0.094 (x − x₀), x₀ = −0.8 d), capped at U_e in the potential
  // core, u_r = 0. Nozzle: I = 5 %, ℓ = 0.07 d, U = the exit's bulk speed.
  using namespace sortflow::fluid;
  const double d = 5e-3, Ue = 50.0, dt = 20 * d / Ue;
  const Mesh mesh = jet_mesh(d, 240, 60);
  auto uc = [&](double x) { return Ue * std::min(1.0, 5.8 * d / (x + 0.8 * d)); };
  auto rhalf = [&](double x) { return std::max(0.5 * d, 0.094 * (x + 0.8 * d)); };
  std::vector<Vec3> u(mesh.n_nodes());
  for (std::size_t i = 0; i < u.size(); ++i) {
    const Vec3& x = mesh.node(static_cast<Index>(i));
    const double s = x[1] / rhalf(x[0]);
    u[i] = Vec3(uc(x[0]) * std::exp(-std::log(2.0) * s * s), 0.0, 0.0);
  }
  for (bool pope : {false, true}) {
    KEpsilonOptions o;
    o.axisymmetric = true;
    o.density = 1.2;
    o.viscosity = 1.8e-5;
    o.pope_correction = pope;
    KEpsilonBoundary nozzle, plate, axis, far;
    nozzle.group = "nozzle";
    nozzle.kind = KEpsilonBoundaryKind::inflow;
    nozzle.intensity = 0.05;
    nozzle.length_scale = 0.07 * d;
    plate.group = "plate";
    plate.kind = KEpsilonBoundaryKind::wall;
    axis.group = "axis";
    axis.kind = KEpsilonBoundaryKind::symmetry;
    far.group = "far";
    far.kind = KEpsilonBoundaryKind::open;
    o.boundaries = {nozzle, plate, axis, far};
    KEpsilon ke(mesh, o);
    const auto t0 = std::chrono::steady_clock::now();
    long bounded = 0, its = 0;
    const int n_steps = 60;
    for (int s = 0; s < n_steps; ++s) {
      const KEpsilonReport r = ke.step(u, dt);
      REQUIRE(r.converged);
      REQUIRE(r.min_k > 0);
      REQUIRE(r.min_epsilon > 0);
      bounded += r.n_bounded_k + r.n_bounded_epsilon;
      its += r.ksp_iterations;
    }
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf(
        "jet %s: %d steps of 20 d/U_e, %.1f ms/step (%zu nodes, %s, %.0f iterations per "
        "solve), bounded node-steps %ld, min k %.2e, max nu_T %.2e m^2/s\n",
        pope ? "with Pope" : "no Pope  ", n_steps, 1e3 * sec / n_steps, mesh.n_nodes(),
        ke.solver_description().c_str(), its / (4.0 * n_steps), bounded,
        *std::min_element(ke.k().begin(), ke.k().end()),
        *std::max_element(ke.nu_t().begin(), ke.nu_t().end()));
  }
}
