#include "cases/common/obstacle_writer.h"

#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "core/input_error.h"

namespace sortflow::cases {

namespace {

constexpr int kSides = 32;  // polygon sides of a drawn cylinder

Vec3 moved(const nscd::Obstacles& obs, int g, const Vec3& p0, double t) {
  const auto& drv = obs.group(g).driver;
  return drv && drv->moves_geometry() ? Vec3(p0 + drv->displacement(p0, t)) : p0;
}

void add_cylinder(const nscd::Obstacles& obs, const nscd::Finite& f, double t, ObstacleSurface& s) {
  const Vec3 e3 = f.e1.cross(f.e2);
  const Vec3 a = f.o - 0.5 * f.l1 * f.e1, b = f.o + 0.5 * f.l1 * f.e1;
  auto rim = [&](const Vec3& end, int j) {
    const double phi = 2.0 * std::numbers::pi * j / kSides;
    return moved(obs, f.group, end + f.l2 * (std::cos(phi) * f.e2 + std::sin(phi) * e3), t);
  };
  for (int j = 0; j < kSides; ++j) {
    const Vec3 a0 = rim(a, j), a1 = rim(a, j + 1), b0 = rim(b, j), b1 = rim(b, j + 1);
    s.triangles.push_back({a0, a1, b1});
    s.triangles.push_back({a0, b1, b0});
    if (f.caps) {
      s.triangles.push_back({moved(obs, f.group, a, t), a1, a0});
      s.triangles.push_back({moved(obs, f.group, b, t), b0, b1});
    }
    s.group.insert(s.group.end(), f.caps ? 4 : 2, f.group);
  }
}

void add_rectangle(const nscd::Obstacles& obs, const nscd::Finite& f, double t,
                   ObstacleSurface& s) {
  const Vec3 p00 = moved(obs, f.group, f.o, t), p10 = moved(obs, f.group, f.o + f.l1 * f.e1, t),
             p01 = moved(obs, f.group, f.o + f.l2 * f.e2, t),
             p11 = moved(obs, f.group, f.o + f.l1 * f.e1 + f.l2 * f.e2, t);
  s.triangles.push_back({p00, p10, p11});
  s.triangles.push_back({p00, p11, p01});
  s.group.insert(s.group.end(), 2, f.group);
}

void check(herr_t status, const char* what) {
  if (status < 0) throw std::runtime_error(std::string("HDF5: ") + what + " failed");
}

void write_dataset(hid_t group, const char* name, hid_t type, hsize_t rows, hsize_t cols,
                   const void* data) {
  const hsize_t dims[2] = {rows, cols};
  const hid_t space = H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr);
  const hid_t set = H5Dcreate2(group, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (set < 0) throw std::runtime_error(std::string("HDF5: cannot create ") + name);
  check(H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "write");
  H5Dclose(set);
  H5Sclose(space);
}

std::string step_name(std::size_t i) { return StepFiles::group_name(i); }

}  // namespace

ObstacleSurface obstacle_surface(const nscd::Obstacles& obs, double t) {
  ObstacleSurface s;
  for (const nscd::Triangle& tri : obs.triangles()) {
    std::array<Vec3, 3> p;
    for (int k = 0; k < 3; ++k) p[k] = moved(obs, tri.group, obs.rest_vertex(tri.v[k]), t);
    s.triangles.push_back(p);
    s.group.push_back(tri.group);
  }
  for (const nscd::Finite& f : obs.finites()) {
    if (f.kind == nscd::FiniteKind::cylinder)
      add_cylinder(obs, f, t, s);
    else
      add_rectangle(obs, f, t, s);
  }
  return s;
}

ObstacleSurfaceWriter::ObstacleSurfaceWriter(const std::filesystem::path& dir)
    : xdmf_(dir / "obstacles.xdmf"), files_(dir, "obstacles") {
  write_xdmf();
}

namespace {

/// The steps (time, triangle count) saved under `prefix` in `ck`.
std::vector<std::pair<double, std::size_t>> saved_steps(const CheckpointReader& ck,
                                                        const std::string& prefix) {
  std::vector<double> times;
  std::vector<std::uint64_t> counts;
  ck.get(prefix + "times", times);
  ck.get(prefix + "triangles", counts);
  if (times.size() != counts.size())
    throw InputError("checkpoint " + ck.path().string() + ": " + prefix + "times and " + prefix +
                     "triangles differ in length");
  std::vector<std::pair<double, std::size_t>> steps;
  for (std::size_t i = 0; i < times.size(); ++i) steps.emplace_back(times[i], counts[i]);
  return steps;
}

}  // namespace

ObstacleSurfaceWriter::ObstacleSurfaceWriter(const std::filesystem::path& dir,
                                             const CheckpointReader& ck, const std::string& prefix)
    : xdmf_(dir / "obstacles.xdmf"),
      steps_(saved_steps(ck, prefix)),
      files_(dir, "obstacles", steps_.size()) {
  write_xdmf();
}

void ObstacleSurfaceWriter::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  std::vector<double> times;
  std::vector<std::uint64_t> counts;
  for (const auto& [t, n] : steps_) {
    times.push_back(t);
    counts.push_back(n);
  }
  ck.put(prefix + "times", times);
  ck.put(prefix + "triangles", counts);
}

