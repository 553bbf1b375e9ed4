// Unit tests of fluid_fem: the PETSc wrapper (options prefix, block layout, direct write),
// input checks of FluidSolver, point sampling, element-kernel identities, and the closed-form
// uniform-φ cell and facet kernels against the quadrature kernels.
#include <petscsys.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <stdexcept>

#include "core/input_error.h"
#include "fluid_fem/petsc_system.h"
#include "fluid_fem/vans_kernels.h"
#include "tests/verification/fluid_fem/fluid_test_util.h"

using namespace fluid_test;
using sortflow::Index;
using sortflow::Vec3;

TEST_CASE("PETSc options get the fluid_ prefix; the command line wins", "[unit][petsc]") {
  PetscSystem::insert_options(
      "-ksp_type gmres -fluid_pc_type jacobi -ksp_rtol 1e-7 -ksp_monitor_x");
  char buf[64];
  PetscBool set = PETSC_FALSE;
  PetscOptionsGetString(nullptr, nullptr, "-fluid_ksp_type", buf, sizeof buf, &set);
  CHECK(set);
  CHECK(std::string(buf) == "gmres");
  PetscOptionsGetString(nullptr, nullptr, "-fluid_pc_type", buf, sizeof buf, &set);
  CHECK(std::string(buf) == "jacobi");
  PetscReal rtol = 0;
  PetscOptionsGetReal(nullptr, nullptr, "-fluid_ksp_rtol", &rtol, &set);
  CHECK(rtol == Approx(1e-7));
  PetscOptionsHasName(nullptr, nullptr, "-fluid_ksp_monitor_x", &set);
  CHECK(set);
  CHECK_THROWS_AS(PetscSystem::insert_options("ksp_type gmres"), std::invalid_argument);
  for (const char* o :
       {"-fluid_ksp_type", "-fluid_pc_type", "-fluid_ksp_rtol", "-fluid_ksp_monitor_x"})
    PetscOptionsClearValue(nullptr, o);
}

TEST_CASE("block-CSR layout equals PETSc's and the KSP takes the options", "[unit][petsc]") {
  const sortflow::Mesh mesh = sortflow::make_box_mesh(2, {3, 2, 1}, Vec3(1, 1, 0));
  // AIJ with the default direct solver (MUMPS below direct_limit), BAIJ with GMRES + ILU
  struct Variant {
    MatrixFormat format;
    long direct_limit;
    const char* description;
  };
  for (const Variant& var : {Variant{MatrixFormat::aij, 150000, "preonly/lu(mumps), aij"},
                             Variant{MatrixFormat::baij, 0, "gmres/ilu, baij"},
                             Variant{MatrixFormat::automatic, 0, "gmres/ilu, baij"},
                             Variant{MatrixFormat::automatic, 150000, "preonly/lu(mumps), aij"}}) {
    INFO(var.description);
    PetscSystem sys(MPI_COMM_SELF, static_cast<Index>(mesh.n_nodes()), 3, mesh.adjacency_offsets(),
                    mesh.adjacency(), var.direct_limit, var.format);
    CHECK(sys.n_dofs() == 3 * static_cast<long>(mesh.n_nodes()));
    CHECK(sys.blocked() == (std::string(var.description).find("baij") != std::string::npos));
    // An identity plus two couplings between nodes 0 and 1, written through block offsets.
    sys.begin(true);
    auto entry = [&](Index i, Index j, int a, int c) -> double& {
      const long off = sys.block_offset(i, j);
      REQUIRE(off >= 0);
      return sys.values()[off + a * sys.row_step(i) + c * sys.col_step()];
    };
    for (Index i = 0; i < static_cast<Index>(mesh.n_nodes()); ++i) {
      for (int a = 0; a < 3; ++a) entry(i, i, a, a) = 2.0;
      for (int a = 0; a < 3; ++a) sys.residual()[i * 3 + a] = 2.0 * (i + 1);
    }
    entry(0, 1, 0, 0) = 1.0;                                                   // J(0, 3) = 1
    entry(0, 1, 1, 2) = 3.0;                                                   // J(1, 5) = 3
    CHECK(sys.block_offset(0, static_cast<Index>(mesh.n_nodes()) - 1) == -1);  // not neighbours
    const double norm = sys.end(true, {});
    CHECK(norm == Approx(2.0 * std::sqrt(3.0 * mesh.n_nodes() * (mesh.n_nodes() + 1) *
                                         (2.0 * mesh.n_nodes() + 1) / 6.0)));
    std::vector<double> dx;
    const LinearSolveResult r = sys.solve(dx);
    CHECK(r.converged);
    // 2 dx_i = 2 (i+1) except rows 0, 1: 2 dx_0 + dx_3 = 2, 2 dx_1 + 3 dx_5 = 2, dx_3 = dx_5 = 2
    CHECK(dx[0] == Approx(0.0).margin(1e-12));
    CHECK(dx[1] == Approx(-2.0));
    CHECK(dx[3] == Approx(2.0));
    CHECK(dx[5] == Approx(2.0));
    CHECK(sys.solver_description() == var.description);
    // J v
    std::vector<double> v(dx.size(), 1.0), Jv = sys.multiply(v);
    CHECK(Jv[0] == Approx(3.0));
    CHECK(Jv[1] == Approx(5.0));
    CHECK(Jv[2] == Approx(2.0));
  }
}

