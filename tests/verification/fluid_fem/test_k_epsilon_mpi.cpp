// Distributed k–ε transport: the same problem on MPI_COMM_WORLD (ctest runs it with
// `mpirun -n 2`) and on MPI_COMM_SELF on each rank gives the same k and ε to solver tolerance.
// Tolerance: max |φ_P − φ_1| ≤ 1e-7 max |φ| — the scalar solves stop at rtol 1e-10 (GMRES +
// ILU on one rank, block Jacobi/ILU on two: different iterates), times condition numbers of
// the mass + transport matrices up to ~1e3. Cases: 2D axisymmetric with Pope's term (inflow,
// axis, wall, open top with backflow), time steps; 3D box (inflow, walls, open outlet with
// backflow), time steps. Smooth data (no node takes the monotone bound: the selection is a
// switch, which solver round-off could flip).
#include <cmath>
#include <cstdio>

#include "fluid_fem/turbulence_k_epsilon.h"
#include "tests/verification/fluid_fem/fluid_test_util.h"

using namespace fluid_test;
using sortflow::Index;
using sortflow::Mesh;
using sortflow::Vec3;

namespace {

std::vector<double> run(const Mesh& mesh, bool axi, MPI_Comm comm, long& bounded) {
  using namespace sortflow::fluid;
  const int dim = mesh.dim();
  KEpsilonOptions o;
  o.density = 1.0;
  o.viscosity = 1e-3;
  o.axisymmetric = axi;
  o.pope_correction = axi;
  o.ambient_k = 0.5;
  o.ambient_epsilon = 0.6;
  for (const auto& g : box_groups(dim)) {
    KEpsilonBoundary bc;
    bc.group = g;
    bc.kind = KEpsilonBoundaryKind::wall;
    if (g == "left") {
      bc.kind = KEpsilonBoundaryKind::inflow;
      bc.values = [](const Vec3& x) {
        return std::array<double, 2>{1.0 + 0.5 * std::cos(M_PI * x[1]), 1.0 + 0.3 * x[1]};
      };
    }
    if (g == "right" || (axi && g == "top")) bc.kind = KEpsilonBoundaryKind::open;
    if (axi && g == "bottom") bc.kind = KEpsilonBoundaryKind::symmetry;
    o.boundaries.push_back(bc);
  }
  KEpsilon ke(mesh, o, comm);
  std::vector<Vec3> u(mesh.n_nodes());
  for (std::size_t i = 0; i < u.size(); ++i) {
    const Vec3& x = mesh.node(static_cast<Index>(i));
    // backflow through the top (axisymmetric) / the outlet's upper part (3D)
    u[i] = Vec3(1.0 - 0.8 * x[1] * x[1], (axi ? 0.4 : 0.1) * x[1] * std::sin(M_PI * x[0]),
                dim == 3 ? 0.1 * x[2] : 0.0);
  }
  ke.set_state(std::vector<double>(mesh.n_nodes(), 1.0), std::vector<double>(mesh.n_nodes(), 1.0));
  bounded = 0;
  for (int s = 0; s < 4; ++s) {
    const KEpsilonReport r = ke.step(u, 0.1);
    REQUIRE(r.converged);
    REQUIRE(r.min_k > 0);
    REQUIRE(r.min_epsilon > 0);
    bounded += r.n_bounded_k + r.n_bounded_epsilon;
  }
  std::vector<double> out = ke.k();
  out.insert(out.end(), ke.epsilon().begin(), ke.epsilon().end());
  return out;
}

void compare(const Mesh& mesh, bool axi, const char* label) {
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  long bp = 0, b1 = 0;
  const std::vector<double> a = run(mesh, axi, MPI_COMM_WORLD, bp);
  const std::vector<double> b = run(mesh, axi, MPI_COMM_SELF, b1);
  double diff = 0, scale = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff = std::max(diff, std::abs(a[i] - b[i]));
    scale = std::max(scale, std::abs(b[i]));
  }
  double dmax = 0;
  MPI_Allreduce(&diff, &dmax, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  if (rank() == 0)
    std::printf(
        "%s: %d ranks vs 1 (%zu nodes): max |phi_P - phi_1| = %.2e (max |phi| = %.2e), "
        "bounded %ld / %ld\n",
        label, size, mesh.n_nodes(), dmax, scale, bp, b1);
  CHECK(size == 2);
  CHECK(bp == 0);
  CHECK(b1 == 0);
  CHECK(dmax <= 1e-7 * scale);
}

}  // namespace

TEST_CASE("k-epsilon: 2 ranks = 1 rank, 2D axisymmetric", "[verification][mpi]") {
  compare(sortflow::make_box_mesh(2, {24, 12, 1}, Vec3(2.0, 1.0, 0)), true, "2D axisymmetric");
}

TEST_CASE("k-epsilon: 2 ranks = 1 rank, 3D", "[verification][mpi]") {
  compare(sortflow::make_box_mesh(3, {8, 5, 5}, Vec3(2.0, 1.0, 1.0)), false, "3D box");
}
