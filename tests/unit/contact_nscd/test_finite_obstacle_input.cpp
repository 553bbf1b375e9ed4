// Finite obstacles as a case file gives them (grain_scene.h) and the start warnings about
// them (start_check.h): plates, walls and cylinders built from their keys, bad geometry
// refused with key and line before anything is computed, grains behind a one-sided wall or
// inside a plate or cylinder reported.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "contact_nscd/grain_scene.h"
#include "contact_nscd/start_check.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

Case load(const std::string& text, int dim = 3) {
  auto dir = std::filesystem::temp_directory_path() / "sortflow_test_finite_input";
  std::filesystem::create_directories(dir);
  auto p = dir / "c.toml";
  std::ofstream(p) << text;
  CaseSchema s;
  s.add("case.seed").integer().def_int(1);
  declare_grain_scene(s, SceneOptions{});
  Case c = Case::parse(p, {});
  c.validate(s);
  check_grain_scene(c, nullptr, dim, SceneOptions{});
  return c;
}

const std::string kSteel = R"([materials.steel]
density = 7800.0
)";

std::string plate(const std::string& edge1) {
  return kSteel + R"([obstacles.gate]
kind = "plate"
material = "steel"
corner = [0.1, 0.0, 0.0]
edge1 = )" +
         edge1 + R"(
edge2 = [0.0, 0.0, 0.2]
half_thickness = 0.001
driver = "translation"
velocity = [0.0, 0.0, 1.0]
t_start = 0.1
)";
}

const std::string kPulley = R"([obstacles.pulley]
kind = "cylinder"
material = "steel"
centre = [0.5, 0.0, -0.05]
axis = [0.0, 1.0, 0.0]
radius = 0.05
length = 0.2
driver = "rotation"
angular_velocity = [0.0, 20.0, 0.0]
[obstacles.back]
kind = "wall"
material = "steel"
corner = [0.0, 0.0, 0.0]
edge1 = [0.0, 0.1, 0.0]
edge2 = [0.0, 0.0, 0.1]
)";

}  // namespace

TEST_CASE("plates, walls and cylinders are read from their keys", "[unit][grain_scene][finite]") {
  const Case c = load(plate("[0.0, 0.1, 0.0]") + kPulley);
  GrainSystem sys(3);
  build_grain_scene(c, nullptr, SceneOptions{}, sys);
  const auto& f = sys.obstacles().finites();
  REQUIRE(f.size() == 3);
  CHECK(f[0].kind == FiniteKind::plate);
  CHECK(f[0].l1 == Approx(0.1));
  CHECK(f[0].half_thickness == Approx(0.001));
  CHECK((f[0].n - Vec3(1, 0, 0)).norm() < 1e-15);  // edge1 x edge2 = y x z
  CHECK(f[1].kind == FiniteKind::cylinder);
  CHECK(f[1].l1 == Approx(0.2));
  CHECK(f[1].l2 == Approx(0.05));
  CHECK(f[2].kind == FiniteKind::wall);
  // the pulley turns about its own axis: ω_y > 0 moves its top at ω R along +x
  const Vec3 top(0.5, 0.0, 0.0);
  const Vec3 u = sys.obstacles().point_velocity(f[1].group, top, Vec3::UnitZ(), 1e-3);
  CHECK((u - Vec3(20.0 * 0.05, 0, 0)).norm() < 1e-12);
  // the gate lifts from t_start = 0.1 s at 1 m/s
  sys.obstacles().update(0.3);
  const ObstacleContact g =
      sys.obstacles().contact(ContactKind::finite, 0, Vec3(0.2, 0.05, 0.25), 0.01);
  CHECK((g.n - Vec3(1, 0, 0)).norm() < 1e-12);  // over the face, which has moved up 0.2 m
  CHECK(g.gap == Approx(0.1 - 0.001 - 0.01).epsilon(1e-12));
}

TEST_CASE("bad finite obstacles are refused with key and line", "[unit][grain_scene][finite]") {
  CHECK_THROWS_WITH(load(plate("[0.0, 0.0, 0.0]")), Catch::Contains("obstacles.gate.edge1") &&
                                                        Catch::Contains("zero") &&
                                                        Catch::Contains("c.toml:"));
  CHECK_THROWS_WITH(load(plate("[0.0, 0.1, 0.1]")),
                    Catch::Contains("obstacles.gate.edge2") && Catch::Contains("orthogonal"));
  CHECK_THROWS_WITH(load(plate("[0.0, 0.1, 0.0]"), 2), Catch::Contains("3D"));
  std::string zero_radius = kSteel + kPulley;
  zero_radius.replace(zero_radius.find("radius = 0.05"), 13, "radius = 0.0");
  CHECK_THROWS_WITH(load(zero_radius),
                    Catch::Contains("obstacles.pulley.radius") && Catch::Contains("c.toml:8"));
  std::string no_axis_point = plate("[0.0, 0.1, 0.0]");
  no_axis_point.replace(no_axis_point.find("driver = \"translation\""), 22,
                        "driver = \"rotation\"");
  no_axis_point.replace(no_axis_point.find("velocity = [0.0, 0.0, 1.0]"), 26,
                        "angular_velocity = [0.0, 0.0, 1.0]");
  no_axis_point.replace(no_axis_point.find("t_start = 0.1"), 13, "");
  CHECK_THROWS_WITH(load(no_axis_point), Catch::Contains("axis_point"));
}

TEST_CASE("grains behind a one-sided wall or inside a plate or cylinder are reported",
          "[unit][nscd][finite]") {
  GrainSystem sys(3);
  const int wall = sys.obstacles().add_group("wall", 0);
  sys.obstacles().add_wall(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), wall);  // front +z
  const int plate = sys.obstacles().add_group("plate", 0);
  sys.obstacles().add_plate(Vec3(0, 0, 5), Vec3(1, 0, 0), Vec3(0, 1, 0), 0.0, plate);
  const int cyl = sys.obstacles().add_group("pulley", 0);
  sys.obstacles().add_cylinder(Vec3(0, 0, 10), Vec3::UnitY(), 1.0, 0.5, true, cyl);
  const double r = 0.05;
  sys.grains().add(Vec3(0.5, 0.5, r), r, 1000, 0);             // on the wall: nothing
  sys.grains().add(Vec3(0.5, 0.5, -0.3), r, 1000, 0);          // behind it, in its footprint
  sys.grains().add(Vec3(1.5, 0.5, -0.3), r, 1000, 0);          // behind its plane, off it: nothing
  sys.grains().add(Vec3(0.5, 0.5, 5 - r + 1e-3), r, 1000, 0);  // 1 mm into the plate from below
  sys.grains().add(Vec3(0.0, 0.0, 10.5 + r - 2e-3), r, 1000, 0);  // 2 mm into the pulley's side
  const auto found = start_placement(sys, 1e-6);
  REQUIRE(found.size() == 3);
  CHECK(found[0].group == "wall");
  CHECK(found[0].behind == 1);
  CHECK(found[0].overlapping == 0);
  CHECK(found[1].group == "plate");
  CHECK(found[1].overlapping == 1);
  CHECK(found[1].deepest == Approx(1e-3).epsilon(1e-9));
  CHECK(found[2].group == "pulley");
  CHECK(found[2].deepest == Approx(2e-3).epsilon(1e-9));
  const auto lines = describe(found);
  CHECK(lines[0].find("1 grain(s) start behind a plane or one-sided wall") != std::string::npos);
}