TEST_CASE("FluidSolver checks the boundary groups against the mesh", "[unit][input]") {
  const sortflow::Mesh mesh = sortflow::make_box_mesh(2, {2, 2, 1}, Vec3(1, 1, 0));
  FluidProblem pb;
  pb.boundaries = {wall("left", 10), wall("right", 10), wall("bottom", 10), wall("lid", 10)};
  try {
    FluidSolver s(mesh, pb);
    FAIL("no InputError");
  } catch (const sortflow::InputError& e) {
    REQUIRE(e.messages().size() == 2);
    CHECK(e.messages()[0].find("'lid'") != std::string::npos);
    CHECK(e.messages()[1].find("'top'") != std::string::npos);
  }
}

TEST_CASE("axisymmetric and eddy-viscosity inputs are checked", "[unit][input]") {
  FluidProblem pb;
  pb.geometry = FlowGeometry::axisymmetric;
  pb.properties.gravity = Vec3::Zero();
  pb.boundaries = {wall("left", 10), wall("right", 10), slip("bottom"), wall("top", 10),
                   wall("front", 10), wall("back", 10)};
  auto message = [](const sortflow::Mesh& mesh, const FluidProblem& p) -> std::string {
    try {
      FluidSolver s(mesh, p);
    } catch (const sortflow::InputError& e) {
      return e.messages().at(0);
    }
    return "";
  };
  // a 3D mesh
  CHECK(message(sortflow::make_box_mesh(3, {2, 2, 2}, Vec3(1, 1, 1)), pb).find("fluid.geometry") !=
        std::string::npos);
  pb.boundaries.resize(4);
  // gravity across the axis
  pb.properties.gravity = Vec3(0, -9.81, 0);
  const sortflow::Mesh square = sortflow::make_box_mesh(2, {2, 2, 1}, Vec3(1, 1, 0));
  CHECK(message(square, pb).find("fluid.gravity") != std::string::npos);
  pb.properties.gravity = Vec3::Zero();
  // a node at r < 0
  std::vector<Vec3> nodes(square.nodes());
  for (Vec3& x : nodes) x[1] -= 0.5;
  std::map<std::string, std::vector<Index>> facets;
  for (const auto& g : square.boundaries()) facets[g.name] = g.facet_nodes;
  const sortflow::Mesh shifted(2, nodes, std::vector<Index>(square.cell(0), square.cell(0) + 3 * square.n_cells()),
                               facets);
  CHECK(message(shifted, pb).find("y = r") != std::string::npos);
  // a valid one: u_r = 0 on the axis after set_state; no grains in this geometry
  FluidSolver s(square, pb);
  s.set_state(std::vector<Vec3>(square.n_nodes(), Vec3(1, 1, 0)), {});
  for (std::size_t i = 0; i < square.n_nodes(); ++i)
    CHECK(s.velocity(static_cast<Index>(i))[1] == (square.node(static_cast<Index>(i))[1] == 0.0 ? 0.0 : 1.0));
  CHECK_THROWS_AS(s.set_porosity(std::vector<double>(square.n_nodes(), 0.5), {}), std::invalid_argument);
  // ν_T: size and sign
  CHECK_THROWS_AS(s.set_eddy_viscosity(std::vector<double>(3, 0.1)), std::invalid_argument);
  CHECK_THROWS_AS(s.set_eddy_viscosity(std::vector<double>(square.n_nodes(), -0.1)), std::invalid_argument);
  s.set_eddy_viscosity(std::vector<double>(square.n_nodes(), 0.1));
  CHECK(s.eddy_viscosity().size() == square.n_nodes());
  s.set_eddy_viscosity({});
  CHECK(s.eddy_viscosity().empty());
  // the uniform closure's expression must stay >= 0
  FluidProblem pu;
  pu.boundaries = {wall("left", 10), wall("right", 10), wall("bottom", 10), wall("top", 10)};
  pu.turbulence = Turbulence::uniform;
  pu.eddy_viscosity = expr("0.1 - x");
  CHECK(message(square, pu).find("fluid.eddy_viscosity") != std::string::npos);
}

