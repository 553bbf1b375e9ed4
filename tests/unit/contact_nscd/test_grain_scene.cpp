// The grain scene as a case file gives it (grain_scene.h): a vibrating plate with four
// corner amplitudes against the bilinear interpolation written out here, the law table of
// [contact.*] tables, the shorthand rule, and bad driver keys refused with key and line.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "contact_nscd/grain_scene.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

Case load(const std::string& text) {
  auto dir = std::filesystem::temp_directory_path() / "sortflow_test_grain_scene";
  std::filesystem::create_directories(dir);
  auto p = dir / "c.toml";
  std::ofstream(p) << text;
  CaseSchema s;
  s.add("case.seed").integer().def_int(1);
  declare_grain_scene(s, SceneOptions{});
  Case c = Case::parse(p, {});
  c.validate(s);
  check_grain_scene(c, nullptr, 3, SceneOptions{});
  return c;
}

// A plate 0.3 m (x) by 0.2 m (z) from (0.1, 0, -0.1), vibrating along (0, 1, 1)/√2.
const std::string kPlate = R"(
[materials.steel]
density = 7800.0
[obstacles.feeder]
kind = "box"
material = "steel"
lo = [0.1, -0.05, -0.1]
hi = [0.4, 0.0, 0.1]
faces = ["+y"]
driver = "oscillation"
frequency = 50.0
direction = [0.0, 1.0, 1.0]
corner_amplitudes = [0.24e-3, 0.40e-3, 0.30e-3, 0.36e-3]
)";
const std::string kFrame = R"(plate_origin = [0.1, 0.0, -0.1]
plate_edge1 = [0.3, 0.0, 0.0]
plate_edge2 = [0.0, 0.0, 0.2]
)";

}  // namespace

TEST_CASE("a vibrating plate's four corner amplitudes are interpolated bilinearly", "[grain_scene]") {
  const Case c = load(kPlate + kFrame);
  GrainSystem sys(3);
  build_grain_scene(c, nullptr, SceneOptions{}, sys);
  REQUIRE(sys.obstacles().n_groups() == 1);
  const auto* osc = dynamic_cast<const OscillationDriver*>(sys.obstacles().group(0).driver.get());
  REQUIRE(osc != nullptr);
  const double a00 = 0.24e-3, a10 = 0.40e-3, a01 = 0.30e-3, a11 = 0.36e-3;
  // The bilinear interpolant in plate coordinates s = (x - 0.1)/0.3, u = (z + 0.1)/0.2,
  // clamped to [0, 1]: (1-s)(1-u) A00 + s(1-u) A10 + (1-s)u A01 + su A11.
  auto expected = [&](double x, double z) {
    const double s = std::clamp((x - 0.1) / 0.3, 0.0, 1.0), u = std::clamp((z + 0.1) / 0.2, 0.0, 1.0);
    return (1 - s) * (1 - u) * a00 + s * (1 - u) * a10 + (1 - s) * u * a01 + s * u * a11;
  };
  // The corners give their own amplitudes (to rounding: 1e-15 m).
  CHECK(osc->amplitude(Vec3(0.1, 0.0, -0.1)) == Approx(a00).margin(1e-15));
  CHECK(osc->amplitude(Vec3(0.4, 0.0, -0.1)) == Approx(a10).margin(1e-15));
  CHECK(osc->amplitude(Vec3(0.1, 0.0, 0.1)) == Approx(a01).margin(1e-15));
  CHECK(osc->amplitude(Vec3(0.4, 0.0, 0.1)) == Approx(a11).margin(1e-15));
  // The centre is the mean of the four; interior and outside points (clamped) the formula.
  CHECK(osc->amplitude(Vec3(0.25, 0.0, 0.0)) == Approx((a00 + a10 + a01 + a11) / 4).margin(1e-15));
  for (const auto& [x, z] : std::vector<std::pair<double, double>>{{0.13, -0.07}, {0.37, 0.05}, {0.5, 0.3}, {0.0, -0.2}})
    CHECK(osc->amplitude(Vec3(x, -0.05, z)) == Approx(expected(x, z)).margin(1e-15));
  // A quarter period after t = 0 the plate is at its full amplitude along the unit direction.
  const Vec3 d = osc->displacement(Vec3(0.13, 0.0, -0.07), 1.0 / (4 * 50.0));
  const Vec3 e = Vec3(0, 1, 1).normalized();
  CHECK((d - expected(0.13, -0.07) * e).norm() < 1e-15);
}

TEST_CASE("corner amplitudes need the plate frame and exclude a uniform amplitude", "[grain_scene]") {
  CHECK_THROWS_WITH(load(kPlate), Catch::Contains("obstacles.feeder.plate_origin is required"));
  CHECK_THROWS_WITH(load(kPlate + kFrame + "amplitude = 1e-4\n"),
                    Catch::Contains("obstacles.feeder.amplitude") && Catch::Contains("c.toml:17"));
}

TEST_CASE("[contact.*] tables make the law table: a default, then pairs", "[grain_scene]") {
  const Case c = load(R"(
[materials.glass]
density = 2500.0
[materials.steel]
density = 7800.0
[contact.all]
law = "restitution_coulomb"
e = 0.3
mu = 0.2
[contact.glass_steel]
law = "rolling_coulomb"
materials = ["glass", "steel"]
mu = 0.4
mu_r = 0.01
)");
  GrainSystem sys(3);
  build_grain_scene(c, nullptr, SceneOptions{}, sys);
  const auto& laws = sys.laws();
  const int g = laws.index("glass"), s = laws.index("steel");
  CHECK(laws.law(g, g).e == 0.3);
  CHECK(laws.law(g, g).mu == 0.2);
  CHECK(laws.law(s, g).mu == 0.4);
  CHECK(laws.law(g, s).mu_r == 0.01);
  CHECK(laws.law(g, s).e == 0.0);  // rolling_coulomb's default restitution
}
