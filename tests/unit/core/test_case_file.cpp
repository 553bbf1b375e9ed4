// Case-file loading and validation: every kind of bad input gives one clear message that
// names the key, the value and file:line; defaults are filled; --set overrides work.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "core/case_file.h"

using namespace sortflow;

namespace {

std::filesystem::path write_case(const std::string& name, const std::string& text) {
  auto dir = std::filesystem::temp_directory_path() / "sortflow_test_case_file";
  std::filesystem::create_directories(dir);
  auto p = dir / name;
  std::ofstream(p) << text;
  return p;
}

CaseSchema schema() {
  CaseSchema s;
  s.add("mesh.file").string().required().doc("mesh");
  s.add("fluid.viscosity").real().positive().def(1e-3).unit("Pa s").doc("viscosity");
  s.add("fluid.density").real().positive().def(1000.0).doc("density");
  s.add("fluid.gravity").reals().lengths({2, 3}).def("[0.0, -9.81, 0.0]").doc("gravity");
  s.add("time.steps").integer().min(1).def_int(10).doc("steps");
  s.add("boundary.*.kind").string().required().choices({"wall", "inflow"}).doc("kind");
  s.add("boundary.*.penalty").real().positive().def(1000.0).when("kind", {"wall"}).doc("C");
  s.add("boundary.*.velocity").expressions().when("kind", {"inflow"}).doc("u");
  s.add("probes.*.x").reals().required().doc("point");
  return s;
}

std::vector<std::string> errors_of(const std::string& text, std::vector<Override> o = {}) {
  auto p = write_case("c.toml", text);
  try {
    Case c = Case::parse(p, o);
    c.validate(schema());
  } catch (const InputError& e) {
    return e.messages();
  }
  return {};
}

}  // namespace

TEST_CASE("a valid case gets its defaults filled", "[case]") {
  auto p = write_case("ok.toml", R"(
[mesh]
file = "box.msh"
[boundary.wall]
kind = "wall"
[boundary.inlet]
kind = "inflow"
velocity = ["4*0.3*y*(0.41-y)/0.41^2", 0]
)");
  Case c = Case::parse(p, {});
  c.validate(schema());
  CHECK(c.real("fluid.viscosity") == Approx(1e-3));
  CHECK(c.reals("fluid.gravity")[1] == Approx(-9.81));
  CHECK(c.real("boundary.wall.penalty") == 1000.0);
  CHECK_FALSE(c.has("boundary.inlet.penalty"));  // penalty applies to walls only
  auto u = c.expressions("boundary.inlet.velocity");
  REQUIRE(u.size() == 2);
  CHECK(u[0](0, 0.205, 0, 0) == Approx(0.3));
  CHECK(c.children("boundary") == std::vector<std::string>{"wall", "inlet"});
  CHECK(c.where("boundary.inlet.velocity").line == 8);
  CHECK(c.resolved_toml().find("viscosity = 0.001") != std::string::npos);
}

TEST_CASE("misspelt key: one message with a suggestion and file:line", "[case]") {
  auto e = errors_of("[mesh]\nfile = \"m.msh\"\n[fluid]\nviscosty = 1e-3\n");
  REQUIRE(e.size() == 1);
  CHECK(e[0] == "unknown key fluid.viscosty (" +
                    (std::filesystem::temp_directory_path() / "sortflow_test_case_file/c.toml").string() +
                    ":4); did you mean fluid.viscosity?");
}

TEST_CASE("wrong type names key, value and line", "[case]") {
  auto e = errors_of("[mesh]\nfile = \"m.msh\"\n[fluid]\ndensity = \"heavy\"\n");
  REQUIRE(e.size() == 1);
  CHECK_THAT(e[0], Catch::StartsWith("fluid.density must be a number, got \"heavy\" ("));
  CHECK_THAT(e[0], Catch::EndsWith("c.toml:4)"));
}

TEST_CASE("out-of-range value: negative viscosity", "[case]") {
  auto e = errors_of("[mesh]\nfile = \"m.msh\"\n[fluid]\nviscosity = -0.001\n");
  REQUIRE(e.size() == 1);
  CHECK_THAT(e[0], Catch::StartsWith("fluid.viscosity must be > 0, got -0.001 ("));
  CHECK_THAT(e[0], Catch::EndsWith("c.toml:4)"));
}

