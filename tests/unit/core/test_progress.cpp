// Progress lines in a log (one every N steps) and the phase timing table.
#include <catch2/catch.hpp>

#include <cstdio>
#include <thread>

#include "core/progress.h"

using namespace sortflow;

TEST_CASE("log mode prints one line every N steps", "[progress]") {
  std::FILE* f = std::tmpfile();
  Progress p(1.0, 10, false, f);
  REQUIRE_FALSE(p.is_terminal());
  for (int s = 1; s <= 35; ++s) p.update(s, s * 0.01, 0.01, {{"newton", 2}});
  p.finish(35, 0.35);
  std::rewind(f);
  char buf[512];
  int lines = 0;
  std::string first;
  while (std::fgets(buf, sizeof buf, f)) {
    if (lines == 0) first = buf;
    ++lines;
  }
  std::fclose(f);
  CHECK(lines == 4);  // steps 10, 20, 30 and the summary
  CHECK_THAT(first, Catch::Contains("step     10"));
  CHECK_THAT(first, Catch::Contains("ETA"));
  CHECK_THAT(first, Catch::Contains("newton 2"));
}

TEST_CASE("phase timers accumulate and print a table", "[progress]") {
  PhaseTimers t;
  for (int i = 0; i < 3; ++i) {
    auto s = t.scope("fluid solve");
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  t.add("contacts", 0.5);
  CHECK(t.calls("fluid solve") == 3);
  CHECK(t.total("fluid solve") >= 0.015);
  CHECK(t.total("contacts") == 0.5);
  std::string table = t.table(1.0);
  CHECK_THAT(table, Catch::Contains("fluid solve"));
  CHECK_THAT(table, Catch::Contains("50.0%"));
  CHECK(format_duration(3725) == "1h02m");
  CHECK(format_duration(200) == "3m20s");
}
