#include "contact_nscd/cluster_stepper.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>

#include "contact_nscd/grain_system.h"

namespace sortflow::nscd {

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double thread_cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Vec3 moments_of(const Grains& g, Index i) {
  return g.inv_inertia_body[i].cwiseInverse();
}

}  // namespace

double ClusterStepper::v_max(const Grains& g, double dt) {
  const Index n = g.size();
  double vm = 0.0;
#pragma omp parallel for reduction(max : vm) schedule(static) if (n > 2048)
  for (Index i = 0; i < n; ++i)
    vm = std::max(
        vm, g.v[i].norm() + g.w[i].norm() * g.radius[i] + g.force[i].norm() * g.inv_mass[i] * dt);
  return vm;
}

int ClusterStepper::n_substeps_for(double dt, const Grains& g,
                                   const std::vector<ClusterShape>& shapes, const NscdSettings& s,
                                   double v_obstacles) {
  if (g.size() == 0) return std::max(s.n_min, 1);
  double r_min = 1e300;
  for (Index i = 0; i < g.size(); ++i) {
    if (g.shape[i] < 0) {
      r_min = std::min(r_min, g.radius[i]);
    } else {
      const auto& radii = shapes[g.shape[i]].radii;
      r_min = std::min(r_min, *std::min_element(radii.begin(), radii.end()));
    }
  }
  return substep_count(dt, std::max(v_max(g, dt), v_obstacles), r_min, s);
}

void ClusterStepper::step(double dt, ClusterWorld& w) {
  StepDiagnostics& d = w.diag;
  d = StepDiagnostics{};
  d.group_force.assign(w.obstacles.n_groups(), Vec3::Zero());
  const long builds0 = detection_.n_builds();
  const int n_sub = n_substeps_for(dt, w.grains, w.shapes, w.settings,
                                   w.obstacles.max_finite_speed(w.t, dt));
  const double h = dt / n_sub;
  for (int k = 0; k < n_sub; ++k) substep(w, h, w.settings.tol, 0);
  d.n_grains = w.grains.size();
  d.n_rebuilds = detection_.n_builds() - builds0;
  const double row_solves = std::max<double>(1.0, static_cast<double>(rows_.size()) * d.n_substeps);
  d.pops_per_contact = d.pops / row_solves;
  for (auto& f : d.group_force) f /= dt;
  if (d.n_warnings > 0) d.status = SolveStatus::budget_exhausted;
}

void ClusterStepper::make_members(const Grains& g, const std::vector<ClusterShape>& shapes) {
  members_ = Grains(3);
  member_body_.clear();
  member_index_.clear();
  member_start_.assign(g.size() + 1, 0);
  for (Index i = 0; i < g.size(); ++i) {
    const int s = g.shape[i];
    const Index n = s < 0 ? 1 : shapes[s].size();
    for (Index k = 0; k < n; ++k) {
      members_.add_with_mass(g.x[i], s < 0 ? g.radius[i] : shapes[s].radii[k], 1.0, 1.0,
                             g.material[i]);
      member_body_.push_back(i);
      member_index_.push_back(static_cast<int>(k));
    }
    member_start_[i + 1] = member_start_[i] + n;
  }
}

void ClusterStepper::place_members(const Grains& g, const std::vector<ClusterShape>& shapes) {
  const Index n = g.size();
#pragma omp parallel for schedule(static) if (n > 2048)
  for (Index i = 0; i < n; ++i) {
    const int s = g.shape[i];
    if (s < 0) {
      members_.x[member_start_[i]] = g.x[i];
      continue;
    }
    const Mat3 R = g.q[i].toRotationMatrix();
    for (Index m = member_start_[i]; m < member_start_[i + 1]; ++m)
      members_.x[m] = g.x[i] + R * shapes[s].offsets[member_index_[m]];
  }
}

ClusterStepper::Key ClusterStepper::key_of(const GeneralRow& r, const Grains& g) const {
  if (r.b >= 0) return {g.id[r.a], r.ka, g.id[r.b], r.kb};
  return {g.id[r.a], r.ka, -1 - static_cast<Index>(r.kind), r.prim};
}

void ClusterStepper::detect(ClusterWorld& w, double h) {
  Grains& g = w.grains;
  w.obstacles.update(w.t);
  const bool changed = g.revision() != revision_seen_;
  if (changed) make_members(g, w.shapes);
  place_members(g, w.shapes);
  alert_ = w.settings.alert > 0 ? w.settings.alert : 0.25 * members_.min_radius();
  if (changed || detection_.needs_rebuild(members_, w.obstacles, alert_, h, v_max(g, h))) {
    rebuild(w);
    revision_seen_ = g.revision();
  }
}