TEST_CASE("sample() interpolates P1 fields and their pressure gradient exactly", "[unit][sample]") {
  const sortflow::Mesh mesh = sortflow::make_box_mesh(3, {2, 3, 2}, Vec3(1, 2, 1));
  FluidProblem pb;
  for (const auto& g : box_groups(3)) pb.boundaries.push_back(wall(g, 10));
  FluidSolver s(mesh, pb);
  std::vector<Vec3> u(mesh.n_nodes());
  std::vector<double> p(mesh.n_nodes());
  for (std::size_t i = 0; i < u.size(); ++i) {
    const Vec3& x = mesh.node(static_cast<Index>(i));
    u[i] = Vec3(1 + x[0], 2 * x[1] - x[2], 3 * x[2]);
    p[i] = 5 - 2 * x[0] + 3 * x[1] + 0.5 * x[2];
  }
  s.set_state(u, p);
  const Index c = 7;
  const auto* cn = mesh.cell(c);
  const std::array<double, 4> l = {0.1, 0.2, 0.3, 0.4};
  Vec3 x = Vec3::Zero();
  for (int a = 0; a < 4; ++a) x += l[a] * mesh.node(cn[a]);
  const PointSample ps = s.sample(c, l);
  CHECK((ps.u - Vec3(1 + x[0], 2 * x[1] - x[2], 3 * x[2])).norm() < 1e-13);
  CHECK(ps.p == Approx(5 - 2 * x[0] + 3 * x[1] + 0.5 * x[2]));
  CHECK((ps.grad_p - Vec3(-2, 3, 0.5)).norm() < 1e-12);
  CHECK(ps.phi == Approx(1.0));
  CHECK_THROWS_AS(s.set_porosity(std::vector<double>(3, 1.0), {}), std::invalid_argument);
}

TEST_CASE("cell kernel: a uniform flow is conserved element-wise", "[unit][kernel]") {
  // u constant, p constant, no forces, steady: the strong residual is zero, so only the
  // Galerkin fluxes −∫ρ(u⊗u):∇w and −∫∇q·u remain, and they sum to zero over the nodes.
  CellData<3> c;
  // tetrahedron (0,0,0), e_x, e_y, e_z: ∇N_0 = −(1,1,1), ∇N_a = e_a
  c.grad << -1, 1, 0, 0, -1, 0, 1, 0, -1, 0, 0, 1;
  c.volume = 1.0 / 6;
  c.h = 1.0;
  for (int a = 0; a < 4; ++a) {
    c.u.col(a) = Eigen::Vector3d(0.3, -0.2, 0.1);
    c.hist.col(a).setZero();
    c.f.col(a).setZero();
    c.p[a] = 7.0;
    c.phi[a] = 1.0;
    c.phidot[a] = 0.0;
    c.gamma[a] = 0.0;
    c.x[a] = Vec3::Zero();
  }
  KernelParams k;
  k.rho = 1000;
  k.mu = 1e-3;
  ElemSystem<3> E;
  cell_kernel<3>(c, k, E, true);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double sum_p = 0.0;
  for (int a = 0; a < 4; ++a) {
    sum += E.ru.segment<3>(a * 3);
    sum_p += E.rp[a];
  }
  CHECK(sum.norm() < 1e-12);
  CHECK(std::abs(sum_p) < 1e-15);
  // node 1 (∇N_1 = e_x): −ρ u (u·e_x)|K| and −u_x |K|
  CHECK(E.ru[3] == Approx(-1000 * 0.3 * 0.3 / 6));
  CHECK(E.ru[4] == Approx(1000 * 0.2 * 0.3 / 6));
  CHECK(E.rp[1] == Approx(-0.3 / 6));
  // continuity is linear in u: its rows of the Jacobian reproduce it
  Eigen::Matrix<double, 12, 1> x;
  for (int a = 0; a < 4; ++a) x.segment<3>(a * 3) = c.u.col(a);
  const Eigen::Vector4d Kx = E.pu * x;
  for (int a = 0; a < 4; ++a) CHECK(Kx[a] == Approx(E.rp[a]).margin(1e-12));
}

