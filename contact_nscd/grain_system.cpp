#include "contact_nscd/grain_system.h"

#include "contact_nscd/rigid_rotation.h"
#include "contact_nscd/cluster_stepper.h"
#include "contact_nscd/parallel_loop.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <stdexcept>

namespace sortflow::nscd {

namespace {

double thread_cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::uint64_t pair_key(Index id_a, Index id_b) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(id_a)) << 32) |
         static_cast<std::uint32_t>(id_b);
}
// kinds 1-3 in bits 29-30; finite (4) sets bit 31 alone, as no obstacle has kind 0 (grain)
std::uint64_t obstacle_key(Index id_a, ContactKind kind, Index prim) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(id_a)) << 32) | (1u << 31) |
         (static_cast<std::uint32_t>(kind) << 29) | static_cast<std::uint32_t>(prim);
}

}  // namespace

GrainSystem::GrainSystem(int dim, NscdSettings settings)
    : dim_(dim), settings_(std::move(settings)), grains_(dim), obstacles_(dim) {}
GrainSystem::~GrainSystem() = default;
GrainSystem::GrainSystem(GrainSystem&&) noexcept = default;
GrainSystem& GrainSystem::operator=(GrainSystem&&) noexcept = default;

int GrainSystem::add_shape(ClusterShape shape) {
  if (dim_ != 3) throw std::invalid_argument("GrainSystem::add_shape: clusters are 3D only");
  shapes_.push_back(std::move(shape));
  return static_cast<int>(shapes_.size()) - 1;
}

Index GrainSystem::add_cluster(const Vec3& x, const Eigen::Quaterniond& q, int shape,
                               double density, int material, const Vec3& v, const Vec3& w) {
  if (dim_ != 3) throw std::invalid_argument("GrainSystem::add_cluster: clusters are 3D only");
  if (shape < 0 || shape >= static_cast<int>(shapes_.size()))
    throw std::invalid_argument("GrainSystem::add_cluster: unknown shape index " +
                                std::to_string(shape));
  if (!(density > 0))
    throw std::invalid_argument("GrainSystem::add_cluster: density must be > 0, got " +
                                std::to_string(density));
  const ClusterShape& s = shapes_[shape];
  const Vec3 moments = density * s.inertia;
  const Index id = grains_.add_with_mass(x, s.bounding_radius, density * s.volume,
                                         moments.minCoeff(), material, v, w);
  grains_.make_last_cluster(shape, moments.cwiseInverse(), q);
  return id;
}

void GrainSystem::member_spheres(std::vector<Vec3>& x, std::vector<double>& r,
                                 std::vector<Index>& body_index) const {
  x.clear();
  r.clear();
  body_index.clear();
  for (Index i = 0; i < grains_.size(); ++i) {
    const int k = grains_.shape[i];
    if (k < 0) {
      x.push_back(grains_.x[i]);
      r.push_back(grains_.radius[i]);
      body_index.push_back(i);
      continue;
    }
    const Mat3 R = grains_.q[i].toRotationMatrix();
    for (Index m = 0; m < shapes_[k].size(); ++m) {
      x.push_back(grains_.x[i] + R * shapes_[k].offsets[m]);
      r.push_back(shapes_[k].radii[m]);
      body_index.push_back(i);
    }
  }
}

double GrainSystem::v_max(double dt) const {
  return parallel_max(grains_.size(), 2048, 0.0, [&](Index i) {
    return grains_.v[i].norm() + grains_.force[i].norm() * grains_.inv_mass[i] * dt;
  });
}

int substep_count(double dt, double v_max, double r_min, const NscdSettings& s) {
  const int n = std::max(s.n_min, 1);
  if (r_min <= 0) return n;
  const double k = std::ceil(s.sub_step_factor * v_max * dt / r_min);
  return std::max(n, static_cast<int>(std::min(k, 1e6)));
}