ObstacleSurfaceWriter::~ObstacleSurfaceWriter() {
  try {
    finish();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "warning: %s not consolidated (%s); its steps stay in step files, listed by %s\n",
                 files_.main_path().string().c_str(), e.what(), xdmf_.string().c_str());
  }
}

void ObstacleSurfaceWriter::finish() { files_.finish([this] { write_xdmf(); }); }

void ObstacleSurfaceWriter::write(const nscd::Obstacles& obs, double t) {
  const ObstacleSurface s = obstacle_surface(obs, t);
  if (s.triangles.empty()) return;
  const std::size_t n = s.triangles.size();
  std::vector<double> xyz, group;
  std::vector<std::int32_t> conn;
  for (std::size_t k = 0; k < n; ++k)
    for (int c = 0; c < 3; ++c) {
      for (int d = 0; d < 3; ++d) xyz.push_back(s.triangles[k][c][d]);
      group.push_back(s.group[k]);
      conn.push_back(static_cast<std::int32_t>(3 * k + c));
    }
  files_.write_step(steps_.size(), [&](long group_id) {
    const hid_t g = static_cast<hid_t>(group_id);
    write_dataset(g, "position", H5T_NATIVE_DOUBLE, 3 * n, 3, xyz.data());
    write_dataset(g, "connectivity", H5T_NATIVE_INT32, n, 3, conn.data());
    write_dataset(g, "group", H5T_NATIVE_DOUBLE, 3 * n, 1, group.data());
  });
  steps_.emplace_back(t, n);
  write_xdmf();
}

void ObstacleSurfaceWriter::write_xdmf() const {
  std::ostringstream os;
  os.precision(15);
  os << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n  <Domain>\n"
     << "    <Grid Name=\"obstacles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (std::size_t i = 0; i < steps_.size(); ++i) {
    const auto [t, n] = steps_[i];
    const std::string path = files_.step_file(i) + ":/" + step_name(i) + "/";
    os << "      <Grid Name=\"" << step_name(i) << "\" GridType=\"Uniform\">\n"
       << "        <Time Value=\"" << t << "\"/>\n"
       << "        <Topology TopologyType=\"Triangle\" NumberOfElements=\"" << n << "\">\n"
       << "          <DataItem Dimensions=\"" << n << " 3\" NumberType=\"Int\" Precision=\"4\" "
       << "Format=\"HDF\">" << path << "connectivity</DataItem>\n        </Topology>\n"
       << "        <Geometry GeometryType=\"XYZ\">\n          <DataItem Dimensions=\"" << 3 * n
       << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << path
       << "position</DataItem>\n        </Geometry>\n"
       << "        <Attribute Name=\"group\" AttributeType=\"Scalar\" Center=\"Node\">\n"
       << "          <DataItem Dimensions=\"" << 3 * n
       << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << path
       << "group</DataItem>\n        </Attribute>\n      </Grid>\n";
  }
  os << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  std::filesystem::path tmp = xdmf_;
  tmp += ".tmp";
  {
    std::ofstream out(tmp);
    out << os.str();
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
  }
  std::filesystem::rename(tmp, xdmf_);
}

}  // namespace sortflow::cases
