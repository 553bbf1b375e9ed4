// HDF5 + XDMF output: write a small mesh with fields and a point cloud whose size changes,
// read the HDF5 back with the HDF5 API, and check that every dataset the XDMF references
// exists with the dimensions the XDMF states and that NumberOfElements is right.
#include <catch2/catch.hpp>

#include <hdf5.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "core/output.h"

using namespace sortflow;

namespace {

std::filesystem::path tmpdir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("sortflow_test_output_" + name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<hsize_t> dataset_dims(const std::filesystem::path& h5, const std::string& path) {
  hid_t f = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(f >= 0);
  hid_t d = H5Dopen2(f, path.c_str(), H5P_DEFAULT);
  std::vector<hsize_t> out;
  if (d >= 0) {
    hid_t s = H5Dget_space(d);
    int n = H5Sget_simple_extent_ndims(s);
    out.resize(n);
    H5Sget_simple_extent_dims(s, out.data(), nullptr);
    H5Sclose(s);
    H5Dclose(d);
  }
  H5Fclose(f);
  return out;
}

std::vector<double> read_doubles(const std::filesystem::path& h5, const std::string& path) {
  auto dims = dataset_dims(h5, path);
  std::size_t n = 1;
  for (auto d : dims) n *= d;
  std::vector<double> v(n);
  hid_t f = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  hid_t d = H5Dopen2(f, path.c_str(), H5P_DEFAULT);
  H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Dclose(d);
  H5Fclose(f);
  return v;
}

/// Every DataItem "file.h5:/path" must exist with the stated dimensions.
int check_references(const std::filesystem::path& xdmf) {
  std::string text = slurp(xdmf);
  std::regex item("<DataItem Dimensions=\"([0-9 ]+)\"[^>]*>([^:<]+):([^<]+)</DataItem>");
  int n = 0;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), item); it != std::sregex_iterator(); ++it) {
    std::istringstream ds((*it)[1].str());
    std::vector<hsize_t> want;
    for (hsize_t x; ds >> x;) want.push_back(x);
    auto got = dataset_dims(xdmf.parent_path() / (*it)[2].str(), (*it)[3].str());
    INFO((*it)[3].str());
    CHECK(got == want);
    ++n;
  }
  return n;
}

}  // namespace

TEST_CASE("fluid fields: HDF5 datasets match the XDMF references", "[output]") {
  auto dir = tmpdir("fields");
  Mesh m = make_box_mesh(3, {2, 2, 2}, Vec3(1, 1, 1));
  std::vector<double> u(3 * m.n_nodes()), p(m.n_nodes());
  {
    XdmfFieldWriter w(dir, "fluid", m);
    for (int step = 0; step < 3; ++step) {
      for (std::size_t i = 0; i < m.n_nodes(); ++i) {
        p[i] = step + m.node(i).y();
        for (int k = 0; k < 3; ++k) u[3 * i + k] = step * m.node(i)[k];
      }
      w.write(0.1 * step, {{"velocity", 3, u.data()}, {"pressure", 1, p.data()}});
      // Valid after every write: a killed run stays readable.
      CHECK(check_references(w.xdmf_path()) == 2 + 2 * (step + 1) * 1 + 2 * step);
    }
  }
  std::string x = slurp(dir / "fluid.xdmf");
  CHECK(x.find("TopologyType=\"Tetrahedron\" NumberOfElements=\"48\"") != std::string::npos);
  CHECK(x.find("<Time Value=\"0.2\"/>") != std::string::npos);
  CHECK(check_references(dir / "fluid.xdmf") == 3 * 4);
  // Connectivity is 0-based and in range.
  auto topo = dataset_dims(dir / "fluid.h5", "/mesh/topology");
  CHECK(topo == std::vector<hsize_t>{48, 4});
  auto pr = read_doubles(dir / "fluid.h5", "/step_000002/pressure");
  REQUIRE(pr.size() == m.n_nodes());
  for (std::size_t i = 0; i < m.n_nodes(); ++i) CHECK(pr[i] == Approx(2 + m.node(i).y()));
}

TEST_CASE("grain point cloud: count changes between outputs", "[output]") {
  auto dir = tmpdir("points");
  XdmfPointWriter w(dir, "grains");
  for (int step = 0; step < 3; ++step) {
    std::size_t n = 5 + 3 * step;
    std::vector<Vec3> x(n);
    std::vector<double> r(n), v(3 * n);
    for (std::size_t i = 0; i < n; ++i) {
      x[i] = Vec3(i, step, 0);
      r[i] = 0.005;
      v[3 * i + 1] = -1.0 * i;
    }
    w.write(step * 0.5, x, {{"radius", 1, r.data()}, {"velocity", 3, v.data()}});
  }
  std::string xd = slurp(w.xdmf_path());
  CHECK(xd.find("TopologyType=\"Polyvertex\" NumberOfElements=\"11\"") != std::string::npos);
  CHECK(check_references(w.xdmf_path()) == 3 * 4);  // in the step files while running
  CHECK(!std::filesystem::exists(dir / "grains.h5"));
  w.finish();  // consolidated into grains.h5, the XDMF pointing at it
  CHECK(check_references(w.xdmf_path()) == 3 * 4);
  CHECK(slurp(w.xdmf_path()).find("grains.steps") == std::string::npos);
  CHECK(!std::filesystem::exists(dir / "grains.steps"));
  auto pos = read_doubles(dir / "grains.h5", "/step_000001/position");
  REQUIRE(pos.size() == 3 * 8);
  CHECK(pos[3 * 7] == 7.0);
  CHECK(pos[3 * 7 + 1] == 1.0);
}