int GrainSystem::n_substeps_for(double dt) const {
  // a moving plate, wall or cylinder counts as a grain of its speed (0 without them)
  const double v_obs = obstacles_.max_finite_speed(t_, dt);
  if (has_clusters()) return ClusterStepper::n_substeps_for(dt, grains_, shapes_, settings_, v_obs);
  const double r_min = grains_.min_radius();
  return substep_count(dt, r_min > 0 ? std::max(v_max(dt), v_obs) : 0.0, r_min, settings_);
}

void GrainSystem::prepare() {
  if (settings_.n_threads > 0) omp_set_num_threads(settings_.n_threads);
  if (!solver_ || solver_name_ != settings_.solver) {
    solver_ = contact_solvers().get(settings_.solver)();
    solver_name_ = settings_.solver;
  }
  if (settings_.overlap_correction != "velocity" && settings_.overlap_correction != "position")
    throw std::invalid_argument(
        "NscdSettings::overlap_correction must be \"velocity\" or "
        "\"position\", got \"" +
        settings_.overlap_correction + "\"");
  if (!obstacles_.finalized()) obstacles_.finalize();
  alert_ = settings_.alert > 0 ? settings_.alert : 0.25 * grains_.min_radius();
}

void GrainSystem::step(double dt) {
  prepare();
  if (has_clusters()) {  // the general path (cluster_stepper.h)
    if (!cluster_) cluster_ = std::make_unique<ClusterStepper>();
    ClusterWorld world{grains_, obstacles_, laws_, settings_, shapes_, t_, h_prev_, diag_};
    cluster_->step(dt, world);
    return;
  }
  diag_ = StepDiagnostics{};
  diag_.group_force.assign(obstacles_.n_groups(), Vec3::Zero());
  long builds0 = detection_.n_builds();
  step_dt_ = dt;
  const int n_sub = n_substeps_for(dt);
  const double h = dt / n_sub;
  long solves = 0;
  for (int k = 0; k < n_sub; ++k) {
    substep(h, settings_.tol, 0);
    ++solves;
  }
  diag_.n_grains = grains_.size();
  diag_.n_rebuilds = detection_.n_builds() - builds0;
  double row_solves = std::max<double>(1.0, static_cast<double>(rows_.size()) * diag_.n_substeps);
  diag_.pops_per_contact = diag_.pops / row_solves;
  for (auto& f : diag_.group_force) f /= dt;
  if (diag_.n_warnings > 0) diag_.status = SolveStatus::budget_exhausted;
}

void GrainSystem::substep(double h, double tol, int depth) {
  double t0 = now();
  obstacles_.update(t_);
  if (grains_.revision() != revision_seen_ ||
      detection_.needs_rebuild(grains_, obstacles_, alert_, h, v_max(h)))
    rebuild();
  double t1 = now();
  diag_.time_detection += t1 - t0;
  const bool can_split = depth < settings_.max_splits;
  free_velocity(h);                // saves v0_, w0_
  update_rows(h, tol, can_split);  // saves p_save_, m_save_ when can_split
  double t2 = now();
  diag_.time_rows += t2 - t1;
  const double c2 = thread_cpu_now();
  SolveResult res = solve(h, tol);
  diag_.cpu_time_solve += thread_cpu_now() - c2;
  double t3 = now();
  diag_.time_solve += t3 - t2;
  diag_.pops += res.pops;
  diag_.sweeps += res.sweeps;
  diag_.checked += res.checked;
  if (res.status == SolveStatus::budget_exhausted && can_split) {
    ++diag_.n_splits;
    std::copy(v0_.begin(), v0_.end(), grains_.v.begin());
    std::copy(w0_.begin(), w0_.end(), grains_.w.begin());
    for (std::size_t r = 0; r < rows_.size(); ++r) rows_[r].P = p_save_[r];
    for (std::size_t r = 0; r < rolling_.size(); ++r) rolling_[r].M = m_save_[r];
    substep(0.5 * h, 0.5 * tol, depth + 1);
    substep(0.5 * h, 0.5 * tol, depth + 1);
    return;
  }
  if (res.status == SolveStatus::budget_exhausted) ++diag_.n_warnings;
  double pen = finish_substep(h);
  if (corrects_positions()) pen = correct_positions(tol, pen);
  diag_.max_interpenetration = std::max(diag_.max_interpenetration, pen);
  integrate(h);
  diag_.time_integrate += now() - t3;
  h_prev_ = h;
  t_ += h;
  ++diag_.n_substeps;
}