bool ClusterStepper::row_of(const Candidate& c, const Obstacles& obs, GeneralRow& row) const {
  row.a = member_body_[c.a];
  row.ka = member_index_[c.a];
  row.kind = c.kind;
  row.prim = c.prim;
  if (c.kind == ContactKind::grain) {
    row.b = member_body_[c.b];
    row.kb = member_index_[c.b];
    return row.b != row.a;  // not two members of one body
  }
  row.b = -1;
  row.group = obs.group_of(c.kind, c.prim);
  return true;
}

Index ClusterStepper::old_row_of(Index r, bool same_grains) const {
  if (!same_grains) {
    const Key& k = row_keys_[r];
    auto it = std::lower_bound(sorted_old_.begin(), sorted_old_.end(), std::make_pair(k, Index(-1)));
    return it != sorted_old_.end() && it->first == k ? it->second : -1;
  }
  const GeneralRow& row = rows_[r];
  if (row.a + 1 >= static_cast<Index>(old_offsets_.size())) return -1;
  for (Index k = old_offsets_[row.a]; k < old_offsets_[row.a + 1]; ++k) {
    const Index o = old_body_rows_[k];
    const GeneralRow& old = old_rows_[o];
    if (old.a == row.a && old.ka == row.ka && old.b == row.b && old.kind == row.kind &&
        (row.b >= 0 ? old.kb == row.kb : old.prim == row.prim))
      return o;
  }
  return -1;
}

void ClusterStepper::rebuild(ClusterWorld& w) {
  const Grains& g = w.grains;
  // the old rows, keys and adjacency for the warm start: with the grains unchanged since the
  // last build (same indices: this path never permutes them) a new row finds its old row among
  // the old rows of its body a; otherwise by grain ids in the sorted old keys (row_keys_:
  // computed at the build, when the rows' grain indices were current)
  const bool same_grains = g.revision() == revision_seen_;
  old_rows_.swap(rows_);
  old_keys_.swap(row_keys_);
  old_offsets_.swap(offsets_);
  old_body_rows_.swap(body_rows_);
  if (!same_grains) {
    sorted_old_.resize(old_keys_.size());
    for (std::size_t r = 0; r < old_keys_.size(); ++r)
      sorted_old_[r] = {old_keys_[r], static_cast<Index>(r)};
    std::sort(sorted_old_.begin(), sorted_old_.end());
  }
  detection_.build(members_, w.obstacles, alert_, false, candidates_);
  rows_.clear();
  row_keys_.clear();
  obstacle_rows_.clear();
  for (const Candidate& c : candidates_) {
    GeneralRow row;
    if (!row_of(c, w.obstacles, row)) continue;
    if (row.b < 0) obstacle_rows_.push_back(static_cast<Index>(rows_.size()));
    rows_.push_back(row);
    row_keys_.push_back(key_of(row, g));
  }
  const Index n_rows = static_cast<Index>(rows_.size());
#pragma omp parallel for schedule(static) if (n_rows > 4096)
  for (Index r = 0; r < n_rows; ++r) {
    const Index o = old_row_of(r, same_grains);
    if (o >= 0) {
      rows_[r].P = old_rows_[o].P;
      rows_[r].M = old_rows_[o].M;
    }
  }
  build_general_adjacency(rows_, g.size(), offsets_, body_rows_);
}

void ClusterStepper::substep(ClusterWorld& w, double h, double tol, int depth) {
  StepDiagnostics& d = w.diag;
  const double t0 = now();
  detect(w, h);
  const double t1 = now();
  d.time_detection += t1 - t0;
  const bool can_split = depth < w.settings.max_splits;
  free_velocity(w, h);
  update_rows(w, h, tol, can_split);  // saves p_save_, m_save_ when can_split
  const double t2 = now();
  d.time_rows += t2 - t1;
  const double c2 = thread_cpu_now();
  const SolveResult res = solve(w, h, tol);
  d.cpu_time_solve += thread_cpu_now() - c2;
  const double t3 = now();
  d.time_solve += t3 - t2;
  d.pops += res.pops;
  d.sweeps += res.sweeps;
  d.checked += res.checked;
  if (res.status == SolveStatus::budget_exhausted && can_split) {
    ++d.n_splits;
    for (std::size_t r = 0; r < rows_.size(); ++r) {
      rows_[r].P = p_save_[r];
      rows_[r].M = m_save_[r];
    }
    substep(w, 0.5 * h, 0.5 * tol, depth + 1);
    substep(w, 0.5 * h, 0.5 * tol, depth + 1);
    return;
  }
  if (res.status == SolveStatus::budget_exhausted) ++d.n_warnings;
  finish_and_integrate(w, h);
  d.time_integrate += now() - t3;
  w.h_prev = h;
  w.t += h;
  ++d.n_substeps;
}

