#include "coupling/one_way_field.h"

#include <hdf5.h>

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
    if (!std::filesystem::exists(p)) throw InputError("one-way field: file " + p.string() + " not found");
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
  bool exists(const std::string& name) const { return H5Lexists(file_, name.c_str(), H5P_DEFAULT) > 0; }

  template <class T>
  std::vector<T> read(const std::string& name, hid_t type, std::size_t& rows, std::size_t& cols) const {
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
    throw std::invalid_argument("OneWayField: " + std::to_string(velocity_.size()) + " velocities for " +
                                std::to_string(mesh_->n_nodes()) + " nodes");
  locator_ = std::make_unique<PointLocator>(*mesh_);
  copies_.push_back({Vec3::Zero(), {}});
}

OneWayField::OneWayField(OneWayField&&) noexcept = default;
OneWayField::~OneWayField() = default;

OneWayField OneWayField::load(const std::filesystem::path& h5, int step, const std::string& dataset) {
  H5Reader in(h5);
  std::size_t nn, c3, nc, nv;
  const auto xyz = in.read<double>("/mesh/geometry", H5T_NATIVE_DOUBLE, nn, c3);
  if (c3 != 3) in.fail("/mesh/geometry", "must have 3 columns");
  auto topo = in.read<Index>("/mesh/topology", H5T_NATIVE_INT32, nc, nv);
  if (nv != 3 && nv != 4) in.fail("/mesh/topology", "must have 3 (triangles) or 4 (tetrahedra) columns");
  for (Index n : topo)
    if (n < 0 || static_cast<std::size_t>(n) >= nn) in.fail("/mesh/topology", "has a node index out of range");
  if (step < 0) {
    step = 0;
    while (in.exists(step_group(step + 1))) ++step;
    if (!in.exists(step_group(step))) in.fail(step_group(0), "missing (no output step in the file)");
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
  return OneWayField(Mesh(static_cast<int>(nv) - 1, std::move(nodes), std::move(topo), {}), std::move(vel));
}

int OneWayField::add_copy(const Vec3& offset, std::vector<Interval> schedule) {
  for (const auto& iv : schedule)
    if (!(iv.on <= iv.off)) throw std::invalid_argument("OneWayField: schedule interval with t_on > t_off");
  if (!explicit_copies_) copies_.clear();
  explicit_copies_ = true;
  copies_.push_back({offset, std::move(schedule)});
  return n_copies() - 1;
}

bool OneWayField::active(int copy, double t) const {
  const auto& s = copies_[copy].schedule;
  if (s.empty()) return true;
  for (const auto& iv : s)
    if (t >= iv.on && t < iv.off) return true;
  return false;
}

Vec3 OneWayField::sample_copy(int copy, const Vec3& x) const {
  const PointLocation loc = locator_->locate(x - copies_[copy].offset);
  if (!loc.found()) return Vec3::Zero();
  const Index* c = mesh_->cell(loc.cell);
  Vec3 u = Vec3::Zero();
  for (int a = 0; a <= mesh_->dim(); ++a) u += loc.bary[a] * velocity_[c[a]];
  return u;
}

Vec3 OneWayField::sample(const Vec3& x, double t) const {
  Vec3 best = Vec3::Zero();
  double best_norm = -1.0;
  for (int k = 0; k < n_copies(); ++k) {
    if (!active(k, t)) continue;
    const Vec3 u = sample_copy(k, x);
    const double n = u.squaredNorm();
    if (n > best_norm) {
      best = u;
      best_norm = n;
    }
  }
  return best;
}

// ---- OneWayCoupling ---------------------------------------------------------------------

OneWayCoupling::OneWayCoupling(const OneWayField& field, nscd::GrainSystem& grains, OneWaySettings settings,
                               PhaseTimers* timers)
    : field_(field), grains_(grains), settings_(std::move(settings)), timers_(timers ? timers : &own_timers_),
      law_(drag_laws().get(settings_.drag_law)(settings_.drag)) {}

double OneWayCoupling::gamma(Index p, double slip) const {
  const auto& g = grains_.grains();
  DragInput in;
  in.density = settings_.density;
  in.viscosity = settings_.viscosity;
  in.porosity = 1.0;
  in.diameter = 2.0 * g.radius[p];
  in.slip = slip;
  double gam = law_->gamma(in);
  if (grains_.dim() == 2) gam *= 3.0 / (4.0 * g.radius[p]);  // sphere drag per unit disk thickness
  return gam;
}

nscd::StepDiagnostics OneWayCoupling::step(double dt) {
  auto& g = grains_.grains();
  const Index n = g.size();
  {
    auto scope = timers_->scope("coupling: one-way forces");
    drag_.assign(n, Vec3::Zero());
    const double t_end = time_ + dt;
    for (Index p = 0; p < n; ++p) {
      const double r = g.radius[p];
      const double V = grains_.dim() == 2 ? M_PI * r * r : 4.0 / 3.0 * M_PI * r * r * r;
      const Vec3 f_b = settings_.buoyancy ? Vec3(-settings_.density * V * settings_.gravity) : Vec3::Zero();
      const double im = g.inv_mass[p];
      const Vec3 v_tilde = g.v[p] + dt * (settings_.gravity + f_b * im);
      const Vec3 w = field_.sample(g.x[p], t_end) - v_tilde;
      const double slip = w.norm();
      double gam = gamma(p, slip);
      for (int it = 0; it < 4; ++it) gam = gamma(p, slip / (1.0 + gam * dt * im));
      drag_[p] = gam / (1.0 + gam * dt * im) * w;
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
      os << "divergence at one-way step " << n_steps_ << ", t = " << time_ << " s: NaN in grain " << g.id[p];
      throw RunError(os.str());
    }
  return grains_.diagnostics();
}

}  // namespace sortflow::coupling