void GrainSystem::rebuild() {
  const bool same_grains = keep_previous_rows();
  detection_.build(grains_, obstacles_, alert_, settings_.sort_by_cell, candidates_);
  make_rows(same_grains);
  revision_seen_ = grains_.revision();
  build_body_rows(rows_, grains_.size(), body_offsets_, body_rows_);
  obstacle_rows_.clear();
  for (Index r = 0; r < static_cast<Index>(rows_.size()); ++r)
    if (rows_[r].b < 0) obstacle_rows_.push_back(r);
  compute_queue_order();
  compute_regions();
}

bool GrainSystem::keep_previous_rows() {
  // Keep the previous rows, keys and adjacency (by the grains' old indices) for the warm
  // start: a new row finds its old row among the old rows of its grain a (a handful), by key.
  // The buffers are swapped, not reallocated (no page faults on every rebuild).
  old_rows_.swap(rows_);
  old_rolling_.swap(rolling_);
  old_refs_.swap(refs_);
  old_offsets_.swap(body_offsets_);
  old_body_rows_.swap(body_rows_);
  const Index n_old = static_cast<Index>(old_offsets_.empty() ? 0 : old_offsets_.size() - 1);
  // old index of each grain id (ids present before the build)
  Index max_id = -1;
  for (Index i = 0; i < n_old && i < grains_.size(); ++i) max_id = std::max(max_id, grains_.id[i]);
  const bool same_grains = grains_.revision() == revision_seen_ && n_old == grains_.size();
  old_index_of_id_.assign(same_grains ? max_id + 1 : 0, -1);
  if (same_grains)
    for (Index i = 0; i < n_old; ++i) old_index_of_id_[grains_.id[i]] = i;
  return same_grains;
}

void GrainSystem::make_rows(bool same_grains) {
  const Index n_rows = static_cast<Index>(candidates_.size());
  // grow with headroom: the row count creeps up while a pile compacts, and an exact-size
  // reallocation at every rebuild costs page faults on fresh memory
  if (rows_.capacity() < static_cast<std::size_t>(n_rows)) rows_.reserve(n_rows + n_rows / 4);
  if (refs_.capacity() < static_cast<std::size_t>(n_rows)) refs_.reserve(n_rows + n_rows / 4);
  rows_.assign(n_rows, ContactRow{});
  const bool rolling = has_rolling();
  if (rolling) {
    if (rolling_.capacity() < static_cast<std::size_t>(n_rows))
      rolling_.reserve(n_rows + n_rows / 4);
    rolling_.assign(n_rows, RollingRow{});
  } else {
    rolling_.clear();
  }
  const bool old_rolling = old_rolling_.size() == old_rows_.size();
  refs_.resize(n_rows);
  // Fallback matching by sorted keys when grains were inserted or removed since the last build.
  std::vector<std::pair<std::uint64_t, Index>> sorted_old;
  if (!same_grains) {
    sorted_old.resize(old_refs_.size());
    for (std::size_t r = 0; r < old_refs_.size(); ++r)
      sorted_old[r] = {old_refs_[r].key, static_cast<Index>(r)};
    std::sort(sorted_old.begin(), sorted_old.end());
  }
  parallel_for(n_rows, 4096, [&](Index r) {
    const Candidate& c = candidates_[r];
    ContactRow& row = rows_[r];
    RowRef& ref = refs_[r];
    row.a = c.a;
    row.b = c.b;
    ref.kind = c.kind;
    ref.prim = c.prim;
    ref.group = -1;
    if (c.kind == ContactKind::grain) {
      ref.key = pair_key(grains_.id[c.a], grains_.id[c.b]);
    } else {
      ref.key = obstacle_key(grains_.id[c.a], c.kind, c.prim);
      ref.group = obstacles_.group_of(c.kind, c.prim);
    }
    const Index found = old_row_of(ref.key, grains_.id[c.a], same_grains, sorted_old);
    if (found >= 0) {
      row.P = old_rows_[found].P;
      if (rolling && old_rolling) rolling_[r].M = old_rolling_[found].M;
    }
  });
}