SolveResult ClusterStepper::solve(const ClusterWorld& w, double h, double tol) {
  GeneralProblem p;
  p.rows = rows_;
  p.bodies = bodies_;
  p.body_offsets = offsets_;
  p.body_rows = body_rows_;
  p.h = h;
  p.tol = (1.0 - w.settings.slop) * tol;
  p.max_pops_per_contact = w.settings.max_pops_per_contact;
  p.requeue = w.settings.requeue;
  p.check_friction = w.settings.check_friction;
  return solve_general_queue(p, work_);
}

void ClusterStepper::free_velocity(ClusterWorld& w, double h) {
  const Grains& g = w.grains;
  const Index n = g.size();
  bodies_.resize(n);
  free_.resize(n);
#pragma omp parallel for schedule(static) if (n > 2048)
  for (Index i = 0; i < n; ++i) {
    GeneralBody& b = bodies_[i];
    b.im = g.inv_mass[i];
    b.v = g.v[i] + h * g.inv_mass[i] * g.force[i];
    if (g.shape[i] < 0) {
      b.inv_inertia = g.inv_inertia[i] * Mat3::Identity();
      b.w = g.w[i] + h * g.inv_inertia[i] * g.torque[i];
    } else {
      b.inv_inertia = world_inverse_inertia(g.q[i], g.inv_inertia_body[i]);
      free_[i] = free_rotation(g.q[i], g.w[i], g.torque[i], moments_of(g, i), h);
      b.w = free_[i].omega;
    }
  }
}

int ClusterStepper::row_geometry(GeneralRow& c, const ClusterWorld& w, double h) const {
  const Grains& g = w.grains;
  const Obstacles& obs = w.obstacles;
  const Index ma = member_start_[c.a] + c.ka;
  const Vec3 xa = members_.x[ma];
  const double rad_a = members_.radius[ma];
  Vec3 n;
  c.valid = true;
  if (c.b >= 0) {
    const Index mb = member_start_[c.b] + c.kb;
    const double rad_b = members_.radius[mb];
    const Vec3 dx = xa - members_.x[mb];
    const double dist = dx.norm();
    n = dist > 0 ? Vec3(dx / dist) : Vec3::UnitZ();
    c.gap = dist - rad_a - rad_b;
    c.point = xa - (rad_a + 0.5 * c.gap) * n;
    c.u_b.setZero();
    c.r_star = rad_a * rad_b / (rad_a + rad_b);
  } else {
    const ObstacleContact oc = obs.contact(c.kind, c.prim, xa, rad_a);
    n = oc.n;
    c.gap = oc.gap;
    c.point = oc.q;
    c.valid = oc.valid;
    c.u_b = obs.point_velocity(c.group, c.point, n, h);
    c.r_star = rad_a;
  }
  c.ra = c.point - g.x[c.a];
  c.rb = c.b >= 0 ? Vec3(c.point - g.x[c.b]) : Vec3::Zero();
  c.n = n;
  c.has_block = false;
  return c.b >= 0 ? g.material[c.b] : obs.group(c.group).material;
}

void ClusterStepper::set_law_terms(GeneralRow& c, const PairLaw& law, const Grains& g,
                                   const RowUpdate& u) const {
  c.mu = law.mu;
  c.u_target = c.gap >= 0.0 ? -c.gap / u.h : std::max(0.0, -c.gap - u.slop) / u.h;
  if (law.e > 0.0) {
    const Vec3 n = c.normal();
    const double un_free = general_relative_velocity(c, bodies_.data()).dot(n);
    if (c.gap + u.h * un_free <= 0.0) {
      Vec3 u0 = g.v[c.a] + g.w[c.a].cross(c.ra);
      u0 -= c.b >= 0 ? Vec3(g.v[c.b] + g.w[c.b].cross(c.rb)) : c.u_b;
      c.u_target = std::max(c.u_target, -law.e * std::min(u0.dot(n), 0.0));
    }
  }
  c.P *= u.scale;
  c.M *= u.scale;
  c.mu_r_len = law.mu_r > 0 ? law.mu_r * c.r_star : 0.0;
  c.rolling = c.mu_r_len > 0;
  if (c.rolling) {
    ensure_block(c, bodies_.data());
    Mat3 wrr = bodies_[c.a].inv_inertia;
    if (c.b >= 0) wrr += bodies_[c.b].inv_inertia;
    const Eigen::Matrix<double, 2, 3> T = c.frame.bottomRows<2>();
    c.inv_w_rr = (T * wrr * T.transpose()).inverse();
  } else {
    c.M.setZero();
  }
}

