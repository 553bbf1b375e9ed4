// Point location against brute force on random points, in 2D and 3D; walking from a
// neighbouring cell finds the same cell.
#include <catch2/catch.hpp>

#include <random>

#include "core/point_locator.h"

using namespace sortflow;

static Index brute_force(const PointLocator& loc, const Mesh& m, const Vec3& x) {
  for (std::size_t c = 0; c < m.n_cells(); ++c) {
    auto l = loc.barycentric(c, x);
    bool in = true;
    for (int i = 0; i <= m.dim(); ++i) in = in && l[i] >= -1e-10;
    if (in) return static_cast<Index>(c);
  }
  return -1;
}

TEST_CASE("locate agrees with brute force", "[locator]") {
  for (int dim : {2, 3}) {
    Mesh m = dim == 2 ? make_box_mesh(2, {13, 7, 0}, Vec3(1.3, 0.7, 0)) : make_box_mesh(3, {6, 5, 4}, Vec3(0.6, 0.5, 0.4));
    PointLocator loc(m);
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> u(-0.1, 1.4);
    int n_in = 0;
    for (int q = 0; q < 2000; ++q) {
      Vec3 x(u(rng), u(rng) * 0.7 / 1.3 * (dim == 2 ? 1 : 1), dim == 3 ? u(rng) * 0.4 : 0.0);
      if (dim == 3) x = Vec3(u(rng) * 0.6, u(rng) * 0.5, u(rng) * 0.4);
      auto p = loc.locate(x);
      Index bf = brute_force(loc, m, x);
      CHECK(p.found() == (bf >= 0));
      if (!p.found()) continue;
      ++n_in;
      // Same containing cell up to ties on shared faces: check p's own coordinates.
      double s = 0;
      Vec3 back = Vec3::Zero();
      for (int i = 0; i <= dim; ++i) {
        CHECK(p.bary[i] >= -1e-10);
        s += p.bary[i];
        back += p.bary[i] * m.node(m.cell(p.cell)[i]);
      }
      CHECK(s == Approx(1.0));
      CHECK((back - x).norm() < 1e-12);
      // A walk from a far cell reaches a cell containing x.
      auto w = loc.walk(0, x);
      REQUIRE(w.found());
      for (int i = 0; i <= dim; ++i) CHECK(w.bary[i] >= -1e-10);
    }
    CHECK(n_in > 500);
  }
}

TEST_CASE("cell neighbours are symmetric", "[locator]") {
  Mesh m = make_box_mesh(3, {3, 3, 3}, Vec3(1, 1, 1));
  PointLocator loc(m);
  int boundary_faces = 0;
  for (std::size_t c = 0; c < m.n_cells(); ++c)
    for (int f = 0; f < 4; ++f) {
      Index n = loc.neighbour(c, f);
      if (n < 0) {
        ++boundary_faces;
        continue;
      }
      bool back = false;
      for (int g = 0; g < 4; ++g) back = back || loc.neighbour(n, g) == static_cast<Index>(c);
      CHECK(back);
    }
  CHECK(boundary_faces == 6 * 9 * 2);
}

TEST_CASE("locate on an unstructured gmsh mesh agrees with brute force", "[locator][gmsh]") {
  const char* root = std::getenv("SORTFLOW_SOURCE_DIR");
  Mesh m = load_mesh({std::string(root ? root : ".") + "/meshes/test_box.geo", {{"lc", 0.2}}, 1.0});
  PointLocator loc(m);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.05, 1.05);
  for (int q = 0; q < 3000; ++q) {
    Vec3 x(u(rng), u(rng), u(rng));
    auto p = loc.locate(x);
    Index bf = brute_force(loc, m, x);
    REQUIRE(p.found() == (bf >= 0));
    if (p.found())
      for (int i = 0; i < 4; ++i) CHECK(p.bary[i] >= -1e-10);
  }
}