Index GrainSystem::old_row_of(
    std::uint64_t key, Index id_a, bool same_grains,
    const std::vector<std::pair<std::uint64_t, Index>>& sorted_old) const {
  if (!same_grains) {
    auto it =
        std::lower_bound(sorted_old.begin(), sorted_old.end(), std::make_pair(key, Index(-1)));
    return it != sorted_old.end() && it->first == key ? it->second : -1;
  }
  const Index oa = id_a < static_cast<Index>(old_index_of_id_.size()) ? old_index_of_id_[id_a] : -1;
  if (oa < 0) return -1;
  for (Index k = old_offsets_[oa], e = old_offsets_[oa + 1]; k < e; ++k)
    if (old_refs_[old_body_rows_[k]].key == key) return old_body_rows_[k];
  return -1;
}

void GrainSystem::compute_regions() {
  // Spatial regions for the parallel queue: slabs along the longest extent, as many as asked
  // (n_regions; 0: one per thread), so that the answer does not depend on the thread count.
  const Index n = grains_.size();
  const Index n_rows = static_cast<Index>(rows_.size());
  const int nr = region_count(settings_, omp_get_max_threads());
  regions_.n_regions = 1;
  regions_.region_of_row.clear();
  if (!(nr >= 2 && n_rows >= settings_.min_rows_parallel && n > 0)) return;
  const auto [lo, hi] = grains_.bounding_box();
  // the longest extent; within 10 % of it, the last axis (the slowest in the detection's
  // cell order, so each region's grains and rows are contiguous in memory and the threads
  // do not share cache lines)
  int axis = dim_ - 1;
  for (int k = 0; k < dim_; ++k)
    if (hi[k] - lo[k] > 1.1 * (hi[axis] - lo[axis])) axis = k;
  std::vector<double> coord(n);
  for (Index i = 0; i < n; ++i) coord[i] = grains_.x[i][axis];
  std::vector<double> sorted = coord;
  std::vector<double> cuts;
  for (int k = 1; k < nr; ++k) {
    auto mid = sorted.begin() + static_cast<long>(n) * k / nr;
    std::nth_element(sorted.begin(), mid, sorted.end());
    cuts.push_back(*mid);
  }
  std::sort(cuts.begin(), cuts.end());
  std::vector<int> region(n);
  for (Index i = 0; i < n; ++i)
    region[i] =
        static_cast<int>(std::upper_bound(cuts.begin(), cuts.end(), coord[i]) - cuts.begin());
  regions_.n_regions = nr;
  regions_.region_of_row.resize(n_rows);
  for (Index r = 0; r < n_rows; ++r) {
    int ra = region[rows_[r].a];
    regions_.region_of_row[r] = rows_[r].b < 0 || region[rows_[r].b] == ra ? ra : -1;
  }
}

