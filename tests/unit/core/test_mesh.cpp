// Meshes: structured boxes, gmsh .geo meshing with parameter overrides, physical groups,
// outward normals, renumbering.
#include <catch2/catch.hpp>

#include <cmath>
#include <numeric>

#include "core/input_error.h"
#include "core/mesh.h"

using namespace sortflow;

static std::string src(const std::string& rel) {
  const char* root = std::getenv("SORTFLOW_SOURCE_DIR");
  return std::string(root ? root : ".") + "/" + rel;
}

static double total(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }

TEST_CASE("structured 2D box: volumes, boundary measures, outward normals", "[mesh]") {
  Mesh m = make_box_mesh(2, {4, 3, 0}, Vec3(2.0, 1.5, 0.0));
  CHECK(m.n_nodes() == 20);
  CHECK(m.n_cells() == 24);
  double vol = 0;
  for (std::size_t c = 0; c < m.n_cells(); ++c) {
    CHECK(m.cell_volume(c) > 0);
    vol += m.cell_volume(c);
  }
  CHECK(vol == Approx(3.0).epsilon(1e-14));
  CHECK(total(m.nodal_volume()) == Approx(3.0).epsilon(1e-14));
  const auto* left = m.boundary("left");
  REQUIRE(left);
  CHECK(total(left->facet_measure) == Approx(1.5));
  for (const auto& n : left->facet_normal) CHECK((n - Vec3(-1, 0, 0)).norm() < 1e-14);
  for (const auto& n : m.boundary("top")->facet_normal) CHECK((n - Vec3(0, 1, 0)).norm() < 1e-14);
}

TEST_CASE("structured 3D box: Kuhn tetrahedra conform, faces matched", "[mesh]") {
  Mesh m = make_box_mesh(3, {3, 4, 5}, Vec3(1.0, 2.0, 3.0));
  CHECK(m.n_cells() == 6 * 60);
  double vol = 0;
  for (std::size_t c = 0; c < m.n_cells(); ++c) vol += m.cell_volume(c);
  CHECK(vol == Approx(6.0).epsilon(1e-13));
  double area = 0;
  for (const auto& g : m.boundaries()) area += total(g.facet_measure);
  CHECK(area == Approx(2 * (1 * 2 + 2 * 3 + 1 * 3)).epsilon(1e-13));
  for (const auto& n : m.boundary("back")->facet_normal) CHECK((n - Vec3(0, 0, 1)).norm() < 1e-14);
  // Closed surface: the sum of n dA is zero.
  Vec3 s = Vec3::Zero();
  for (const auto& g : m.boundaries())
    for (std::size_t i = 0; i < g.n_facets(); ++i) s += g.facet_normal[i] * g.facet_measure[i];
  CHECK(s.norm() < 1e-12);
}

TEST_CASE("renumbering reduces the bandwidth", "[mesh]") {
  Mesh m = make_box_mesh(3, {8, 8, 8}, Vec3(1, 1, 1));
  Index bw = m.bandwidth();
  // Lexicographic numbering of an 8^3 box has bandwidth 9*9+9+1 = 91; RCM must do better.
  CHECK(bw < 91);
}

TEST_CASE("gmsh .geo meshed at load with -setnumber overrides", "[mesh][gmsh]") {
  Mesh coarse = load_mesh({src("meshes/test_square.geo"), {{"lc", 0.2}}, 1.0});
  Mesh fine = load_mesh({src("meshes/test_square.geo"), {{"lc", 0.05}, {"width", 2.0}}, 1.0});
  CHECK(coarse.dim() == 2);
  CHECK(fine.n_cells() > 4 * coarse.n_cells());
  double vol = 0;
  for (std::size_t c = 0; c < fine.n_cells(); ++c) vol += fine.cell_volume(c);
  CHECK(vol == Approx(2.0).epsilon(1e-12));  // width overridden to 2
  CHECK(fine.boundary_names() == std::vector<std::string>{"bottom", "left", "right", "top"});  // by name
  CHECK(total(fine.boundary("bottom")->facet_measure) == Approx(2.0).epsilon(1e-12));
  CHECK(fine.domain_groups() == std::vector<std::string>{"fluid"});
}

TEST_CASE("gmsh 3D box with named groups", "[mesh][gmsh]") {
  Mesh m = load_mesh({src("meshes/test_box.geo"), {{"lc", 0.25}, {"ly", 2.0}}, 1.0});
  CHECK(m.dim() == 3);
  double vol = 0;
  for (std::size_t c = 0; c < m.n_cells(); ++c) vol += m.cell_volume(c);
  CHECK(vol == Approx(2.0).epsilon(1e-12));
  CHECK(total(m.boundary("sides")->facet_measure) == Approx(8.0).epsilon(1e-12));
  for (const auto& n : m.boundary("top")->facet_normal) CHECK((n - Vec3(0, 1, 0)).norm() < 1e-12);
}

TEST_CASE("missing or wrong mesh files are input errors", "[mesh]") {
  CHECK_THROWS_AS(load_mesh({"/nonexistent/x.msh", {}, 1.0}), InputError);
  CHECK_THROWS_AS(load_mesh({src("CMakeLists.txt"), {}, 1.0}), InputError);
}

TEST_CASE("an error raised while gmsh meshes is an input error naming the parameters", "[mesh][gmsh]") {
  // gmsh meshes curves in an OpenMP region, where its exceptions would terminate the process:
  // load_mesh has it log the error and reports it. A negative size is refused by gmsh.
  try {
    load_mesh({src("meshes/test_square.geo"), {{"lc", -1e308}}, 1.0});
    FAIL("a negative mesh size was accepted");
  } catch (const InputError& e) {
    const std::string what = e.what();
    CHECK(what.find("test_square.geo") != std::string::npos);
    CHECK(what.find("lc = -1e+308") != std::string::npos);
  }
  // gmsh keeps its last error across sessions: the next good mesh must not be refused with it.
  Mesh m = load_mesh({src("meshes/test_square.geo"), {{"lc", 0.2}}, 1.0});
  CHECK(m.n_cells() > 0);
}
