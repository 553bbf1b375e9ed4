#include "core/output.h"

#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace sortflow {

namespace {

hid_t as_hid(long h) { return static_cast<hid_t>(h); }

void check(herr_t status, const std::string& what) {
  if (status < 0) throw std::runtime_error("HDF5 error: " + what);
}

void write_dataset(hid_t loc, const std::string& name, hid_t type, std::size_t rows, std::size_t cols,
                   const void* data) {
  hsize_t dims[2] = {rows, cols};
  hid_t space = H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr);
  hid_t ds = H5Dcreate2(loc, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (ds < 0) throw std::runtime_error("HDF5: cannot create dataset " + name);
  if (rows * cols > 0) check(H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "write " + name);
  H5Dclose(ds);
  H5Sclose(space);
}

/// Refuses (with the folder's path) to start an output step of about `bytes` when its file
/// system has less than twice that free plus 1 MiB: HDF5 1.10 does not survive a write that
/// fails for lack of space (it crashes when the file is closed), whereas a step not begun
/// leaves the file readable up to its last flushed step and lets the writers close cleanly.
void ensure_space(const std::filesystem::path& file, std::uintmax_t bytes) {
  std::error_code ec;
  const auto dir = file.parent_path().empty() ? std::filesystem::path(".") : file.parent_path();
  const auto info = std::filesystem::space(dir, ec);
  if (ec) return;  // no figure to judge by: let the write report its own error
  if (info.available < 2 * bytes + (std::uintmax_t(1) << 20))
    throw std::runtime_error("output folder " + dir.string() + " is full: " + std::to_string(info.available) +
                             " bytes free, the next step of " + file.filename().string() + " needs about " +
                             std::to_string(bytes) + " (the file is readable up to its last step)");
}

std::string dims(std::size_t rows, int cols) {
  return cols == 1 ? std::to_string(rows) : std::to_string(rows) + " " + std::to_string(cols);
}

void write_atomically(const std::filesystem::path& p, const std::string& text) {
  auto tmp = p;
  tmp += ".tmp";
  {
    std::ofstream out(tmp);
    out << text;
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
  }
  std::filesystem::rename(tmp, p);
}

std::string attribute(const std::string& h5name, const std::string& group, const std::string& name,
                      int ncomp, std::size_t n) {
  std::ostringstream os;
  const char* type = ncomp == 1 ? "Scalar" : ncomp == 3 ? "Vector" : ncomp == 9 ? "Tensor" : "Matrix";
  os << "        <Attribute Name=\"" << name << "\" AttributeType=\"" << type << "\" Center=\"Node\">\n"
     << "          <DataItem Dimensions=\"" << dims(n, ncomp)
     << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5name << ":/" << group << "/"
     << name << "</DataItem>\n"
     << "        </Attribute>\n";
  return os.str();
}

/// The steps of a time series as text, one line each: time (hex float, exact), group,
/// point count, name:components of each field.
template <class Step>
std::string encode_steps(const std::vector<Step>& steps) {
  std::ostringstream os;
  for (const auto& st : steps) {
    char t[64];
    std::snprintf(t, sizeof t, "%a", st.time);
    std::size_t n = 0;
    if constexpr (requires { st.n_points; }) n = st.n_points;
    os << t << " " << st.group << " " << n;
    for (const auto& [name, nc] : st.fields) os << " " << name << ":" << nc;
    os << "\n";
  }
  return os.str();
}

template <class Step>
std::vector<Step> decode_steps(const std::string& text) {
  std::vector<Step> out;
  std::istringstream is(text);
  std::string line;
  while (std::getline(is, line)) {
    std::istringstream ls(line);
    std::string t, field;
    std::size_t n = 0;
    Step st{};
    ls >> t >> st.group >> n;
    st.time = std::strtod(t.c_str(), nullptr);
    if constexpr (requires { st.n_points; }) st.n_points = n;
    while (ls >> field) {
      const auto colon = field.rfind(':');
      st.fields.emplace_back(field.substr(0, colon), std::stoi(field.substr(colon + 1)));
    }
    out.push_back(std::move(st));
  }
  return out;
}

/// Reports on stderr that a series could not be consolidated (a destructor must not throw).
void report_unfinished(const StepFiles& files, const std::filesystem::path& xdmf, const std::exception& e) {
  std::fprintf(stderr, "warning: %s not consolidated (%s); its steps stay in step files, listed by %s\n",
               files.main_path().string().c_str(), e.what(), xdmf.string().c_str());
}

}  // namespace

XdmfFieldWriter::XdmfFieldWriter(const std::filesystem::path& dir, const std::string& basename,
                                 const Mesh& mesh)
    : xdmf_(dir / (basename + ".xdmf")), files_(dir, basename), dim_(mesh.dim()), n_nodes_(mesh.n_nodes()),
      n_cells_(mesh.n_cells()) {
  write_mesh(mesh);
  write_xdmf();
}