void GrainSystem::compute_queue_order() {
  queue_order_.clear();
  const std::string& mode = settings_.queue_order;
  if (mode != "bottom_up" && mode != "top_down") return;  // "rows": row (cell) order
  if (rows_.empty()) return;
  // direction of the mean external force (gravity + fluid): "down"
  Vec3 f = Vec3::Zero();
  for (Index i = 0; i < grains_.size(); ++i) f += grains_.force[i];
  if (f.norm() == 0.0) return;
  f.normalize();
  const Index n_rows = static_cast<Index>(rows_.size());
  std::vector<std::pair<double, Index>> key(n_rows);
  for (Index r = 0; r < n_rows; ++r) {
    const ContactRow& c = rows_[r];
    double depth = grains_.x[c.a].dot(f);
    if (c.b >= 0) depth = 0.5 * (depth + grains_.x[c.b].dot(f));
    key[r] = {mode == "top_down" ? depth : -depth, r};  // bottom_up: deepest first
  }
  std::sort(key.begin(), key.end());
  queue_order_.resize(n_rows);
  for (Index r = 0; r < n_rows; ++r) queue_order_[r] = key[r].second;
}

void GrainSystem::free_velocity(double h) {
  const Index n = grains_.size();
  v0_.resize(n);
  w0_.resize(n);
  parallel_for(n, 2048, [&](Index i) {
    v0_[i] = grains_.v[i];
    w0_[i] = grains_.w[i];
    grains_.v[i] += h * grains_.inv_mass[i] * grains_.force[i];
    Vec3 dw = h * grains_.inv_inertia[i] * grains_.torque[i];
    if (dim_ == 2) dw.x() = dw.y() = 0.0;
    grains_.w[i] += dw;
  });
}

void GrainSystem::update_rows(double h, double tol, bool save) {
  const Index n_rows = static_cast<Index>(rows_.size());
  // the law table may have changed since the rows were built (laws() is writable)
  const bool rolling = has_rolling();
  if (rolling != !rolling_.empty()) rolling_.assign(rolling ? n_rows : 0, RollingRow{});
  if (save) {  // the previous impulses, before they are rescaled
    p_save_.resize(n_rows);
    m_save_.resize(rolling ? n_rows : 0);
  }
  // overlap_correction = "position": overlaps are held here and corrected in the positions
  const RowUpdate u{h,
                    h_prev_ > 0 ? h / h_prev_ : 1.0,
                    settings_.slop * tol,
                    !corrects_positions(),
                    v0_.data(),
                    w0_.data()};
  parallel_for(n_rows, 2048, [&](Index r) {
    ContactRow& c = rows_[r];
    RowRef& ref = refs_[r];
    RollingRow* rr = rolling ? &rolling_[r] : nullptr;
    if (save) {
      p_save_[r] = c.P;
      if (rr) m_save_[r] = rr->M;
    }
    ref.valid = true;
    const RowGeometry geo = c.b >= 0 ? grain_pair_geometry(c) : obstacle_geometry(c, ref, h);
    ref.gap = geo.gap;
    c.inv_w_nn = 1.0 / geo.w_nn;
    c.inv_w_tt = 1.0 / geo.w_tt;
    if (ref.valid) {
      set_law_terms(c, rr, laws_.law(grains_.material[c.a], geo.mat_b), geo.gap, u);
    } else {  // the obstacle's feature was not reported: an inactive row
      c.u_target = -1e300;
      c.mu = 0.0;
      c.P.setZero();
      if (rr) *rr = RollingRow{};
    }
  });
}

GrainSystem::RowGeometry GrainSystem::grain_pair_geometry(ContactRow& c) const {
  const Grains& g = grains_;
  const Index a = c.a, b = c.b;
  Vec3 d = g.x[a] - g.x[b];
  double dist = d.norm();
  c.n = dist > 0 ? Vec3(d / dist) : Vec3::UnitY();
  const double gap = dist - g.radius[a] - g.radius[b];
  // lever arms to the mid-gap point: both bodies' points coincide, so the pair of
  // impulses carries no net moment (angular momentum conserved with friction)
  c.ra = g.radius[a] + 0.5 * gap;
  c.rb = g.radius[b] + 0.5 * gap;
  c.u_b.setZero();
  const double w_nn = g.inv_mass[a] + g.inv_mass[b];
  const double w_tt = w_nn + c.ra * c.ra * g.inv_inertia[a] + c.rb * c.rb * g.inv_inertia[b];
  return RowGeometry{gap, g.material[b], w_nn, w_tt};
}

