// The fluid-only runner: input checks (boundary groups against the mesh, with file:line)
// and smoke runs of the shipped example cases (the real case files, --smoke).
#include <filesystem>
#include <fstream>

#include "core/input_error.h"
#include "core/runner.h"
#include "cases/fluid/fluid_case.h"
#include "tests/verification/fluid_fem/fluid_test_util.h"

namespace fs = std::filesystem;

namespace {

fs::path source_dir() {
  const char* s = std::getenv("SORTFLOW_SOURCE_DIR");
  return s ? fs::path(s) : fs::current_path();
}

fs::path write(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / "sortflow_fluid_case";
  fs::create_directories(dir);
  std::ofstream(dir / name) << text;
  return dir / name;
}

std::size_t lines(const fs::path& p) {
  std::ifstream in(p);
  std::size_t n = 0;
  for (std::string l; std::getline(in, l);) ++n;
  return n;
}

int run_case(const fs::path& file, const std::string& out) {
  sortflow::cases::register_fluid_case();
  const sortflow::CaseRunner* runner = nullptr;
  const sortflow::Case c = sortflow::load_case(file, {}, &runner);
  sortflow::RunContext ctx;
  ctx.out_dir = fs::temp_directory_path() / out;
  fs::create_directories(ctx.out_dir);
  ctx.smoke = true;
  ctx.quiet = true;
  return runner->run(c, ctx);
}

}  // namespace

TEST_CASE("fluid case: boundary groups are checked against the mesh", "[unit][case]") {
  sortflow::cases::register_fluid_case();
  const std::string mesh = (source_dir() / "meshes/test_square.geo").string();
  const auto file = write("bad.toml", "[case]\nkind = \"fluid\"\n[mesh]\nfile = \"" + mesh +
                                          "\"\n[boundary.left]\nkind = \"wall\"\n"
                                          "[boundary.right]\nkind = \"pressure\"\n"
                                          "[boundary.top]\nkind = \"slip\"\n"
                                          "[boundary.lid]\nkind = \"wall\"\n");
  try {
    sortflow::load_case(file, {});
    FAIL("no InputError");
  } catch (const sortflow::InputError& e) {
    REQUIRE(e.messages().size() == 2);
    // unknown group: key, value and file:line
    CHECK(e.messages()[0].find("boundary.lid.kind") != std::string::npos);
    CHECK(e.messages()[0].find("'lid'") != std::string::npos);
    INFO(e.messages()[0]);
    CHECK(e.messages()[0].find("bad.toml:12") != std::string::npos);
    // mesh group without a kind
    CHECK(e.messages()[1].find("boundary.bottom.kind missing") != std::string::npos);
  }
}

TEST_CASE("fluid case: channel2d example, smoke run", "[unit][case][smoke]") {
  CHECK(run_case(source_dir() / "cases/examples/channel2d.toml", "sortflow_channel2d") == 0);
  const fs::path out = fs::temp_directory_path() / "sortflow_channel2d";
  CHECK(fs::exists(out / "fluid.xdmf"));
  CHECK(lines(out / "probes.csv") >= 2);
  CHECK(lines(out / "boundary.csv") >= 2);
  CHECK(lines(out / "solver.csv") >= 2);
}

TEST_CASE("fluid case: box3d example, smoke run", "[unit][case][smoke]") {
  CHECK(run_case(source_dir() / "cases/examples/box3d.toml", "sortflow_box3d") == 0);
  const fs::path out = fs::temp_directory_path() / "sortflow_box3d";
  CHECK(fs::exists(out / "fluid.xdmf"));
  CHECK(lines(out / "probes.csv") == 6);  // header + 5 smoke steps
}

// Full (non-smoke) run of the case file named by SORTFLOW_FLUID_CASE; hidden, for manual use:
//   SORTFLOW_FLUID_CASE=cases/examples/channel2d.toml test_fluid_case "[.full]"
TEST_CASE("fluid case: full run of $SORTFLOW_FLUID_CASE", "[.full]") {
  const char* f = std::getenv("SORTFLOW_FLUID_CASE");
  REQUIRE(f);
  sortflow::cases::register_fluid_case();
  const sortflow::CaseRunner* runner = nullptr;
  const sortflow::Case c = sortflow::load_case(f, {}, &runner);
  sortflow::RunContext ctx;
  ctx.out_dir = fs::temp_directory_path() / "sortflow_full";
  fs::create_directories(ctx.out_dir);
  ctx.log_every = 5;
  CHECK(runner->run(c, ctx) == 0);
}
