// Distributed assembly: the same problem solved on MPI_COMM_WORLD (run by ctest with
// `mpirun -n 2`) and on MPI_COMM_SELF on each rank must give the same solution to solver
// tolerance. 2D channel (inflow, pressure outlet, walls with a moving part, slip), non-uniform
// and time-varying φ, drag field, BDF2, full Newton; 3D box with the direct default and with
// GMRES + ASM/ILU from the options string.
#include <cmath>
#include <cstdio>

#include "tests/verification/fluid_fem/fluid_test_util.h"

using namespace fluid_test;
using sortflow::Index;
using sortflow::Vec3;

namespace {

std::vector<double> run(const sortflow::Mesh& mesh, MPI_Comm comm, const std::string& options) {
  const int dim = mesh.dim();
  FluidProblem pb;
  pb.properties.density = 1000.0;
  pb.properties.viscosity = 1e-2;
  pb.properties.gravity = Vec3(0, -9.81, 0);
  pb.scheme = TimeScheme::bdf2;
  pb.newton.rtol = 1e-10;
  pb.newton.atol = 1e-12;
  pb.petsc_options = options;
  pb.boundaries = {inflow("left", "0.05*4*y*(1-y)"), pressure("right", "9810*(1-y)"),
                   wall("bottom", 1000.0, {expr("0.02"), expr("0"), expr("0")}), slip("top")};
  if (dim == 3) {
    pb.boundaries.push_back(wall("front", 100.0));
    pb.boundaries.push_back(wall("back", 100.0));
  }
  FluidSolver s(mesh, pb, comm);
  if (rank() == 0 && comm == MPI_COMM_WORLD)
    std::printf("  solver %s\n", s.solver_description().c_str());
  const std::size_t n = mesh.n_nodes();
  std::vector<double> phi(n), phi_old(n), gamma(n);
  auto phi_at = [](const Vec3& x, double t) {
    return 0.8 + 0.1 * std::sin(5 * x[0] - 40 * t) * x[1];
  };
  for (std::size_t i = 0; i < n; ++i) {
    phi_old[i] = phi_at(mesh.node(static_cast<Index>(i)), 0);
    gamma[i] = 200.0 * mesh.node(static_cast<Index>(i))[0];
  }
  s.set_drag_coefficient(gamma);
  const double dt = 0.01;
  for (int k = 1; k <= 3; ++k) {
    for (std::size_t i = 0; i < n; ++i) phi[i] = phi_at(mesh.node(static_cast<Index>(i)), k * dt);
    s.set_porosity(phi, phi_old);
    s.step(dt);
    phi_old = phi;
  }
  return s.state();
}

void compare(const sortflow::Mesh& mesh, const std::string& options, const char* label) {
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const std::vector<double> a = run(mesh, MPI_COMM_WORLD, options);
  const std::vector<double> b = run(mesh, MPI_COMM_SELF, options);
  // velocity and pressure compared separately (the pressure is ~1e4 Pa, u ~ 0.05 m/s)
  const int bs = mesh.dim() + 1;
  double diff[2] = {0, 0}, scale[2] = {0, 0};
  for (std::size_t i = 0; i < a.size(); ++i) {
    const int k = (i % bs) == static_cast<std::size_t>(bs - 1) ? 1 : 0;
    diff[k] = std::max(diff[k], std::abs(a[i] - b[i]));
    scale[k] = std::max(scale[k], std::abs(b[i]));
  }
  double dmax[2];
  MPI_Allreduce(diff, dmax, 2, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  if (rank() == 0)
    std::printf(
        "%s: %d ranks vs 1 (%zu dofs): max |u_P - u_1| = %.2e (max |u| = %.2e), "
        "max |p_P - p_1| = %.2e (max |p| = %.2e)\n",
        label, size, a.size(), dmax[0], scale[0], dmax[1], scale[1]);
  CHECK(size == 2);
  CHECK(dmax[0] <= 1e-8 * scale[0]);
  CHECK(dmax[1] <= 1e-8 * scale[1]);
}

}  // namespace

TEST_CASE("2 ranks = 1 rank, 2D", "[verification][mpi]") {
  compare(sortflow::make_box_mesh(2, {24, 12, 1}, Vec3(2.0, 1.0, 0)), "", "2D channel, MUMPS");
}

TEST_CASE("2 ranks = 1 rank, 3D", "[verification][mpi]") {
  const auto mesh = sortflow::make_box_mesh(3, {8, 5, 5}, Vec3(2.0, 1.0, 1.0));
  compare(mesh, "", "3D box, default solver");
  compare(mesh, "-ksp_type gmres -pc_type asm -ksp_rtol 1e-12", "3D box, GMRES + ASM/ILU (BAIJ)");
  compare(mesh, "-ksp_type gmres -pc_type asm -ksp_rtol 1e-12 -mat_type aij",
          "3D box, GMRES + ASM/ILU, AIJ");
}