GrainSystem::RowGeometry GrainSystem::obstacle_geometry(ContactRow& c, RowRef& ref,
                                                        double h) const {
  const Grains& g = grains_;
  const Index a = c.a;
  const ObstacleContact oc = obstacles_.contact(ref.kind, ref.prim, g.x[a], g.radius[a]);
  const double gap = oc.gap;
  const Vec3 q = oc.q;  // the obstacle point
  c.n = oc.n;
  ref.valid = oc.valid;
  c.ra = g.radius[a] + gap;  // to the obstacle point q
  c.rb = 0.0;
  c.u_b = obstacles_.point_velocity(ref.group, q, c.n, h);
  const double w_nn = g.inv_mass[a];
  const double w_tt = w_nn + c.ra * c.ra * g.inv_inertia[a];
  return RowGeometry{gap, obstacles_.group(ref.group).material, w_nn, w_tt};
}

void GrainSystem::set_law_terms(ContactRow& c, RollingRow* rr, const PairLaw& law, double gap,
                                const RowUpdate& u) const {
  const Grains& g = grains_;
  const Index a = c.a;
  c.mu = law.mu;
  if (rr) {
    const double ra = g.radius[a], rb = c.b >= 0 ? g.radius[c.b] : 0.0;
    rr->inv_w_rr = 1.0 / (g.inv_inertia[a] + (c.b >= 0 ? g.inv_inertia[c.b] : 0.0));
    rr->mu_r_len = law.mu_r > 0 ? law.mu_r * (c.b >= 0 ? ra * rb / (ra + rb) : ra) : 0.0;
    rr->M *= u.scale;
  }
  // overlaps up to the slop are held (u* = 0), deeper ones pushed back to the slop (or, with
  // overlap_correction = "position", held too and corrected after the solve)
  c.u_target = gap >= 0.0 ? -gap / u.h : u.push_out ? std::max(0.0, -gap - u.slop) / u.h : 0.0;
  if (law.e > 0.0) {
    const double un_free = relative_velocity(c, g.v.data(), g.w.data()).dot(c.n);
    if (gap + u.h * un_free <= 0.0) {
      const double un_minus = relative_velocity(c, u.v0, u.w0).dot(c.n);
      c.u_target = std::max(c.u_target, -law.e * std::min(un_minus, 0.0));
    }
  }
  c.P *= u.scale;
}

bool GrainSystem::has_rolling() const {
  for (int a = 0; a < laws_.n_materials(); ++a)
    for (int b = 0; b < laws_.n_materials(); ++b)
      if (laws_.law(a, b).mu_r > 0) return true;
  return false;
}

SolveResult GrainSystem::solve(double h, double tol) {
  ContactProblem p;
  p.rows = rows_;
  p.v = grains_.v;
  p.w = grains_.w;
  p.inv_mass = grains_.inv_mass;
  p.inv_inertia = grains_.inv_inertia;
  p.body_offsets = body_offsets_;
  p.body_rows = body_rows_;
  p.h = h;
  p.tol = (1.0 - settings_.slop) * tol;  // held overlaps (<= slop tol) + tolerance <= tol
  p.max_pops_per_contact = settings_.max_pops_per_contact;
  p.warm_start = true;
  p.relax = settings_.relax;
  p.requeue = settings_.requeue;
  p.check_friction = settings_.check_friction;
  if (!queue_order_.empty()) p.order = queue_order_;
  p.rolling = !rolling_.empty();
  p.rolling_rows = rolling_;
  return solver_->solve(p, regions_.n_regions > 1 ? &regions_ : nullptr);
}