void ClusterStepper::update_rows(ClusterWorld& w, double h, double tol, bool save) {
  const Grains& g = w.grains;
  const RowUpdate u{h, w.h_prev > 0 ? h / w.h_prev : 1.0, w.settings.slop * tol};
  const Index n_rows = static_cast<Index>(rows_.size());
  if (save) {  // the previous impulses, before they are rescaled
    p_save_.resize(n_rows);
    m_save_.resize(n_rows);
  }
#pragma omp parallel for schedule(static) if (n_rows > 2048)
  for (Index r = 0; r < n_rows; ++r) {
    GeneralRow& c = rows_[r];
    if (save) {
      p_save_[r] = c.P;
      m_save_[r] = c.M;
    }
    const int mat_b = row_geometry(c, w, h);
    if (!c.valid) {  // never popped nor checked
      c.u_target = -1e300;
      c.mu = 0.0;
      c.P.setZero();
      c.M.setZero();
      c.mu_r_len = 0.0;
      c.rolling = false;
      continue;
    }
    set_law_terms(c, w.laws.law(g.material[c.a], mat_b), g, u);
    // the block now for a row that may press (an impulse to start from, or closed by the free
    // motion), else when the solve first needs it (most open rows never do)
    if (!c.P.isZero(0.0) || c.rolling ||
        general_relative_velocity(c, bodies_.data()).dot(c.n) < c.u_target)
      ensure_block(c, bodies_.data());
  }
}

void ClusterStepper::finish_and_integrate(ClusterWorld& w, double h) {
  StepDiagnostics& d = w.diag;
  Grains& g = w.grains;
  double pen = 0.0;
  Index active = 0;
  const Index n_rows = static_cast<Index>(rows_.size());
#pragma omp parallel for reduction(max : pen) reduction(+ : active) schedule(static) if (n_rows > 2048)
  for (Index r = 0; r < n_rows; ++r) {
    const GeneralRow& c = rows_[r];
    if (!c.valid) continue;
    const double un = general_relative_velocity(c, bodies_.data()).dot(c.normal());
    pen = std::max(pen, -(c.gap + h * un));
    if (c.P.dot(c.normal()) > 0.0) ++active;
  }
  for (Index r : obstacle_rows_)
    if (rows_[r].valid) d.group_force[rows_[r].group] -= rows_[r].P;
  d.n_candidates = n_rows;
  d.n_contacts = active;
  d.max_interpenetration = std::max(d.max_interpenetration, pen);
  const Index n = g.size();
#pragma omp parallel for schedule(static) if (n > 2048)
  for (Index i = 0; i < n; ++i) {
    const GeneralBody& b = bodies_[i];
    g.v[i] = b.v;
    g.x[i] += h * b.v;
    const Eigen::Quaterniond q1 = advance_orientation(g.q[i], b.w, h);
    g.w[i] =
        g.shape[i] < 0 ? b.w : end_angular_velocity(free_[i], b.w, g.q[i], q1, moments_of(g, i));
    g.q[i] = q1;
  }
}

std::vector<ContactRecord> ClusterStepper::contact_network(const Grains& g, double h_prev) const {
  std::vector<ContactRecord> out;
  const double inv_h = h_prev > 0 ? 1.0 / h_prev : 0.0;
  for (const GeneralRow& c : rows_) {
    const double pn = c.P.dot(c.normal());
    if (pn <= 0.0) continue;
    ContactRecord rec;
    rec.id_a = g.id[c.a];
    rec.id_b = c.b >= 0 ? g.id[c.b] : -1;
    rec.group = c.group;
    rec.normal = c.normal();
    rec.point = c.point;
    rec.normal_force = pn * inv_h;
    rec.force = c.P * inv_h;
    out.push_back(rec);
  }
  return out;
}

}  // namespace sortflow::nscd
