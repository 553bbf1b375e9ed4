// Units of the k–ε module (fluid_fem/turbulence_*.h): inflow values against hand numbers, the
// velocity-gradient invariants against closed forms (Pope's χ in an axisymmetric jet), the
// positive Jacobi sweep of ScalarSystem, the [turbulence] keys, and input checks.
#define CATCH_CONFIG_EXTERNAL_INTERFACES
#include <petscsys.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "core/input_error.h"
#include "fluid_fem/fluid_keys.h"
#include "fluid_fem/turbulence_k_epsilon.h"
#include "fluid_fem/turbulence_keys.h"
#include "fluid_fem/turbulence_scalar_system.h"

using namespace sortflow;
using namespace sortflow::fluid;

namespace {

struct PetscListener : Catch::TestEventListenerBase {
  using TestEventListenerBase::TestEventListenerBase;
  void testRunStarting(Catch::TestRunInfo const&) override { PetscInitializeNoArguments(); }
  void testRunEnded(Catch::TestRunStats const&) override { PetscFinalize(); }
};

Case load(const std::string& text) {
  auto dir = std::filesystem::temp_directory_path() / "sortflow_test_turbulence_keys";
  std::filesystem::create_directories(dir);
  auto p = dir / "c.toml";
  std::ofstream(p) << text;
  CaseSchema s;
  declare_fluid_keys(s);
  declare_k_epsilon_keys(s);
  Case c = Case::parse(p, {});
  c.validate(s);
  return c;
}

const char* kBoundaries =
    "[boundary.nozzle]\nkind = \"inflow\"\n[boundary.plate]\nkind = \"wall\"\n"
    "[boundary.axis]\nkind = \"slip\"\n[boundary.far]\nkind = \"pressure\"\n";

}  // namespace

CATCH_REGISTER_LISTENER(PetscListener)

TEST_CASE("inflow k, eps from intensity and length scale: hand values", "[unit][turbulence]") {
  // I = 5 %, U = 100 m/s, l = 0.07 x 5 mm: k = 1.5 (5)^2 = 37.5 m^2/s^2,
  // eps = 0.09^0.75 37.5^1.5 / 3.5e-4 = 0.164317 x 229.640 / 3.5e-4 = 107810 m^2/s^3
  const auto v = KEpsilon::inflow_values(0.05, 100.0, 3.5e-4);
  CHECK(v[0] == Approx(37.5).epsilon(1e-14));
  CHECK(v[1] == Approx(107810.42).epsilon(1e-6));
}

TEST_CASE("velocity-gradient invariants: 2 D:D and Pope's tr(W W D)", "[unit][turbulence]") {
  // simple shear du/dy = g: 2 D:D = g^2, and in planar 2D tr(W W D) = -w^2 div u = 0
  Mat3 G = Mat3::Zero();
  G(0, 1) = 3.0;
  auto vi = velocity_invariants(G, 2);
  CHECK(vi.strain_squared == Approx(9.0).epsilon(1e-14));
  CHECK(vi.pope == Approx(0.0).margin(1e-14));
  // axisymmetric (x, r), incompressible: du/dx + dv/dr + v/r = 0; Pope (1978):
  // tr(W W D) = 1/4 (du/dr - dv/dx)^2 v/r
  const double ux = -0.3, vr = -0.5, hoop = 0.8, ur = 2.0, vx = 0.4;
  G.setZero();
  G(0, 0) = ux;
  G(0, 1) = ur;
  G(1, 0) = vx;
  G(1, 1) = vr;
  vi = velocity_invariants(G, 2, hoop);
  CHECK(vi.pope == Approx(0.25 * (ur - vx) * (ur - vx) * hoop).epsilon(1e-13));
  CHECK(vi.strain_squared ==
        Approx(2 * (ux * ux + vr * vr + hoop * hoop + 2 * 0.25 * (ur + vx) * (ur + vx)))
            .epsilon(1e-13));
  // 3D: rotation w about z plus axial stretching s along z: tr(W W D) = w^2 s (> 0: stretching)
  const double w = 1.5, s = 0.6;
  G.setZero();
  G(0, 1) = -w;
  G(1, 0) = w;
  G(0, 0) = G(1, 1) = -s / 2;
  G(2, 2) = s;
  CHECK(velocity_invariants(G, 3).pope == Approx(w * w * s).epsilon(1e-13));
}