double GrainSystem::finish_substep(double h) {
  const Index n_rows = static_cast<Index>(rows_.size());
  double pen = 0.0;
  Index active = 0;
  const Vec3* v = grains_.v.data();
  const Vec3* w = grains_.w.data();
  end_gap_.resize(n_rows);
  double* end_gap = end_gap_.data();
  // (the plain loop below n_rows = 2048: parallel_loop.h)
  auto row_end = [&](Index r, double& pen_r, Index& active_r) {  // (the reduction's copies)
    const ContactRow& c = rows_[r];
    if (!refs_[r].valid) {
      end_gap[r] = 1e300;  // inactive (PositionProblem::gap)
      return;
    }
    const double un = relative_velocity(c, v, w).dot(c.n);
    end_gap[r] = refs_[r].gap + h * un;
    pen_r = std::max(pen_r, -end_gap[r]);
    if (c.P.dot(c.n) > 0.0) ++active_r;
  };
  if (n_rows > 2048) {
#pragma omp parallel for reduction(max : pen) reduction(+ : active) schedule(static)
    for (Index r = 0; r < n_rows; ++r) row_end(r, pen, active);
  } else {
    for (Index r = 0; r < n_rows; ++r) row_end(r, pen, active);
  }
  for (Index r : obstacle_rows_) diag_.group_force[refs_[r].group] -= rows_[r].P;
  diag_.n_candidates = n_rows;
  diag_.n_contacts = active;
  return pen;
}

double GrainSystem::correct_positions(double tol, double pen) {
  PositionProblem pp;
  pp.rows = rows_;
  pp.gap = end_gap_;
  pp.inv_mass = grains_.inv_mass;
  pp.body_offsets = body_offsets_;
  pp.body_rows = body_rows_;
  pp.slop = settings_.slop * tol;
  pp.tol = 0.1 * (1.0 - settings_.slop) * tol;
  pp.limit = tol - 2.0 * pp.tol;  // end-of-step overlaps <= limit + accuracy < tol
  // changes above the accuracy are passed on (a smaller threshold, as requeue < 1 does in the
  // velocity solve, only spread the corrections further: 1.6x the pops on the bench pile)
  pp.requeue = 1.0;
  pp.max_pops_per_contact = settings_.max_pops_per_contact;
  if (regions_.n_regions > 1) {  // the velocity solve's regions (min_rows_parallel)
    pp.region_of_row = regions_.region_of_row;
    pp.n_regions = regions_.n_regions;
  }
  const PositionResult res = corrector_.solve(pp);
  diag_.position_pops += res.pops;
  diag_.position_rows += res.n_seeds;
  if (res.status == SolveStatus::budget_exhausted) ++diag_.n_warnings;
  if (corrector_.moved().empty()) return pen;
  pen = 0.0;
  for (double g : end_gap_) pen = std::max(pen, -g);
  return pen;
}

void GrainSystem::integrate(double h) {
  const Index n = grains_.size();
  parallel_for(n, 2048, [&](Index i) {
    grains_.x[i] += h * grains_.v[i];
    grains_.q[i] = advance_orientation(grains_.q[i], grains_.w[i], h);
  });
  if (corrects_positions())
    for (Index i : corrector_.moved()) grains_.x[i] += corrector_.displacement(i);
}

std::vector<ContactRecord> GrainSystem::contact_network() const {
  if (has_clusters() && cluster_) return cluster_->contact_network(grains_, h_prev_);
  std::vector<ContactRecord> out;
  const double inv_h = h_prev_ > 0 ? 1.0 / h_prev_ : 0.0;
  for (std::size_t r = 0; r < rows_.size(); ++r) {
    const ContactRow& c = rows_[r];
    double pn = c.P.dot(c.n);
    if (pn <= 0.0) continue;
    ContactRecord rec;
    rec.id_a = grains_.id[c.a];
    rec.id_b = c.b >= 0 ? grains_.id[c.b] : -1;
    rec.group = refs_[r].group;
    rec.normal = c.n;
    rec.point = grains_.x[c.a] - c.ra * c.n;  // mid-gap / obstacle point
    rec.normal_force = pn * inv_h;
    rec.force = c.P * inv_h;
    out.push_back(rec);
  }
  return out;
}

}  // namespace sortflow::nscd
