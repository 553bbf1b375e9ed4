// The NSCD case keys (nscd_keys.h): read back into NscdSettings, the runners' defaults, and a
// bad value stopped with the key, the value and file:line.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <limits>

#include "contact_nscd/nscd_keys.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

Case load(const std::string& text, const NscdKeyDefaults& d) {
  auto dir = std::filesystem::temp_directory_path() / "sortflow_test_nscd_keys";
  std::filesystem::create_directories(dir);
  auto p = dir / "c.toml";
  std::ofstream(p) << text;
  CaseSchema s;
  declare_nscd_keys(s, "nscd.", d);
  Case c = Case::parse(p, {});
  c.validate(s);
  return c;
}

/// Loading `text` (the bad key on its line 3) stops with the key, the value and c.toml:3.
void check_rejected(const std::string& text, const std::string& key, const std::string& value) {
  try {
    load(text, NscdKeyDefaults{});
    FAIL("no error");
  } catch (const InputError& e) {
    const std::string m = e.what();
    CHECK_THAT(m, Catch::Contains(key));
    CHECK_THAT(m, Catch::Contains(value));
    CHECK_THAT(m, Catch::Contains("c.toml:3"));
  }
}

}  // namespace

TEST_CASE("parallel_solve selects the region-parallel queue from kParallelSolveRows rows",
          "[nscd_keys]") {
  NscdKeyDefaults serial;  // the library's defaults: serial solve
  NscdSettings ns = read_nscd_keys(load("[nscd]\n", serial), "nscd.", false);
  CHECK(ns.min_rows_parallel == std::numeric_limits<Index>::max());

  ns = read_nscd_keys(load("[nscd]\nparallel_solve = \"regions\"\nthreads = 2\n", serial),
                      "nscd.", false);
  CHECK(ns.min_rows_parallel == kParallelSolveRows);
  CHECK(ns.n_threads == 2);

  NscdKeyDefaults regions;
  regions.parallel_solve = "regions";
  ns = read_nscd_keys(load("[nscd]\n", regions), "nscd.", false);
  CHECK(ns.min_rows_parallel == kParallelSolveRows);
  ns = read_nscd_keys(load("[nscd]\nparallel_solve = \"serial\"\n", regions), "nscd.", false);
  CHECK(ns.min_rows_parallel == std::numeric_limits<Index>::max());
}

TEST_CASE("regions: 2 by default, any count >= 0 (0: one per thread)", "[nscd_keys]") {
  CHECK(read_nscd_keys(load("[nscd]\n", NscdKeyDefaults{}), "nscd.", false).n_regions == 2);
  CHECK(read_nscd_keys(load("[nscd]\nregions = 0\n", NscdKeyDefaults{}), "nscd.", false)
            .n_regions == 0);
  CHECK(read_nscd_keys(load("[nscd]\nregions = 4\n", NscdKeyDefaults{}), "nscd.", false)
            .n_regions == 4);
  check_rejected("[nscd]\ntol = 1e-6\nregions = -1\n", "nscd.regions", "-1");
}

TEST_CASE("a bad parallel_solve names the key, the value and the line", "[nscd_keys]") {
  check_rejected("[nscd]\ntol = 1e-6\nparallel_solve = \"threads\"\n", "nscd.parallel_solve",
                 "threads");
}
