#include "coupling/one_way_field.h"

#include <hdf5.h>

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

}  // namespace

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
  return OneWayField(Mesh(static_cast<int>(nv) - 1, std::move(nodes), std::move(topo), {}),
                     std::move(vel));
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

int OneWayField::push_copy(Copy c) {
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
  const int d = mesh_->dim(), n = n_copies();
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
  for (int k = 0; k < n; ++k) {
    const double o = copies_[k].offset[a];
    const double slack = 1e-12 * (std::abs(o) + std::abs(box_lo_[a]) + std::abs(box_hi_[a]));
    end_lo[k] = o + box_lo_[a] - slack;
    end_hi[k] = o + box_hi_[a] + slack;
  }
  b.lo = *std::min_element(end_lo.begin(), end_lo.end());
  const double span = *std::max_element(end_hi.begin(), end_hi.end()) - b.lo;
  const double width = box_hi_[a] - box_lo_[a];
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
  const Vec3& o = copies_[copy].offset;
  for (int k = 0; k < mesh_->dim(); ++k) {
    const double y = x[k] - o[k];  // the coordinate the locator sees
    if (!(y >= box_lo_[k] && y <= box_hi_[k])) return false;
  }
  return true;
}

Vec3 OneWayField::interpolate(int copy, const Vec3& x) const {
  const PointLocation loc = locator_->locate(x - copies_[copy].offset);
  if (!loc.found()) return Vec3::Zero();
  const Index* c = mesh_->cell(loc.cell);
  Vec3 u = Vec3::Zero();
  for (int a = 0; a <= mesh_->dim(); ++a) u += loc.bary[a] * velocity_[c[a]];
  return u;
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
