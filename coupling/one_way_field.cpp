#include "coupling/one_way_field.h"

#include <hdf5.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "core/input_error.h"

namespace sortflow::coupling {

namespace {

/// Reads one dataset of doubles or int32 with its shape; throws InputError on failure.
class H5Reader {
 public:
  explicit H5Reader(const std::filesystem::path& p) : path_(p) {
    if (!std::filesystem::exists(p))
      throw InputError("one-way field: file " + p.string() + " not found");
    H5E_auto2_t func;
    void* data;
    H5Eget_auto2(H5E_DEFAULT, &func, &data);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // report our own errors
    file_ = H5Fopen(p.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    H5Eset_auto2(H5E_DEFAULT, func, data);
    if (file_ < 0) throw InputError("one-way field: cannot open HDF5 file " + p.string());
  }
  ~H5Reader() {
    if (file_ >= 0) H5Fclose(file_);
  }
  hid_t file() const { return file_; }
  bool exists(const std::string& name) const {
    return H5Lexists(file_, name.c_str(), H5P_DEFAULT) > 0;
  }

  template <class T>
  std::vector<T> read(const std::string& name, hid_t type, std::size_t& rows,
                      std::size_t& cols) const {
    if (!exists(name)) fail(name, "missing");
    hid_t ds = H5Dopen2(file_, name.c_str(), H5P_DEFAULT);
    if (ds < 0) fail(name, "cannot be opened");
    hid_t space = H5Dget_space(ds);
    hsize_t dims[2] = {0, 1};
    const int rank = H5Sget_simple_extent_ndims(space);
    if (rank < 1 || rank > 2) {
      H5Sclose(space);
      H5Dclose(ds);
      fail(name, "must have rank 1 or 2");
    }
    H5Sget_simple_extent_dims(space, dims, nullptr);
    rows = dims[0];
    cols = rank == 2 ? dims[1] : 1;
    std::vector<T> out(rows * cols);
    herr_t st = out.empty() ? 0 : H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
    H5Sclose(space);
    H5Dclose(ds);
    if (st < 0) fail(name, "cannot be read");
    return out;
  }

  [[noreturn]] void fail(const std::string& name, const std::string& what) const {
    throw InputError("one-way field: dataset " + name + " of " + path_.string() + " " + what);
  }

 private:
  std::filesystem::path path_;
  hid_t file_ = -1;
};

std::string step_group(int i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "/step_%06d", i);
  return buf;
}

constexpr const char* kJetScalars[] = {"exit_diameter", "nozzle_diameter", "exit_velocity",
                                       "density", "viscosity"};

double* jet_scalar(JetFrame& f, int i) {
  double* v[] = {&f.exit_diameter, &f.nozzle_diameter, &f.exit_velocity, &f.density, &f.viscosity};
  return v[i];
}

void write_attribute(hid_t group, const char* name, const double* v, hsize_t n) {
  hid_t space = H5Screate_simple(1, &n, nullptr);
  hid_t a = H5Acreate2(group, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t st = a < 0 ? -1 : H5Awrite(a, H5T_NATIVE_DOUBLE, v);
  if (a >= 0) H5Aclose(a);
  H5Sclose(space);
  if (st < 0) throw RunError(std::string("jet frame: cannot write the attribute /jet ") + name);
}

/// Attribute `name` of /jet: exactly n doubles, else InputError naming it.
void read_attribute(hid_t group, const std::filesystem::path& p, const char* name, double* v,
                    hsize_t n) {
  const auto fail = [&](const std::string& what) {
    throw InputError("one-way field: attribute /jet " + std::string(name) + " of " + p.string() +
                     " " + what);
  };
  if (H5Aexists(group, name) <= 0) fail("missing");
  hid_t a = H5Aopen(group, name, H5P_DEFAULT);
  hid_t space = H5Aget_space(a);
  const hssize_t count = H5Sget_simple_extent_npoints(space);
  H5Sclose(space);
  const herr_t st = count == static_cast<hssize_t>(n) ? H5Aread(a, H5T_NATIVE_DOUBLE, v) : -1;
  H5Aclose(a);
  if (count != static_cast<hssize_t>(n)) fail("must hold " + std::to_string(n) + " value(s)");
  if (st < 0) fail("cannot be read as numbers");
}

}  // namespace

void write_jet_frame(const std::filesystem::path& h5, const JetFrame& f) {
  hid_t file = H5Fopen(h5.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (file < 0) throw RunError("jet frame: cannot open " + h5.string() + " for writing");
  if (H5Lexists(file, "/jet", H5P_DEFAULT) > 0) H5Ldelete(file, "/jet", H5P_DEFAULT);
  hid_t g = H5Gcreate2(file, "/jet", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  try {
    if (g < 0) throw RunError("jet frame: cannot create /jet in " + h5.string());
    const double axisymmetric = f.axisymmetric ? 1.0 : 0.0;
    write_attribute(g, "axisymmetric", &axisymmetric, 1);
    write_attribute(g, "origin", f.origin.data(), 3);
    write_attribute(g, "axis", f.axis.data(), 3);
    JetFrame copy = f;
    for (int i = 0; i < 5; ++i) write_attribute(g, kJetScalars[i], jet_scalar(copy, i), 1);
  } catch (...) {
    if (g >= 0) H5Gclose(g);
    H5Fclose(file);
    throw;
  }
  H5Gclose(g);
  H5Fclose(file);
}

std::optional<JetFrame> read_jet_frame(const std::filesystem::path& h5) {
  H5Reader in(h5);
  if (!in.exists("/jet")) return std::nullopt;
  hid_t g = H5Gopen2(in.file(), "/jet", H5P_DEFAULT);
  if (g < 0) in.fail("/jet", "cannot be opened as a group");
  JetFrame f;
  try {
    double axisymmetric = 0.0;
    read_attribute(g, h5, "axisymmetric", &axisymmetric, 1);
    f.axisymmetric = axisymmetric != 0.0;
    read_attribute(g, h5, "origin", f.origin.data(), 3);
    read_attribute(g, h5, "axis", f.axis.data(), 3);
    for (int i = 0; i < 5; ++i) read_attribute(g, h5, kJetScalars[i], jet_scalar(f, i), 1);
  } catch (...) {
    H5Gclose(g);
    throw;
  }
  H5Gclose(g);
  return f;
}

OneWayField::OneWayField(Mesh mesh, std::vector<Vec3> velocity)
    : mesh_(std::make_unique<Mesh>(std::move(mesh))), velocity_(std::move(velocity)) {
  if (velocity_.size() != mesh_->n_nodes())
    throw std::invalid_argument("OneWayField: " + std::to_string(velocity_.size()) +
                                " velocities for " + std::to_string(mesh_->n_nodes()) + " nodes");
  locator_ = std::make_unique<PointLocator>(*mesh_);
  // The copy box: the mesh's box widened by m (see the header), in the locator's dimensions.
  const Vec3 ext = mesh_->upper() - mesh_->lower();
  const double m = 1e-6 * ext.head(mesh_->dim()).maxCoeff();
  box_lo_ = mesh_->lower() - Vec3::Constant(m);
  box_hi_ = mesh_->upper() + Vec3::Constant(m);
  Copy c;
  c.offset = Vec3::Zero();
  c.always = true;
  copies_.push_back(c);
  index_copies();
}

OneWayField::OneWayField(OneWayField&&) noexcept = default;
OneWayField::~OneWayField() = default;

OneWayField OneWayField::load(const std::filesystem::path& h5, int step,
                              const std::string& dataset) {
  H5Reader in(h5);
  std::size_t nn, c3, nc, nv;
  const auto xyz = in.read<double>("/mesh/geometry", H5T_NATIVE_DOUBLE, nn, c3);
  if (c3 != 3) in.fail("/mesh/geometry", "must have 3 columns");
  auto topo = in.read<Index>("/mesh/topology", H5T_NATIVE_INT32, nc, nv);
  if (nv != 3 && nv != 4)
    in.fail("/mesh/topology", "must have 3 (triangles) or 4 (tetrahedra) columns");
  for (Index n : topo)
    if (n < 0 || static_cast<std::size_t>(n) >= nn)
      in.fail("/mesh/topology", "has a node index out of range");
  if (step < 0) {
    step = 0;
    while (in.exists(step_group(step + 1))) ++step;
    if (!in.exists(step_group(step)))
      in.fail(step_group(0), "missing (no output step in the file)");
  }
  const std::string name = step_group(step) + "/" + dataset;
  if (!in.exists(step_group(step))) in.fail(step_group(step), "missing");
  std::size_t nu, cu;
  const auto u = in.read<double>(name, H5T_NATIVE_DOUBLE, nu, cu);
  if (nu != nn || cu != 3) in.fail(name, "must have n_nodes rows and 3 columns");
  std::vector<Vec3> nodes(nn), vel(nn);
  for (std::size_t i = 0; i < nn; ++i) {
    nodes[i] = Vec3(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
    vel[i] = Vec3(u[3 * i], u[3 * i + 1], u[3 * i + 2]);
  }
  OneWayField field(Mesh(static_cast<int>(nv) - 1, std::move(nodes), std::move(topo), {}),
                    std::move(vel));
  if (auto frame = read_jet_frame(h5)) {
    try {
      field.set_jet_frame(*frame);
    } catch (const std::invalid_argument& e) {
      throw InputError("one-way field: the /jet frame of " + h5.string() +
                       " does not fit its mesh: " + e.what());
    }
  }
  return field;
}

void OneWayField::set_jet_frame(JetFrame f) {
  for (const Copy& c : copies_)
    if (c.jet)
      throw std::invalid_argument("OneWayField::set_jet_frame: the field already has jet copies");
  if (f.axisymmetric) {
    if (mesh_->dim() != 2)
      throw std::invalid_argument("an axisymmetric jet frame needs a 2D (x-r) mesh");
    if (f.axis != Vec3::UnitX() || f.origin.y() != 0.0 || f.origin.z() != 0.0)
      throw std::invalid_argument(
          "an axisymmetric jet frame has the axis +x and its origin on it (y = z = 0)");
  } else {
    if (mesh_->dim() != 3) throw std::invalid_argument("a 3D jet frame needs a 3D mesh");
    if (!(f.axis.norm() > 0.0)) throw std::invalid_argument("the jet frame's axis is zero");
    f.axis.normalize();
  }
  frame_ = f;
}

int OneWayField::add_copy(const Vec3& offset, std::vector<Interval> schedule) {
  for (const auto& iv : schedule)
    if (!(iv.on <= iv.off))
      throw std::invalid_argument("OneWayField: schedule interval with t_on > t_off");
  Copy c;
  c.offset = offset;
  c.always = schedule.empty();
  c.schedule = std::move(schedule);
  return push_copy(std::move(c));
}

int OneWayField::add_switched_copy(const Vec3& offset, bool on) {
  Copy c;
  c.offset = offset;
  c.switched = on;
  return push_copy(std::move(c));
}

int OneWayField::add_jet_copy(const Vec3& origin, const Vec3& axis, std::vector<Interval> schedule,
                              bool switched_only, bool on) {
  if (!frame_)
    throw std::logic_error("OneWayField: a jet copy needs the field's jet frame (set_jet_frame)");
  if (!(axis.norm() > 0.0) || !origin.allFinite() || !axis.allFinite())
    throw std::invalid_argument(
        "OneWayField: a jet copy needs a finite origin and a non-zero axis");
  for (const auto& iv : schedule)
    if (!(iv.on <= iv.off))
      throw std::invalid_argument("OneWayField: schedule interval with t_on > t_off");
  Copy c;
  c.jet = true;
  c.offset = origin;
  c.axis = axis.normalized();
  if (!frame_->axisymmetric)
    c.rotation = Eigen::Quaterniond::FromTwoVectors(frame_->axis, c.axis).toRotationMatrix();
  c.always = !switched_only && schedule.empty();
  c.switched = on;
  c.schedule = std::move(schedule);
  set_world_box(c);
  return push_copy(std::move(c));
}

// The world box of a jet copy, widened by a slack of 1e-9 of its size and position against
// the rounding of the map (relative 1e-15), so a point outside it maps outside B.
void OneWayField::set_world_box(Copy& c) const {
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  if (frame_->axisymmetric) {
    const Vec3 p0 = c.offset + (box_lo_.x() - frame_->origin.x()) * c.axis;
    const Vec3 p1 = c.offset + (box_hi_.x() - frame_->origin.x()) * c.axis;
    for (int k = 0; k < 3; ++k) {
      const double reach = box_hi_.y() * std::sqrt(std::max(0.0, 1.0 - c.axis[k] * c.axis[k]));
      lo[k] = std::min(p0[k], p1[k]) - reach;
      hi[k] = std::max(p0[k], p1[k]) + reach;
    }
  } else {
    for (int corner = 0; corner < 8; ++corner) {
      Vec3 q;
      for (int k = 0; k < 3; ++k) q[k] = (corner >> k) & 1 ? box_hi_[k] : box_lo_[k];
      const Vec3 w = c.offset + c.rotation * (q - frame_->origin);
      lo = lo.cwiseMin(w);
      hi = hi.cwiseMax(w);
    }
  }
  const double slack = 1e-9 * ((hi - lo).maxCoeff() + c.offset.lpNorm<Eigen::Infinity>() +
                               frame_->origin.lpNorm<Eigen::Infinity>());
  c.world_lo = lo - Vec3::Constant(slack);
  c.world_hi = hi + Vec3::Constant(slack);
}

int OneWayField::push_copy(Copy c) {
  if (explicit_copies_ && copies_.front().jet != c.jet)
    throw std::logic_error("OneWayField: a field's copies are all translations or all jets");
  if (!explicit_copies_) copies_.clear();
  explicit_copies_ = true;
  copies_.push_back(std::move(c));
  index_copies();
  return n_copies() - 1;
}

void OneWayField::switch_copy(int copy, bool on) {
  if (copy < 0 || copy >= n_copies())
    throw std::out_of_range("OneWayField::switch_copy: copy " + std::to_string(copy) + " of " +
                            std::to_string(n_copies()));
  copies_[copy].switched = on;
}

bool OneWayField::active(int copy, double t) const {
  const Copy& c = copies_[copy];
  if (c.switched || c.always) return true;
  for (const auto& iv : c.schedule)
    if (t >= iv.on && t < iv.off) return true;
  return false;
}

// The bins: along `axis`, bin(x) = ⌊(x − lo)·inv_width⌋, monotone in x (a rounded difference
// and a product by a positive constant are), so a copy registered in the bins of the ends of
// its world box, o_k + B widened by a rounding slack, is listed in the bin of every x with
// fl(x − o_k) ∈ B.
void OneWayField::index_copies() {
  const bool jets = copies_.front().jet;
  const int d = jets ? 3 : mesh_->dim(), n = n_copies();
  CopyBins b;
  double spread = -1.0;
  for (int k = 0; k < d; ++k) {
    double lo = copies_[0].offset[k], hi = lo;
    for (const Copy& c : copies_) {
      lo = std::min(lo, c.offset[k]);
      hi = std::max(hi, c.offset[k]);
    }
    if (hi - lo > spread) {
      spread = hi - lo;
      b.axis = k;
    }
  }
  const int a = b.axis;
  std::vector<double> end_lo(n), end_hi(n);
  double width = box_hi_[a] - box_lo_[a];
  if (jets) width = 0.0;
  for (int k = 0; k < n; ++k) {
    const Copy& c = copies_[k];
    if (c.jet) {
      end_lo[k] = c.world_lo[a];
      end_hi[k] = c.world_hi[a];
      width = std::max(width, end_hi[k] - end_lo[k]);
      continue;
    }
    const double o = c.offset[a];
    const double slack = 1e-12 * (std::abs(o) + std::abs(box_lo_[a]) + std::abs(box_hi_[a]));
    end_lo[k] = o + box_lo_[a] - slack;
    end_hi[k] = o + box_hi_[a] + slack;
  }
  b.lo = *std::min_element(end_lo.begin(), end_lo.end());
  const double span = *std::max_element(end_hi.begin(), end_hi.end()) - b.lo;
  const double target = std::min(std::ceil(span / width), 4.0 * n);  // bins about one box wide
  b.inv_width = span > 0.0 && target >= 1.0 ? target / span : 0.0;
  b.n_bins = static_cast<int>(std::floor(span * b.inv_width)) + 1;
  auto bin = [&](double x) {
    return std::clamp(static_cast<int>(std::floor((x - b.lo) * b.inv_width)), 0, b.n_bins - 1);
  };
  b.offsets.assign(b.n_bins + 1, 0);
  for (int k = 0; k < n; ++k)
    for (int i = bin(end_lo[k]); i <= bin(end_hi[k]); ++i) ++b.offsets[i + 1];
  for (int i = 0; i < b.n_bins; ++i) b.offsets[i + 1] += b.offsets[i];
  b.copies.resize(b.offsets[b.n_bins]);
  std::vector<int> fill(b.offsets.begin(), b.offsets.end() - 1);
  for (int k = 0; k < n; ++k)
    for (int i = bin(end_lo[k]); i <= bin(end_hi[k]); ++i) b.copies[fill[i]++] = k;
  bins_ = std::move(b);
}

bool OneWayField::in_box(int copy, const Vec3& x) const {
  const Copy& c = copies_[copy];
  if (c.jet)
    return (x.array() >= c.world_lo.array()).all() && (x.array() <= c.world_hi.array()).all();
  const Vec3& o = c.offset;
  for (int k = 0; k < mesh_->dim(); ++k) {
    const double y = x[k] - o[k];  // the coordinate the locator sees
    if (!(y >= box_lo_[k] && y <= box_hi_[k])) return false;
  }
  return true;
}

Vec3 OneWayField::field_point(const Copy& c, const Vec3& x, Vec3& e_r) const {
  const Vec3 d = x - c.offset;
  if (!frame_->axisymmetric) return frame_->origin + c.rotation.transpose() * d;
  const double s = d.dot(c.axis);
  const Vec3 radial = d - s * c.axis;
  const double rho = radial.norm();
  e_r = rho > 0.0 ? Vec3(radial / rho) : Vec3::Zero();
  return frame_->origin + Vec3(s, rho, 0.0);
}

Vec3 OneWayField::interpolate(int copy, const Vec3& x) const {
  const Copy& k = copies_[copy];
  Vec3 e_r = Vec3::Zero();
  const PointLocation loc = locator_->locate(k.jet ? field_point(k, x, e_r) : Vec3(x - k.offset));
  if (!loc.found()) return Vec3::Zero();
  const Index* c = mesh_->cell(loc.cell);
  Vec3 u = Vec3::Zero();
  for (int a = 0; a <= mesh_->dim(); ++a) u += loc.bary[a] * velocity_[c[a]];
  if (!k.jet) return u;
  if (!frame_->axisymmetric) return k.rotation * u;
  return u.x() * k.axis + u.y() * e_r;
}

Vec3 OneWayField::sample_copy(int copy, const Vec3& x) const {
  return in_box(copy, x) ? interpolate(copy, x) : Vec3::Zero();
}

// Over the active copies in index order, the larger |u| wins, a copy not containing x counting
// as u = 0 (the brute-force rule). Only the copies of x's bin whose box holds x are located;
// the others give 0, which changes the result only when the best |u|² is 0: then an earlier
// active copy outside x gives the zero vector first, as in the brute-force loop.
Vec3 OneWayField::sample(const Vec3& x, double t) const {
  Vec3 best = Vec3::Zero();
  double best_norm = -1.0;
  int best_copy = -1;
  const double s = (x[bins_.axis] - bins_.lo) * bins_.inv_width;
  if (!(s >= 0.0 && s < bins_.n_bins)) return best;  // no copy box holds x
  const int bin = static_cast<int>(s);
  for (int i = bins_.offsets[bin]; i < bins_.offsets[bin + 1]; ++i) {
    const int k = bins_.copies[i];
    if (!active(k, t) || !in_box(k, x)) continue;
    const Vec3 u = interpolate(k, x);
    const double n = u.squaredNorm();
    if (n > best_norm) {
      best = u;
      best_norm = n;
      best_copy = k;
    }
  }
  if (best_norm == 0.0)
    for (int k = 0; k < best_copy; ++k)
      if (active(k, t) && !in_box(k, x)) return Vec3::Zero();
  return best;
}

// ---- OneWayCoupling ---------------------------------------------------------------------

namespace {

ImplicitDragSettings drag_settings(const OneWaySettings& s, int dim) {
  ImplicitDragSettings d;
  d.law = s.drag_law;
  d.drag = s.drag;
  d.density = s.density;
  d.viscosity = s.viscosity;
  d.dim = dim;
  d.shapes = s.shapes;
  return d;
}

}  // namespace

OneWayCoupling::OneWayCoupling(const OneWayField& field, nscd::GrainSystem& grains,
                               OneWaySettings settings, PhaseTimers* timers)
    : field_(field),
      grains_(grains),
      settings_(std::move(settings)),
      timers_(timers ? timers : &own_timers_),
      implicit_drag_(drag_settings(settings_, grains.dim())) {}

nscd::StepDiagnostics OneWayCoupling::step(double dt) {
  auto& g = grains_.grains();
  const Index n = g.size();
  {
    auto scope = timers_->scope("coupling: one-way forces");
    drag_.assign(n, Vec3::Zero());
    const double t_end = time_ + dt;
    for (Index p = 0; p < n; ++p) {
      const double V = grain_volume(grains_, p);
      const Vec3 f_b =
          settings_.buoyancy ? Vec3(-settings_.density * V * settings_.gravity) : Vec3::Zero();
      const double im = g.inv_mass[p];
      const Vec3 v_tilde = g.v[p] + dt * (settings_.gravity + f_b * im);
      const Vec3 w = field_.sample(g.x[p], t_end) - v_tilde;
      drag_[p] = implicit_drag_.force(drag_grain(grains_, p, im, w), w, 1.0, dt);
      g.force[p] = g.mass[p] * settings_.gravity + f_b + drag_[p];
      g.torque[p] = Vec3::Zero();
    }
  }
  {
    auto scope = timers_->scope("grains (NSCD)");
    grains_.step(dt);
  }
  ++n_steps_;
  time_ += dt;
  for (Index p = 0; p < g.size(); ++p)
    if (!g.x[p].allFinite() || !g.v[p].allFinite()) {
      std::ostringstream os;
      os << "divergence at one-way step " << n_steps_ << ", t = " << time_ << " s: NaN in grain "
         << g.id[p];
      throw RunError(os.str());
    }
  return grains_.diagnostics();
}

}  // namespace sortflow::coupling