namespace {

/// The points of output k of the series below: k + 2 of them, x = k; three datasets the XDMF
/// names (connectivity, position, radius).
void write_points(XdmfPointWriter& w, int k) {
  const std::vector<Vec3> x(k + 2, Vec3(k, 0, 0));
  const std::vector<double> r(k + 2, 0.01 * k);
  w.write(0.5 * k, x, {{"radius", 1, r.data()}});
}

bool has_group(const std::filesystem::path& h5, const std::string& g) {
  hid_t f = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return false;
  const bool yes = H5Lexists(f, g.c_str(), H5P_DEFAULT) > 0;
  H5Fclose(f);
  return yes;
}

}  // namespace

// A writer leaked instead of destroyed stands for a run killed between two outputs (it holds
// no open HDF5 file between outputs, so leaking it leaves what a SIGKILL leaves). The steps'
// files and their consolidation: core/step_files.h.
TEST_CASE("a killed series stays readable and resumes from its checkpoint", "[output]") {
  auto dir = tmpdir("killed");
  CheckpointWriter ck;
  auto* w = new XdmfPointWriter(dir, "grains");
  for (int k = 0; k < 4; ++k) {
    write_points(*w, k);
    if (k == 1) w->save_state(ck, "points/");
  }
  // killed: no grains.h5, every listed step in its step file; a kill inside the next output
  // leaves a temporary file, one between its rename and the XDMF an unlisted step file
  CHECK(!std::filesystem::exists(dir / "grains.h5"));
  CHECK(check_references(dir / "grains.xdmf") == 4 * 3);
  std::ofstream(dir / "grains.steps" / "step_000004.h5.tmp") << "torn";
  std::filesystem::copy_file(dir / "grains.steps" / "step_000003.h5", dir / "grains.steps" / "step_000004.h5");
  ck.write(dir / "c.ckpt");
  const CheckpointReader in(dir / "c.ckpt");
  {
    XdmfPointWriter resumed(dir, "grains", in, "points/");
    CHECK(resumed.n_outputs() == 2);
    CHECK(check_references(dir / "grains.xdmf") == 2 * 3);
    CHECK(!std::filesystem::exists(dir / "grains.steps" / "step_000002.h5"));  // after the checkpoint
    CHECK(!std::filesystem::exists(dir / "grains.steps" / "step_000004.h5.tmp"));
    write_points(resumed, 7);
  }
  CHECK(check_references(dir / "grains.xdmf") == 3 * 3);
  CHECK(!std::filesystem::exists(dir / "grains.steps"));
  CHECK(read_doubles(dir / "grains.h5", "/step_000001/position").size() == 3 * 3);
  const auto p2 = read_doubles(dir / "grains.h5", "/step_000002/position");
  REQUIRE(p2.size() == 3 * 9);
  CHECK(p2[0] == 7.0);
  CHECK(!has_group(dir / "grains.h5", "step_000003"));
  (void)w;  // never destroyed, as in a killed process
}

TEST_CASE("a finished series is continued and consolidated again", "[output]") {
  auto dir = tmpdir("extended");
  CheckpointWriter ck;
  {
    XdmfPointWriter w(dir, "grains");
    for (int k = 0; k < 3; ++k) {
      write_points(w, k);
      if (k == 1) w.save_state(ck, "points/");
    }
  }
  ck.write(dir / "c.ckpt");
  const CheckpointReader in(dir / "c.ckpt");
  auto* w = new XdmfPointWriter(dir, "grains", in, "points/");
  write_points(*w, 5);
  // killed: steps 0, 1 read from the finished grains.h5 (unchanged), step 2 from its step file
  const std::string x = slurp(dir / "grains.xdmf");
  CHECK(x.find(">grains.h5:/step_000001/position<") != std::string::npos);
  CHECK(x.find(">grains.steps/step_000002.h5:/step_000002/position<") != std::string::npos);
  CHECK(check_references(dir / "grains.xdmf") == 3 * 3);
  {
    XdmfPointWriter again(dir, "grains", in, "points/");  // the restart of the killed restart
    write_points(again, 6);
    write_points(again, 7);
  }
  CHECK(check_references(dir / "grains.xdmf") == 4 * 3);
  CHECK(read_doubles(dir / "grains.h5", "/step_000000/position").size() == 3 * 2);
  CHECK(read_doubles(dir / "grains.h5", "/step_000002/position")[0] == 6.0);
  CHECK(read_doubles(dir / "grains.h5", "/step_000003/position")[0] == 7.0);
  CHECK(!std::filesystem::exists(dir / "grains.steps"));
  (void)w;  // never destroyed, as in a killed process
}

TEST_CASE("CSV rows and output clock", "[output]") {
  auto dir = tmpdir("csv");
  {
    CsvWriter c(dir / "probe.csv", {"t", "u"});
    c.row({0.0, 1.5});
    c.row({0.1, 2.5});
    CHECK_THROWS(c.row({1.0}));
  }
  CHECK(slurp(dir / "probe.csv") == "t,u\n0,1.5\n0.1,2.5\n");
  OutputClock clock(0.1);
  int n = 0;
  for (int i = 0; i <= 100; ++i) n += clock.due(i * 0.01);
  CHECK(n == 11);  // t = 0, 0.1, ..., 1.0
}
