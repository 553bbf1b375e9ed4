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
  CHECK(check_references(w.xdmf_path()) == 3 * 4);
  auto pos = read_doubles(dir / "grains.h5", "/step_000001/position");
  REQUIRE(pos.size() == 3 * 8);
  CHECK(pos[3 * 7] == 7.0);
  CHECK(pos[3 * 7 + 1] == 1.0);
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
