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
  double vm = 0.0;
  for (Index i = 0; i < g.size(); ++i)
    vm = std::max(
        vm, g.v[i].norm() + g.w[i].norm() * g.radius[i] + g.force[i].norm() * g.inv_mass[i] * dt);
  return vm;
}

int ClusterStepper::n_substeps_for(double dt, const Grains& g,
                                   const std::vector<ClusterShape>& shapes, const NscdSettings& s) {
  double r_min = 1e300;
  for (Index i = 0; i < g.size(); ++i) {
    if (g.shape[i] < 0) {
      r_min = std::min(r_min, g.radius[i]);
    } else {
      const auto& radii = shapes[g.shape[i]].radii;
      r_min = std::min(r_min, *std::min_element(radii.begin(), radii.end()));
    }
  }
  const int n = std::max(s.n_min, 1);
  if (g.size() == 0) return n;
  const double k = std::ceil(s.sub_step_factor * v_max(g, dt) * dt / r_min);
  return std::max(n, static_cast<int>(std::min(k, 1e6)));
}

void ClusterStepper::step(double dt, ClusterWorld& w) {
  StepDiagnostics& d = w.diag;
  d = StepDiagnostics{};
  d.group_force.assign(w.obstacles.n_groups(), Vec3::Zero());
  const long builds0 = detection_.n_builds();
  const int n_sub = n_substeps_for(dt, w.grains, w.shapes, w.settings);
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
  for (Index i = 0; i < g.size(); ++i) {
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

void ClusterStepper::rebuild(ClusterWorld& w) {
  const Grains& g = w.grains;
  // the old rows' keys, for the warm start (ids, so that insertion and removal keep it)
  // (row_keys_: computed at the build, when the rows' grain indices were current)
  std::vector<std::pair<Key, Index>> old_keys(rows_.size());
  for (std::size_t r = 0; r < rows_.size(); ++r)
    old_keys[r] = {row_keys_[r], static_cast<Index>(r)};
  old_rows_.swap(rows_);
  row_keys_.clear();
  std::sort(old_keys.begin(), old_keys.end());
  detection_.build(members_, w.obstacles, alert_, false, candidates_);
  rows_.clear();
  rows_.reserve(candidates_.size());
  for (const Candidate& c : candidates_) {
    GeneralRow row;
    row.a = member_body_[c.a];
    row.ka = member_index_[c.a];
    row.kind = c.kind;
    row.prim = c.prim;
    if (c.kind == ContactKind::grain) {
      row.b = member_body_[c.b];
      if (row.b == row.a) continue;  // members of one body
      row.kb = member_index_[c.b];
    } else {
      row.b = -1;
      row.group = c.kind == ContactKind::plane      ? w.obstacles.planes()[c.prim].group
                  : c.kind == ContactKind::triangle ? w.obstacles.triangles()[c.prim].group
                                                    : w.obstacles.segments()[c.prim].group;
    }
    const Key k = key_of(row, g);
    auto it = std::lower_bound(old_keys.begin(), old_keys.end(), std::make_pair(k, Index(-1)));
    if (it != old_keys.end() && it->first == k) {
      row.P = old_rows_[it->second].P;
      row.M = old_rows_[it->second].M;
    }
    rows_.push_back(row);
    row_keys_.push_back(k);
  }
}

void ClusterStepper::substep(ClusterWorld& w, double h, double tol, int depth) {
  StepDiagnostics& d = w.diag;
  Grains& g = w.grains;
  const double t0 = now();
  w.obstacles.update(w.t);
  const bool changed = g.revision() != revision_seen_;
  if (changed) make_members(g, w.shapes);
  place_members(g, w.shapes);
  double r_min = members_.min_radius();
  alert_ = w.settings.alert > 0 ? w.settings.alert : 0.25 * r_min;
  if (changed || detection_.needs_rebuild(members_, w.obstacles, alert_, h, v_max(g, h))) {
    rebuild(w);
    revision_seen_ = g.revision();
  }
  const double t1 = now();
  d.time_detection += t1 - t0;
  const bool can_split = depth < w.settings.max_splits;
  if (can_split) {
    p_save_.resize(rows_.size());
    m_save_.resize(rows_.size());
    for (std::size_t r = 0; r < rows_.size(); ++r) {
      p_save_[r] = rows_[r].P;
      m_save_[r] = rows_[r].M;
    }
  }
  free_velocity(w, h);
  update_rows(w, h, tol);
  const double t2 = now();
  d.time_rows += t2 - t1;
  GeneralProblem p;
  p.rows = rows_;
  p.bodies = bodies_;
  p.h = h;
  p.tol = (1.0 - w.settings.slop) * tol;
  p.max_pops_per_contact = w.settings.max_pops_per_contact;
  p.requeue = w.settings.requeue;
  p.check_friction = w.settings.check_friction;
  const double c2 = thread_cpu_now();
  const SolveResult res = solve_general_queue(p);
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

void ClusterStepper::free_velocity(ClusterWorld& w, double h) {
  const Grains& g = w.grains;
  const Index n = g.size();
  bodies_.resize(n);
  free_.resize(n);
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

void ClusterStepper::update_rows(ClusterWorld& w, double h, double tol) {
  const Grains& g = w.grains;
  const Obstacles& obs = w.obstacles;
  const double scale = w.h_prev > 0 ? h / w.h_prev : 1.0;
  const double slop = w.settings.slop * tol;
  for (GeneralRow& c : rows_) {
    const Index ma = member_start_[c.a] + c.ka;
    const Vec3 xa = members_.x[ma];
    const double rad_a = members_.radius[ma];
    double rad_b = 0.0, gap;
    Vec3 n;
    int mat_b;
    c.valid = true;
    if (c.b >= 0) {
      const Index mb = member_start_[c.b] + c.kb;
      rad_b = members_.radius[mb];
      const Vec3 dx = xa - members_.x[mb];
      const double dist = dx.norm();
      n = dist > 0 ? Vec3(dx / dist) : Vec3::UnitZ();
      gap = dist - rad_a - rad_b;
      c.point = xa - (rad_a + 0.5 * gap) * n;
      c.u_b.setZero();
      mat_b = g.material[c.b];
    } else {
      if (c.kind == ContactKind::plane) {
        const Plane& pl = obs.planes()[c.prim];
        n = pl.n;
        gap = (xa - pl.p).dot(pl.n) - rad_a;
        c.point = xa - (gap + rad_a) * n;
      } else {
        const ClosestPoint cp = c.kind == ContactKind::triangle
                                    ? obs.closest_on_triangle(c.prim, xa)
                                    : obs.closest_on_segment(c.prim, xa);
        c.point = cp.q;
        const Vec3 dx = xa - cp.q;
        const double dist = dx.norm();
        c.valid = cp.valid;
        const Vec3 n_in = c.kind == ContactKind::triangle ? obs.triangles()[c.prim].n_in
                                                          : obs.segments()[c.prim].n_in;
        n = dist > 1e-12 * rad_a ? Vec3(dx / dist) : n_in;
        gap = dist - rad_a;
      }
      c.u_b = obs.point_velocity(c.group, c.point, n, h);
      mat_b = obs.group(c.group).material;
    }
    c.gap = gap;
    c.ra = c.point - g.x[c.a];
    c.rb = c.b >= 0 ? Vec3(c.point - g.x[c.b]) : Vec3::Zero();
    c.frame = contact_frame(n);
    const GeneralBody* B = c.b >= 0 ? &bodies_[c.b] : nullptr;
    c.W = c.frame * general_delassus(bodies_[c.a], B, c.ra, c.rb) * c.frame.transpose();
    if (!c.valid) {
      c.u_target = -1e300;
      c.mu = 0.0;
      c.P.setZero();
      c.M.setZero();
      c.mu_r_len = 0.0;
      continue;
    }
    const PairLaw& law = w.laws.law(g.material[c.a], mat_b);
    c.mu = law.mu;
    c.u_target = gap >= 0.0 ? -gap / h : std::max(0.0, -gap - slop) / h;
    if (law.e > 0.0) {
      const double un_free = general_relative_velocity(c, bodies_.data()).dot(n);
      if (gap + h * un_free <= 0.0) {
        Vec3 u0 = g.v[c.a] + g.w[c.a].cross(c.ra);
        u0 -= c.b >= 0 ? Vec3(g.v[c.b] + g.w[c.b].cross(c.rb)) : c.u_b;
        c.u_target = std::max(c.u_target, -law.e * std::min(u0.dot(n), 0.0));
      }
    }
    c.P *= scale;
    c.M *= scale;
    c.r_star = c.b >= 0 ? rad_a * rad_b / (rad_a + rad_b) : rad_a;
    c.mu_r_len = law.mu_r > 0 ? law.mu_r * c.r_star : 0.0;
    if (c.mu_r_len > 0) {
      Mat3 wrr = bodies_[c.a].inv_inertia;
      if (B) wrr += B->inv_inertia;
      const Eigen::Matrix<double, 2, 3> T = c.frame.bottomRows<2>();
      c.inv_w_rr = (T * wrr * T.transpose()).inverse();
    } else {
      c.M.setZero();
    }
  }
}

void ClusterStepper::finish_and_integrate(ClusterWorld& w, double h) {
  StepDiagnostics& d = w.diag;
  Grains& g = w.grains;
  double pen = 0.0;
  Index active = 0;
  for (const GeneralRow& c : rows_) {
    if (!c.valid) continue;
    const double un = general_relative_velocity(c, bodies_.data()).dot(c.normal());
    pen = std::max(pen, -(c.gap + h * un));
    if (c.P.dot(c.normal()) > 0.0) ++active;
    if (c.b < 0) d.group_force[c.group] -= c.P;
  }
  d.n_candidates = static_cast<Index>(rows_.size());
  d.n_contacts = active;
  d.max_interpenetration = std::max(d.max_interpenetration, pen);
  for (Index i = 0; i < g.size(); ++i) {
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