namespace {

/// A random, positively oriented simplex (the unit simplex with its nodes moved by up to 0.2):
/// its shape-function gradients, volume and h = 0.9 in both the fast kernels' CellGeometry and
/// the quadrature kernels' CellData.
template <int D>
void random_cell(std::mt19937& gen, CellGeometry<D>& geo, CellData<D>& c) {
  constexpr int NB = D + 1;
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Eigen::Matrix<double, D, NB> x;
  x.setZero();
  for (int i = 0; i < D; ++i) x(i, i + 1) = 1.0;
  for (int a = 0; a < NB; ++a)
    for (int i = 0; i < D; ++i) x(i, a) += 0.2 * U(gen);
  Eigen::Matrix<double, D, D> J;
  for (int a = 1; a < NB; ++a) J.col(a - 1) = x.col(a) - x.col(0);
  const Eigen::Matrix<double, D, D> Gt = J.inverse().transpose();
  for (int i = 0; i < D; ++i) {
    double sum = 0.0;
    for (int a = 1; a < NB; ++a) {
      geo.grad[a * D + i] = c.grad(i, a) = Gt(i, a - 1);
      sum += Gt(i, a - 1);
    }
    geo.grad[i] = c.grad(i, 0) = -sum;
  }
  geo.volume = c.volume = std::abs(J.determinant()) / (D == 2 ? 2.0 : 6.0);
  geo.h = c.h = 0.9;
}

// cell_kernel_uniform against the quadrature kernel cell_kernel on one random cell with
// uniform φ (both τ_c branches, steady and transient, each stabilisation switched off once).
template <int D>
void compare_uniform_kernel(double mu, double alpha, bool pspg, bool supg, bool lsic) {
  constexpr int NB = D + 1, BS = D + 1, N = NB * BS;
  std::mt19937 gen(11 + D);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  CellGeometry<D> geo;
  CellData<D> c;
  random_cell<D>(gen, geo, c);
  UniformCellState<D> us;
  us.phi = 0.8;
  for (int a = 0; a < NB; ++a) {
    for (int i = 0; i < D; ++i) {
      us.u[a][i] = c.u(i, a) = (i == 0 ? 1.5 : 0.0) + 0.5 * U(gen);
      us.hist[a][i] = c.hist(i, a) = 10.0 * U(gen);
      us.f[a][i] = c.f(i, a) = 3.0 * U(gen);
    }
    us.p[a] = c.p[a] = U(gen);
    us.phidot[a] = c.phidot[a] = 0.1 * U(gen);
    c.phi[a] = us.phi;
    c.gamma[a] = 0.0;
    c.x[a] = Vec3::Zero();
  }
  KernelParams k;
  k.rho = 1.3;
  k.mu = mu;
  k.gravity = Vec3(0.3, -9.81, D == 3 ? 0.2 : 0.0);
  k.alpha = alpha;
  k.inv_dt = alpha;
  k.stab.pspg = pspg;
  k.stab.supg = supg;
  k.stab.lsic = lsic;
  ElemSystem<D> E;
  ElemBlock<D> ref, fast;
  cell_kernel<D>(c, k, E, true);
  interlace<D>(E, ref, true);
  cell_kernel_uniform<D>(geo, us, k, fast, true);
  double rmax = 0.0, kmax = 0.0, rerr = 0.0, kerr = 0.0;
  for (int i = 0; i < N; ++i) {
    rmax = std::max(rmax, std::abs(ref.r[i]));
    rerr = std::max(rerr, std::abs(ref.r[i] - fast.r[i]));
  }
  for (int i = 0; i < N * N; ++i) {
    kmax = std::max(kmax, std::abs(ref.K[i]));
    kerr = std::max(kerr, std::abs(ref.K[i] - fast.K[i]));
  }
  INFO("D = " << D << ", mu = " << mu << ", alpha = " << alpha << ": residual " << rerr << " / "
              << rmax << ", Jacobian " << kerr << " / " << kmax);
  CHECK(rerr <= 1e-13 * rmax);
  CHECK(kerr <= 1e-13 * kmax);
  // the residual-only call gives the same residual
  ElemBlock<D> res_only;
  cell_kernel_uniform<D>(geo, us, k, res_only, false);
  for (int i = 0; i < N; ++i) CHECK(res_only.r[i] == fast.r[i]);
}

// facet_kernel_uniform against the quadrature kernel facet_kernel, on every facet of one
// random cell with uniform φ, for each boundary kind; the upwinded terms are given mixed
// signs over the facet's quadrature points ((u·n)⁺ on pressure, (u_Γ·n)± on inflow).
template <int D>
void compare_uniform_facet_kernel(BoundaryKind kind, bool symmetric) {
  constexpr int NB = D + 1, BS = D + 1, N = NB * BS;
  std::mt19937 gen(29 + D);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  CellGeometry<D> geo;
  CellData<D> c;
  random_cell<D>(gen, geo, c);
  KernelParams k;
  k.rho = 1.3;
  k.mu = 0.7;
  for (int opposite = 0; opposite < NB; ++opposite) {  // the facet opposite this node
    FacetData<D> fd;
    for (int j = 0, a = 0; a < NB; ++a)
      if (a != opposite) fd.local[j++] = a;
    // outward normal: −∇N_opposite / |∇N_opposite|; |F| = D |K| |∇N_opposite|
    Eigen::Matrix<double, D, 1> n = -c.grad.col(opposite);
    fd.measure = D * geo.volume * n.norm();
    n.normalize();
    FacetCondition bc;
    bc.kind = kind;
    bc.c_t = 30.0;
    bc.c_n = 50.0;
    bc.symmetric = symmetric;
    bc.normal = Vec3::Zero();
    bc.normal.head<D>() = n;
    bc.h_n = D * geo.volume / fd.measure;
    const double sign[3] = {0.5, -0.5, 0.2};
    for (int q = 0; q < 3; ++q) {
      Eigen::Matrix<double, D, 1> v;
      for (int i = 0; i < D; ++i) v[i] = U(gen);
      if (kind == BoundaryKind::inflow) v += (sign[q] - v.dot(n)) * n;  // u_Γ·n of both signs
      bc.value[q] = Vec3::Zero();
      bc.value[q].head<D>() = v;
      bc.p_ref[q] = U(gen);
    }
    UniformCellState<D> us;
    us.phi = 0.8;
    const double un_at[3] = {1.0, -1.0, 0.3};  // u·n at the facet nodes: (u·n)⁺ switches
    for (int a = 0; a < NB; ++a) {
      Eigen::Matrix<double, D, 1> u;
      for (int i = 0; i < D; ++i) u[i] = U(gen);
      for (int j = 0; j < D; ++j)
        if (fd.local[j] == a) u += (un_at[j] - u.dot(n)) * n;
      for (int i = 0; i < D; ++i) {
        us.u[a][i] = c.u(i, a) = u[i];
        us.hist[a][i] = c.hist(i, a) = 0.0;
        us.f[a][i] = c.f(i, a) = 0.0;
      }
      us.p[a] = c.p[a] = U(gen);
      us.phidot[a] = c.phidot[a] = 0.0;
      c.phi[a] = us.phi;
      c.gamma[a] = 0.0;
      c.x[a] = Vec3::Zero();
    }
    ElemSystem<D> E;
    E.zero(true);
    ElemBlock<D> ref, fast, res_only;
    facet_kernel<D>(c, fd, bc, k, E, true);
    interlace<D>(E, ref, true);
    std::fill(fast.r, fast.r + N, 0.0);
    std::fill(fast.K, fast.K + N * N, 0.0);
    res_only = fast;
    facet_kernel_uniform<D>(geo, us, fd, bc, k, fast, true);
    double rmax = 0.0, kmax = 0.0, rerr = 0.0, kerr = 0.0;
    for (int i = 0; i < N; ++i) {
      rmax = std::max(rmax, std::abs(ref.r[i]));
      rerr = std::max(rerr, std::abs(ref.r[i] - fast.r[i]));
    }
    for (int i = 0; i < N * N; ++i) {
      kmax = std::max(kmax, std::abs(ref.K[i]));
      kerr = std::max(kerr, std::abs(ref.K[i] - fast.K[i]));
    }
    INFO("D = " << D << ", kind " << to_string(kind) << (symmetric ? " (symmetric)" : "")
                << ", facet opposite " << opposite << ": residual " << rerr << " / " << rmax
                << ", Jacobian " << kerr << " / " << kmax);
    CHECK(rmax > 0.0);
    CHECK(kmax > 0.0);
    CHECK(rerr <= 1e-13 * rmax);
    CHECK(kerr <= 1e-13 * kmax);
    facet_kernel_uniform<D>(geo, us, fd, bc, k, res_only, false);
    for (int i = 0; i < N; ++i) CHECK(res_only.r[i] == fast.r[i]);
  }
}

}  // namespace

