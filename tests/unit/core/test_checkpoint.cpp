// Checkpoint files (core/checkpoint.h): sections read back byte for byte, torn or corrupt files
// refused naming the file, the schedule's naming and pruning, the restart's case comparison,
// and the output writers' resume (HDF5 groups and CSV bytes after the checkpoint dropped).
#include <catch2/catch.hpp>

#include <hdf5.h>

#include <fstream>
#include <sstream>

#include "core/checkpoint.h"
#include "core/input_error.h"
#include "core/output.h"

using namespace sortflow;

namespace {

std::filesystem::path tmpdir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("sortflow_test_checkpoint_" + name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Item {
  int a;
  double b;
  Vec3 c;
};

CheckpointWriter sample() {
  CheckpointWriter w;
  w.put("run/step", 42L);
  w.put("x", std::vector<double>{1.0, -0.0, 1e-300, 3.5});
  w.put("items", std::vector<Item>{{1, 2.5, Vec3(1, 2, 3)}, {-7, 0.125, Vec3(-1, 0, 1)}});
  w.put("empty", std::vector<int>{});
  w.put("text", std::string("a = 1\nb = \"x\"\n"));
  return w;
}

}  // namespace

TEST_CASE("checkpoint sections read back byte for byte") {
  const auto dir = tmpdir("roundtrip");
  sample().write(dir / "c.ckpt");
  CHECK_FALSE(std::filesystem::exists(dir / "c.ckpt.tmp"));
  const CheckpointReader r(dir / "c.ckpt");
  CHECK(r.get<long>("run/step") == 42);
  std::vector<double> x;
  r.get("x", x);
  REQUIRE(x.size() == 4);
  CHECK(std::signbit(x[1]));  // -0.0 kept: the bytes, not a value
  CHECK(x[2] == 1e-300);
  std::vector<Item> items;
  r.get("items", items);
  REQUIRE(items.size() == 2);
  CHECK(items[1].a == -7);
  CHECK(items[1].c == Vec3(-1, 0, 1));
  std::vector<int> empty{1};
  r.get("empty", empty);
  CHECK(empty.empty());
  CHECK(r.text("text") == "a = 1\nb = \"x\"\n");
  CHECK_THROWS_AS(r.bytes("nope"), InputError);
  CHECK_THROWS_AS(r.get<int>("run/step"), InputError);  // 8 bytes, not 4
  CheckpointWriter w;
  w.put("k", 1);
  CHECK_THROWS_AS(w.put("k", 2), std::logic_error);
}

TEST_CASE("torn, corrupt or foreign checkpoint files are refused naming the file") {
  const auto dir = tmpdir("torn");
  sample().write(dir / "good.ckpt");
  const std::string bytes = slurp(dir / "good.ckpt");
  auto refused = [&](const std::string& name, const std::string& content) {
    std::ofstream(dir / name, std::ios::binary) << content;
    try {
      CheckpointReader r(dir / name);
    } catch (const InputError& e) {
      return std::string(e.what()).find(name) != std::string::npos;
    }
    return false;
  };
  for (std::size_t cut : {std::size_t(0), std::size_t(5), bytes.size() / 2, bytes.size() - 1})
    CHECK(refused("cut" + std::to_string(cut) + ".ckpt", bytes.substr(0, cut)));
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  CHECK(refused("flipped.ckpt", flipped));
  CHECK(refused("longer.ckpt", bytes + "x"));
  CHECK(refused("other.ckpt", "key = 1\n"));
  CHECK_THROWS_AS(CheckpointReader(dir / "missing.ckpt"), InputError);
}

TEST_CASE("newest_checkpoint picks the highest step") {
  const auto dir = tmpdir("newest");
  CHECK(newest_checkpoint(dir).empty());
  std::filesystem::create_directories(dir / "checkpoints");
  for (const char* n : {"step_000000010.ckpt", "step_000000200.ckpt", "step_000000030.ckpt",
                        "step_x.ckpt", "step_000000900.ckpt.tmp"})
    std::ofstream(dir / "checkpoints" / n) << "x";
  CHECK(newest_checkpoint(dir).filename() == "step_000000200.ckpt");
}

TEST_CASE("a restart may change the end and the output pacing, not the physics") {
  const std::string stored =
      "[case]\nkind = \"grains\"\nname = \"a\"\n[time]\ndt = 0.001\nend = 1.0\n"
      "[checkpoint]\nevery_steps = 10\n[materials.glass]\ndensity = 2500.0\n";
  std::string fresh = stored;
  fresh.replace(fresh.find("end = 1.0"), 9, "end = 2.0");
  fresh.replace(fresh.find("every_steps = 10"), 16, "every_steps = 50");
  CHECK_NOTHROW(check_restart_case(stored, fresh, "c.ckpt"));
  std::string physics = stored;
  physics.replace(physics.find("2500.0"), 6, "2600.0");
  physics.replace(physics.find("dt = 0.001"), 10, "dt = 0.002");
  try {
    check_restart_case(stored, physics, "c.ckpt");
    FAIL("a changed density and time step were accepted");
  } catch (const InputError& e) {
    REQUIRE(e.messages().size() == 2);
    CHECK(std::string(e.what()).find("materials.glass.density") != std::string::npos);
    CHECK(std::string(e.what()).find("time.dt") != std::string::npos);
    CHECK(std::string(e.what()).find("c.ckpt") != std::string::npos);
  }
  CHECK_THROWS_AS(check_restart_case(stored, stored + "[fluid]\ndensity = 1000.0\n", "c.ckpt"),
                  InputError);
  // a case kind's own end-of-run key (CaseRunner::restart_free_keys): free only when it says so
  const std::string jig = stored + "[jig]\ncycles = 21.0\n";
  std::string longer = jig;
  longer.replace(longer.find("cycles = 21.0"), 13, "cycles = 30.0");
  CHECK_THROWS_AS(check_restart_case(jig, longer, "c.ckpt"), InputError);
  CHECK_NOTHROW(check_restart_case(jig, longer, "c.ckpt", {"jig.cycles"}));
}

TEST_CASE("the output writers resume at the checkpoint's records") {
  const auto dir = tmpdir("resume");
  const std::vector<Vec3> pts{Vec3(0, 0, 0), Vec3(1, 0, 0)};
  const std::vector<double> r{0.1, 0.2};
  CheckpointWriter w;
  {
    XdmfPointWriter points(dir, "grains");
    CsvWriter csv(dir / "series.csv", {"t", "v"});
    for (int k = 0; k < 4; ++k) {
      points.write(0.5 * k, pts, {{"radius", 1, r.data()}});
      csv.row({0.5 * k, double(k)});
      if (k == 1) {  // the checkpoint after two records
        points.save_state(w, "points/");
        csv.save_state(w, "csv/");
      }
    }
  }
  w.write(dir / "c.ckpt");
  const CheckpointReader ck(dir / "c.ckpt");
  {
    XdmfPointWriter points(dir, "grains", ck, "points/");
    CsvWriter csv(dir / "series.csv", {"t", "v"}, ck, "csv/");
    CHECK(points.n_outputs() == 2);
    points.write(7.0, pts, {{"radius", 1, r.data()}});
    csv.row({7.0, 9.0});
  }
  CHECK(slurp(dir / "series.csv") == "t,v\n0,0\n0.5,1\n7,9\n");
  hid_t f = H5Fopen((dir / "grains.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(f >= 0);
  CHECK(H5Lexists(f, "step_000002", H5P_DEFAULT) > 0);
  CHECK(H5Lexists(f, "step_000003", H5P_DEFAULT) == 0);  // the old fourth record is gone
  H5Fclose(f);
  const std::string xdmf = slurp(dir / "grains.xdmf");
  CHECK(xdmf.find("<Time Value=\"7\"/>") != std::string::npos);
  CHECK(xdmf.find("<Time Value=\"1.5\"/>") == std::string::npos);
  CHECK(xdmf.find("step_000003") == std::string::npos);
}