XdmfFieldWriter::XdmfFieldWriter(const std::filesystem::path& dir, const std::string& basename, const Mesh& mesh,
                                 const CheckpointReader& ck, const std::string& prefix)
    : xdmf_(dir / (basename + ".xdmf")), steps_(decode_steps<Step>(ck.text(prefix + "steps"))),
      files_(dir, basename, steps_.size()), dim_(mesh.dim()), n_nodes_(mesh.n_nodes()), n_cells_(mesh.n_cells()) {
  write_mesh(mesh);  // the same mesh, built again from the case
  write_xdmf();
}

void XdmfFieldWriter::write_mesh(const Mesh& mesh) {
  std::vector<double> xyz(3 * n_nodes_);
  for (std::size_t i = 0; i < n_nodes_; ++i)
    for (int k = 0; k < 3; ++k) xyz[3 * i + k] = mesh.node(i)[k];
  files_.write_static([&](long file) {
    hid_t g = H5Gcreate2(as_hid(file), "mesh", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) throw std::runtime_error("HDF5: cannot create group mesh");
    write_dataset(g, "geometry", H5T_NATIVE_DOUBLE, n_nodes_, 3, xyz.data());
    write_dataset(g, "topology", H5T_NATIVE_INT32, n_cells_, dim_ + 1, mesh.cells().data());
    H5Gclose(g);
  });
}

void XdmfFieldWriter::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  ck.put(prefix + "steps", encode_steps(steps_));
}

XdmfFieldWriter::~XdmfFieldWriter() {
  try {
    finish();
  } catch (const std::exception& e) {
    report_unfinished(files_, xdmf_, e);
  }
}

void XdmfFieldWriter::finish() { files_.finish([this] { write_xdmf(); }); }

void XdmfFieldWriter::write(double time, const std::vector<FieldView>& fields) {
  std::uintmax_t bytes = 4096;
  for (const auto& f : fields) bytes += 8 * n_nodes_ * f.n_components;
  ensure_space(files_.main_path(), bytes);
  Step s{time, StepFiles::group_name(steps_.size()), {}};
  files_.write_step(steps_.size(), [&](long g) {
    for (const auto& f : fields) {
      write_dataset(as_hid(g), f.name, H5T_NATIVE_DOUBLE, n_nodes_, f.n_components, f.data);
      s.fields.push_back({f.name, f.n_components});
    }
  });
  steps_.push_back(std::move(s));
  write_xdmf();
}

void XdmfFieldWriter::write_xdmf() const {
  const std::string mesh_file = files_.static_file();
  std::ostringstream os;
  os.precision(15);
  os << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n  <Domain>\n"
     << "    <Grid Name=\"fluid\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (std::size_t k = 0; k < steps_.size(); ++k) {
    const Step& s = steps_[k];
    os << "      <Grid Name=\"" << s.group << "\" GridType=\"Uniform\">\n"
       << "        <Time Value=\"" << s.time << "\"/>\n"
       << "        <Topology TopologyType=\"" << (dim_ == 2 ? "Triangle" : "Tetrahedron")
       << "\" NumberOfElements=\"" << n_cells_ << "\">\n"
       << "          <DataItem Dimensions=\"" << dims(n_cells_, dim_ + 1)
       << "\" NumberType=\"Int\" Precision=\"4\" Format=\"HDF\">" << mesh_file << ":/mesh/topology</DataItem>\n"
       << "        </Topology>\n"
       << "        <Geometry GeometryType=\"XYZ\">\n"
       << "          <DataItem Dimensions=\"" << dims(n_nodes_, 3)
       << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << mesh_file << ":/mesh/geometry</DataItem>\n"
       << "        </Geometry>\n";
    for (const auto& [name, nc] : s.fields) os << attribute(files_.step_file(k), s.group, name, nc, n_nodes_);
    os << "      </Grid>\n";
  }
  os << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  write_atomically(xdmf_, os.str());
}

XdmfPointWriter::XdmfPointWriter(const std::filesystem::path& dir, const std::string& basename)
    : xdmf_(dir / (basename + ".xdmf")), files_(dir, basename) {
  write_xdmf();
}

XdmfPointWriter::XdmfPointWriter(const std::filesystem::path& dir, const std::string& basename,
                                 const CheckpointReader& ck, const std::string& prefix)
    : xdmf_(dir / (basename + ".xdmf")), steps_(decode_steps<Step>(ck.text(prefix + "steps"))),
      files_(dir, basename, steps_.size()) {
  write_xdmf();
}

void XdmfPointWriter::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  ck.put(prefix + "steps", encode_steps(steps_));
}

XdmfPointWriter::~XdmfPointWriter() {
  try {
    finish();
  } catch (const std::exception& e) {
    report_unfinished(files_, xdmf_, e);
  }
}

void XdmfPointWriter::finish() { files_.finish([this] { write_xdmf(); }); }