TEST_CASE("uniform-porosity cell kernel equals the quadrature kernel", "[unit][kernel]") {
  for (double mu : {0.5, 1e-4})      // low and high cell Reynolds number (τ_c branches)
    for (double alpha : {0.0, 50.0})  // steady, transient
    {
      compare_uniform_kernel<2>(mu, alpha, true, true, true);
      compare_uniform_kernel<3>(mu, alpha, true, true, true);
    }
  compare_uniform_kernel<3>(1e-3, 50.0, false, true, true);
  compare_uniform_kernel<3>(1e-3, 50.0, true, false, true);
  compare_uniform_kernel<3>(1e-3, 50.0, true, true, false);
  compare_uniform_kernel<2>(1e-3, 50.0, false, false, false);
}

TEST_CASE("uniform-porosity facet kernel equals the quadrature kernel", "[unit][kernel]") {
  for (BoundaryKind kind :
       {BoundaryKind::wall, BoundaryKind::slip, BoundaryKind::inflow, BoundaryKind::pressure})
    for (bool symmetric : {false, true}) {
      compare_uniform_facet_kernel<2>(kind, symmetric);
      compare_uniform_facet_kernel<3>(kind, symmetric);
    }
}

TEST_CASE("time tables interpolate, hold or repeat", "[unit][table]") {
  const auto dir = std::filesystem::temp_directory_path();
  { std::ofstream(dir / "pump.csv") << "# pump law\nt,u\n0, 0.0\n0.5; 1.0\n1.0 0.0\n"; }
  const TimeTable held = TimeTable::load((dir / "pump.csv").string(), "k");
  CHECK(held.size() == 3);
  CHECK(held(0.25) == Approx(0.5));
  CHECK(held(-1.0) == Approx(0.0));
  CHECK(held(2.0) == Approx(0.0));
  const TimeTable periodic = TimeTable::load((dir / "pump.csv").string(), "k", 1.0);
  CHECK(periodic(1.75) == Approx(0.5));
  CHECK(periodic(-0.25) == Approx(0.5));
  { std::ofstream(dir / "bad.csv") << "0 1\n0 2\n"; }
  CHECK_THROWS_AS(TimeTable::load((dir / "bad.csv").string(), "k"), sortflow::InputError);
  CHECK_THROWS_AS(TimeTable::load((dir / "none.csv").string(), "k"), sortflow::InputError);
}

TEST_CASE("an inflow table drives the boundary flux", "[unit][table]") {
  const sortflow::Mesh mesh = sortflow::make_box_mesh(2, {4, 4, 1}, Vec3(1, 1, 0));
  FluidProblem pb;
  pb.boundaries = {wall("left", 100), wall("right", 100), inflow("bottom", "0"),
                   pressure("top", "0")};
  pb.boundaries[2].normal_velocity_table = TimeTable({0.0, 1.0}, {0.0, 0.2});
  FluidSolver s(mesh, pb);
  s.step(0.5);
  double bottom = 0, top = 0;
  for (const auto& b : s.boundary_fluxes()) {
    if (b.group == "bottom") bottom = b.flux;
    if (b.group == "top") top = b.flux;
  }
  CHECK(bottom == Approx(-0.1));  // u_in(0.5) = 0.1 over a unit length, into the domain
  CHECK(top == Approx(0.1).epsilon(1e-8));
}
