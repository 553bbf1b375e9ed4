// start_placement: grains that start overlapping an obstacle or behind a plane (unit).
#include <catch2/catch.hpp>

#include "contact_nscd/grain_system.h"
#include "contact_nscd/start_check.h"

using namespace sortflow;
using namespace sortflow::nscd;

TEST_CASE("grains behind a box face or overlapping a floor are found", "[unit][nscd]") {
  GrainSystem sys(3);
  const int box = sys.obstacles().add_group("box", 0);
  sys.obstacles().add_box_container(Vec3(0, 0, 0), Vec3(1, 1, 1), {"-x", "+x", "-y"}, box);
  const int floor = sys.obstacles().add_group("mesh_floor", 0);
  // a triangulated shelf at y = 0.5 over x, z in [2, 3] (outside the box: the box's +x face
  // has every shelf grain behind it, which is what the test also counts)
  sys.obstacles().add_triangle(Vec3(2, 0.5, 2), Vec3(2, 0.5, 3), Vec3(3, 0.5, 3), floor);
  sys.obstacles().add_triangle(Vec3(2, 0.5, 2), Vec3(3, 0.5, 3), Vec3(3, 0.5, 2), floor);
  sys.obstacles().finalize();
  const double r = 0.05, tol = 1e-5;
  sys.grains().add(Vec3(0.5, 0.5, 0.5), r, 1000, 0);  // well inside: nothing
  sys.grains().add(Vec3(0.5, r - 1e-6, 0.5), r, 1000,
                   0);  // overlaps the floor by 1 µm < tol: nothing
  sys.grains().add(Vec3(0.5, r - 1e-3, 0.5), r, 1000, 0);        // overlaps the floor by 1 mm
  sys.grains().add(Vec3(-0.2, 0.5, 0.5), r, 1000, 0);            // behind the -x face
  sys.grains().add(Vec3(2.5, 0.5 + r - 2e-3, 2.6), r, 1000, 0);  // on the shelf, 2 mm deep
  const auto found = start_placement(sys, tol);
  REQUIRE(found.size() == 2);
  CHECK(found[0].group == "box");
  CHECK(found[0].overlapping == 1);
  CHECK(found[0].behind == 2);  // the grain at x = -0.2 and the shelf grain (x = 2.5 > 1)
  CHECK(found[0].deepest == Approx(1e-3).epsilon(1e-9));
  CHECK(found[1].group == "mesh_floor");
  CHECK(found[1].overlapping == 1);
  CHECK(found[1].behind == 0);
  CHECK(found[1].deepest == Approx(2e-3).epsilon(1e-9));
  const auto lines = describe(found);
  REQUIRE(lines.size() == 2);
  CHECK(lines[0].find("2 grain(s) start behind a plane") != std::string::npos);
  CHECK(lines[1].find("overlapping it (deepest 2 mm)") != std::string::npos);
}

TEST_CASE("a pile at rest on its floor raises no warning", "[unit][nscd]") {
  GrainSystem sys(2);
  const int box = sys.obstacles().add_group("box", 0);
  sys.obstacles().add_box_container(Vec3(0, 0, 0), Vec3(1, 1, 0), {"-x", "+x", "-y"}, box);
  sys.obstacles().finalize();
  for (int i = 0; i < 10; ++i) sys.grains().add(Vec3(0.05 + 0.1 * i, 0.05, 0), 0.05, 1000, 0);
  CHECK(start_placement(sys, 1e-6).empty());  // touching (gap 0) is not overlapping
}