TEST_CASE("missing required key, bad choice, key of another kind, bad expression", "[case]") {
  auto e = errors_of(R"([boundary.a]
kind = "wal"
[boundary.b]
kind = "inflow"
penalty = 3.0
velocity = ["sin(", 0]
)");
  REQUIRE(e.size() == 4);
  CHECK_THAT(e[0], Catch::StartsWith("boundary.a.kind must be one of {wall, inflow}, got \"wal\""));
  CHECK_THAT(e[1], Catch::StartsWith("boundary.b.penalty applies only when kind is one of {wall}"));
  CHECK_THAT(e[2], Catch::StartsWith("boundary.b.velocity is not a valid expression"));
  CHECK_THAT(e[3], Catch::StartsWith("missing required key mesh.file"));
}

TEST_CASE("several errors are reported together", "[case]") {
  auto e = errors_of("[mesh]\nfile = 3\n[fluid]\nviscosity = 0\ngravity = [1, 2, 3, 4]\n[time]\nsteps = 0\n");
  CHECK(e.size() == 4);
}

TEST_CASE("--set overrides any key, bare words become strings", "[case]") {
  auto p = write_case("o.toml", "[mesh]\nfile = \"m.msh\"\n[boundary.w]\nkind = \"inflow\"\n");
  Case c = Case::parse(p, {parse_override("fluid.viscosity=2e-3"), parse_override("boundary.w.kind=wall"),
                           parse_override("fluid.gravity=[0, 0, -1]")});
  c.validate(schema());
  CHECK(c.real("fluid.viscosity") == Approx(2e-3));
  CHECK(c.string("boundary.w.kind") == "wall");
  CHECK(c.real("boundary.w.penalty") == 1000.0);
  CHECK(c.reals("fluid.gravity")[2] == -1.0);
  CHECK(c.where("fluid.viscosity").file == "--set fluid.viscosity=2e-3");

  auto e = errors_of("[mesh]\nfile = \"m.msh\"\n", {parse_override("fluid.viscosity=-1")});
  REQUIRE(e.size() == 1);
  CHECK(e[0] == "fluid.viscosity must be > 0, got -1 (--set fluid.viscosity=-1)");
  CHECK_THROWS_AS(parse_override("novalue"), InputError);
}

TEST_CASE("TOML syntax errors carry the line", "[case]") {
  auto e = errors_of("[mesh]\nfile = \"m.msh\n");
  REQUIRE(e.size() == 1);
  CHECK_THAT(e[0], Catch::Contains("c.toml:2"));
}

TEST_CASE("arrays of tables: probes", "[case]") {
  auto p = write_case("p.toml", "[mesh]\nfile = \"m\"\n[[probes]]\nx = [0.1, 0.2]\n[[probes]]\nx = [0.3, 0.4]\n");
  Case c = Case::parse(p, {});
  c.validate(schema());
  CHECK(c.size("probes") == 2);
  CHECK(c.reals("probes.1.x")[0] == 0.3);
  auto e = errors_of("[mesh]\nfile = \"m\"\n[[probes]]\ny = 1\n");
  CHECK(e.size() == 2);  // unknown probes.0.y, missing probes.0.x
}

TEST_CASE("the key reference prints defaults as written, and they read back exactly", "[case]") {
  CaseSchema s;
  s.add("a.x").real().def(0.2).doc("x");
  s.add("a.y").real().def(1e-6).doc("y");
  s.add("a.z").real().def(2.0).doc("z");
  s.add("a.w").real().def(0.1 + 0.2).doc("w");  // 0.30000000000000004: shortest that reads back
  const std::string ref = s.reference();
  CHECK_THAT(ref, Catch::Contains("default 0.2\n"));
  CHECK_THAT(ref, Catch::Contains("default 1e-06\n"));
  CHECK_THAT(ref, Catch::Contains("default 2.0\n"));
  CHECK_THAT(ref, Catch::Contains("default 0.30000000000000004\n"));
  CHECK(ref.find("0.20000000000000001") == std::string::npos);
  auto p = write_case("defaults.toml", "[a]\n");
  Case c = Case::parse(p, {});
  c.validate(s);
  CHECK(c.real("a.x") == 0.2);
  CHECK(c.real("a.y") == 1e-6);
  CHECK(c.real("a.w") == 0.1 + 0.2);
  CHECK_FALSE(c.given("a.x"));
}