TEST_CASE("ScalarSystem: the Jacobi sweep from the positive part is positive",
          "[unit][turbulence]") {
  // an M-matrix on the mesh graph: -1 per neighbour, (degree + 0.1) on the diagonal, b = 1;
  // the sweep starts from negative values
  const Mesh mesh = make_box_mesh(2, {3, 3, 1}, Vec3(1, 1, 0));
  const Index n = static_cast<Index>(mesh.n_nodes());
  const auto& off = mesh.adjacency_offsets();
  const auto& adj = mesh.adjacency();
  ScalarSystem sys(MPI_COMM_WORLD, n, off, adj);
  sys.begin();
  std::vector<double> diag(n);
  for (Index i = 0; i < n; ++i) {
    diag[i] = (off[i + 1] - off[i] - 1) + 0.1;
    for (Index k = off[i]; k < off[i + 1]; ++k)
      sys.values()[sys.offset(i, adj[k])] = adj[k] == i ? diag[i] : -1.0;
    sys.rhs()[i] = 1.0;
  }
  std::vector<double> x(n, 0.0);
  REQUIRE(sys.solve(x).converged);
  for (double v : x) CHECK(v > 0);
  std::vector<double> y(n, -5.0);
  sys.jacobi_sweep_from_positive_part(y);  // from x+ = 0: y = b / diag
  for (Index i = 0; i < n; ++i) CHECK(y[i] == Approx(1.0 / diag[i]).epsilon(1e-14));
  sys.jacobi_sweep_from_positive_part(x);  // the solution is a fixed point
  for (double v : x) CHECK(v > 0);
  CHECK(sys.solver_description() == "bcgs/ilu");
}

TEST_CASE("[turbulence] keys map the fluid's boundary kinds", "[unit][turbulence]") {
  const std::string head = "[mesh]\nfile = \"m.msh\"\n[turbulence]\n";
  KEpsilonSettings ks = read_k_epsilon_options(
      load(head + "length_scale = 3.5e-4\npope_correction = true\n" + kBoundaries), true);
  const KEpsilonOptions& o = ks.options;
  CHECK(o.axisymmetric);
  CHECK(o.pope_correction);
  CHECK(o.constants.c3 == 0.79);
  CHECK(o.ambient_k == 1e-6);
  CHECK(ks.steady_tolerance == 1e-6);
  REQUIRE(o.boundaries.size() == 4);
  CHECK(o.boundaries[0].kind == KEpsilonBoundaryKind::inflow);
  CHECK(o.boundaries[0].intensity == 0.05);
  CHECK(o.boundaries[0].length_scale == 3.5e-4);
  CHECK(o.boundaries[1].kind == KEpsilonBoundaryKind::wall);
  CHECK(o.boundaries[2].kind == KEpsilonBoundaryKind::symmetry);
  CHECK(o.boundaries[3].kind == KEpsilonBoundaryKind::open);
  // an inflow group needs a length scale (or given k and eps), named in the error
  CHECK_THROWS_WITH(read_k_epsilon_options(load(head + kBoundaries), false),
                    Catch::Contains("turbulence.length_scale") && Catch::Contains("nozzle"));
  ks = read_k_epsilon_options(load(head + "inflow_k = 2.0\ninflow_epsilon = 3.0\n" + kBoundaries),
                              false);
  CHECK(ks.options.boundaries[0].k == 2.0);
  CHECK(ks.options.boundaries[0].epsilon == 3.0);
  // out of range: the key, the value and the line
  try {
    load("[mesh]\nfile = \"m.msh\"\n[turbulence]\nintensity = 1.5\n");
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK_THAT(std::string(e.what()), Catch::Contains("turbulence.intensity") &&
                                          Catch::Contains("1.5") && Catch::Contains("c.toml:4"));
  }
}

TEST_CASE("KEpsilon checks groups and values before computing", "[unit][turbulence]") {
  const Mesh mesh = make_box_mesh(2, {2, 2, 1}, Vec3(1, 1, 0));
  KEpsilonOptions o;
  for (const char* g : {"left", "right", "bottom"}) {
    KEpsilonBoundary bc;
    bc.group = g;
    bc.kind = std::string(g) == "left" ? KEpsilonBoundaryKind::inflow : KEpsilonBoundaryKind::wall;
    o.boundaries.push_back(bc);
  }
  // "top" has no condition, the inflow has no length scale
  CHECK_THROWS_WITH(KEpsilon(mesh, o), Catch::Contains("'top'") && Catch::Contains("length_scale"));
  o.boundaries[0].length_scale = 0.01;
  KEpsilonBoundary top;
  top.group = "top";
  top.kind = KEpsilonBoundaryKind::open;
  o.boundaries.push_back(top);
  KEpsilon ke(mesh, o);
  CHECK(ke.k()[0] == o.ambient_k);
  CHECK(ke.nu_t()[0] == Approx(0.09 * 1e-12 / 1e-6));
  CHECK_THROWS_AS(ke.set_state(std::vector<double>(mesh.n_nodes(), -1.0),
                               std::vector<double>(mesh.n_nodes(), 1.0)),
                  std::invalid_argument);
}