void XdmfPointWriter::write(double time, const std::vector<Vec3>& positions,
                            const std::vector<FieldView>& fields) {
  std::uintmax_t bytes = 4096 + 28 * positions.size();
  for (const auto& f : fields) bytes += 8 * positions.size() * f.n_components;
  ensure_space(files_.main_path(), bytes);
  Step s{time, StepFiles::group_name(steps_.size()), positions.size(), {}};
  std::vector<double> xyz(3 * positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i)
    for (int k = 0; k < 3; ++k) xyz[3 * i + k] = positions[i][k];
  std::vector<std::int32_t> conn(positions.size());
  for (std::size_t i = 0; i < conn.size(); ++i) conn[i] = static_cast<std::int32_t>(i);
  files_.write_step(steps_.size(), [&](long g) {
    write_dataset(as_hid(g), "position", H5T_NATIVE_DOUBLE, positions.size(), 3, xyz.data());
    write_dataset(as_hid(g), "connectivity", H5T_NATIVE_INT32, conn.size(), 1, conn.data());
    for (const auto& f : fields) {
      write_dataset(as_hid(g), f.name, H5T_NATIVE_DOUBLE, positions.size(), f.n_components, f.data);
      s.fields.push_back({f.name, f.n_components});
    }
  });
  steps_.push_back(std::move(s));
  write_xdmf();
}

void XdmfPointWriter::write_xdmf() const {
  std::ostringstream os;
  os.precision(15);
  os << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n  <Domain>\n"
     << "    <Grid Name=\"grains\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (std::size_t k = 0; k < steps_.size(); ++k) {
    const Step& s = steps_[k];
    const std::string h5name = files_.step_file(k);
    os << "      <Grid Name=\"" << s.group << "\" GridType=\"Uniform\">\n"
       << "        <Time Value=\"" << s.time << "\"/>\n"
       << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << s.n_points
       << "\" NodesPerElement=\"1\">\n"
       << "          <DataItem Dimensions=\"" << s.n_points
       << "\" NumberType=\"Int\" Precision=\"4\" Format=\"HDF\">" << h5name << ":/" << s.group
       << "/connectivity</DataItem>\n"
       << "        </Topology>\n"
       << "        <Geometry GeometryType=\"XYZ\">\n"
       << "          <DataItem Dimensions=\"" << dims(s.n_points, 3)
       << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5name << ":/" << s.group
       << "/position</DataItem>\n"
       << "        </Geometry>\n";
    for (const auto& [name, nc] : s.fields) os << attribute(h5name, s.group, name, nc, s.n_points);
    os << "      </Grid>\n";
  }
  os << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  write_atomically(xdmf_, os.str());
}

CsvWriter::CsvWriter(const std::filesystem::path& path, const std::vector<std::string>& columns)
    : path_(path), n_columns_(columns.size()) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  out_.open(path);
  if (!out_) throw std::runtime_error("cannot write " + path.string());
  for (std::size_t i = 0; i < columns.size(); ++i) out_ << (i ? "," : "") << columns[i];
  out_ << "\n";
  out_.flush();
  out_.precision(10);
  bytes_ = static_cast<std::uint64_t>(out_.tellp());
}

CsvWriter::CsvWriter(const std::filesystem::path& path, const std::vector<std::string>& columns,
                     const CheckpointReader& ck, const std::string& prefix)
    : path_(path), n_columns_(columns.size()), bytes_(ck.get<std::uint64_t>(prefix + "bytes")) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || size < bytes_)
    throw std::runtime_error("cannot continue " + path.string() + ": it has " + (ec ? "gone" : std::to_string(size) + " bytes") +
                             ", the checkpoint counts " + std::to_string(bytes_));
  std::filesystem::resize_file(path, bytes_);  // the rows written after the checkpoint go
  out_.open(path, std::ios::app);
  if (!out_) throw std::runtime_error("cannot write " + path.string());
  out_.precision(10);
}

void CsvWriter::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  ck.put(prefix + "bytes", bytes_);
}

void CsvWriter::row(const std::vector<double>& values) {
  if (values.size() != n_columns_)
    throw std::logic_error("CsvWriter " + path_.string() + ": row of " + std::to_string(values.size()) +
                           " values for " + std::to_string(n_columns_) + " columns");
  // The row is formatted into the stream's buffer and handed to the system by one flush: a
  // run killed between rows never leaves a torn line.
  for (std::size_t i = 0; i < values.size(); ++i) out_ << (i ? "," : "") << values[i];
  out_ << "\n";
  out_.flush();
  if (!out_) throw std::runtime_error("cannot write " + path_.string() + " (the disk may be full)");
  bytes_ = static_cast<std::uint64_t>(out_.tellp());
}

bool OutputClock::due(double t, double tol) {
  if (t + tol * std::max(1.0, std::abs(t)) < next_) return false;
  // Skip intervals already passed (a large step), keep the grid of output times.
  while (next_ <= t + tol * std::max(1.0, std::abs(t))) next_ += interval_;
  return true;
}

}  // namespace sortflow
