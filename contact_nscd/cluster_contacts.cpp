#include "contact_nscd/cluster_contacts.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "contact_nscd/general_local_solve.h"

namespace sortflow::nscd {

namespace {

Mat3 cross_matrix(const Vec3& r) {
  Mat3 m;
  m << 0.0, -r.z(), r.y(), r.z(), 0.0, -r.x(), -r.y(), r.x(), 0.0;
  return m;
}

void apply(const GeneralRow& c, const Vec3& dP, const Vec3& dM, GeneralBody* bodies) {
  GeneralBody& A = bodies[c.a];
  A.v += A.im * dP;
  A.w += A.inv_inertia * (c.ra.cross(dP) + dM);
  if (c.b >= 0) {
    GeneralBody& B = bodies[c.b];
    B.v -= B.im * dP;
    B.w -= B.inv_inertia * (c.rb.cross(dP) + dM);
  }
}

/// The local solve of row c at the current velocities; returns the new impulse in the contact
/// frame, the old one and (if not null) the free normal velocity U_f,n.
/// (The separating and sticking cases inline: a call only for a sliding row.)
LocalSolution3 local_solve(const GeneralRow& c, const GeneralBody* bodies, Vec3& p_old_local,
                           double* uf_n = nullptr) {
  const Vec3 u = c.frame * general_relative_velocity(c, bodies);
  p_old_local = c.frame * c.P;
  const Vec3 u_free = u - c.W * p_old_local;
  if (uf_n) *uf_n = u_free.x();
  LocalSolution3 sol;
  if (separate_or_stick(u_free, c.u_target, c.mu, c.W_inv, sol)) return sol;
  LocalProblem3 lp;
  lp.W = c.W;
  lp.w_inv = &c.W_inv;
  lp.u_free = u_free;
  lp.u_target = c.u_target;
  lp.mu = c.mu;
  return solve_local_contact(lp);
}

/// The velocity change (m/s) of a local change dP_local: max(|dU_n|, |dU_t|).
double change_of(const GeneralRow& c, const Vec3& dp_local) {
  const Vec3 du = c.W * dp_local;
  return std::max(std::abs(du.x()), du.tail<2>().norm());
}

/// Rolling resistance of row c after its impulse (see the header).
Vec3 rolling_step(GeneralRow& c, const GeneralBody* bodies, double pn) {
  Vec3 wr = bodies[c.a].w;
  if (c.b >= 0) wr -= bodies[c.b].w;
  const Eigen::Vector2d wt(c.frame.row(1).dot(wr), c.frame.row(2).dot(wr));
  const Eigen::Vector2d m_old(c.frame.row(1).dot(c.M), c.frame.row(2).dot(c.M));
  Eigen::Vector2d m1 = m_old - c.inv_w_rr * wt;
  const double lim = c.mu_r_len * pn;
  const double n1 = m1.norm();
  if (n1 > lim) m1 *= n1 > 0 ? lim / n1 : 0.0;
  const Vec3 M1 = m1.x() * c.frame.row(1).transpose() + m1.y() * c.frame.row(2).transpose();
  const Vec3 dM = M1 - c.M;
  c.M = M1;
  return dM;
}

}  // namespace

Mat3 general_delassus(const GeneralBody& a, const GeneralBody* b, const Vec3& ra, const Vec3& rb) {
  const Mat3 xa = cross_matrix(ra);
  Mat3 W = a.im * Mat3::Identity() - xa * a.inv_inertia * xa;
  if (b) {
    const Mat3 xb = cross_matrix(rb);
    W += b->im * Mat3::Identity() - xb * b->inv_inertia * xb;
  }
  return 0.5 * (W + W.transpose());
}

Mat3 contact_frame(const Vec3& n) {
  const Vec3 helper = std::abs(n.x()) < 0.6 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 t1 = (helper - helper.dot(n) * n).normalized();
  const Vec3 t2 = n.cross(t1);
  Mat3 f;
  f.row(0) = n.transpose();
  f.row(1) = t1.transpose();
  f.row(2) = t2.transpose();
  return f;
}

void set_block(GeneralRow& c, const GeneralBody& a, const GeneralBody* b) {
  c.frame = contact_frame(c.n);
  c.has_block = true;
  const Mat3& F = c.frame;
  Mat3 W = Mat3::Zero();
  // one body's A I⁻¹ Aᵀ (A's rows f_k × r), the upper triangle
  auto add_body = [&](const GeneralBody& body, const Vec3& r) {
    Mat3 A;
    for (int k = 0; k < 3; ++k) A.row(k) = F.row(k).cross(r.transpose());
    const Mat3 T = A * body.inv_inertia;
    for (int i = 0; i < 3; ++i)
      for (int j = i; j < 3; ++j) W(i, j) += T.row(i).dot(A.row(j));
  };
  add_body(a, c.ra);
  double im = a.im;
  if (b) {
    add_body(*b, c.rb);
    im += b->im;
  }
  for (int i = 0; i < 3; ++i) {
    W(i, i) += im;
    for (int j = 0; j < i; ++j) W(i, j) = W(j, i);
  }
  c.W = W;
  // the inverse by cofactors (W symmetric positive definite: det > 0)
  Mat3 adj;
  adj(0, 0) = W(1, 1) * W(2, 2) - W(1, 2) * W(1, 2);
  adj(0, 1) = W(0, 2) * W(1, 2) - W(0, 1) * W(2, 2);
  adj(0, 2) = W(0, 1) * W(1, 2) - W(0, 2) * W(1, 1);
  adj(1, 1) = W(0, 0) * W(2, 2) - W(0, 2) * W(0, 2);
  adj(1, 2) = W(0, 1) * W(0, 2) - W(0, 0) * W(1, 2);
  adj(2, 2) = W(0, 0) * W(1, 1) - W(0, 1) * W(0, 1);
  adj(1, 0) = adj(0, 1);
  adj(2, 0) = adj(0, 2);
  adj(2, 1) = adj(1, 2);
  const double det = W(0, 0) * adj(0, 0) + W(0, 1) * adj(1, 0) + W(0, 2) * adj(2, 0);
  c.W_inv = adj / det;
}

void build_general_adjacency(std::span<const GeneralRow> rows, Index n_bodies,
                             std::vector<Index>& offsets, std::vector<Index>& body_rows) {
  const Index n_rows = static_cast<Index>(rows.size());
  offsets.assign(n_bodies + 1, 0);
  for (const GeneralRow& c : rows) {
    ++offsets[c.a + 1];
    if (c.b >= 0) ++offsets[c.b + 1];
  }
  for (Index i = 0; i < n_bodies; ++i) offsets[i + 1] += offsets[i];
  body_rows.resize(offsets[n_bodies]);
  std::vector<Index> fill(offsets.begin(), offsets.end() - 1);
  for (Index r = 0; r < n_rows; ++r) {
    body_rows[fill[rows[r].a]++] = r;
    if (rows[r].b >= 0) body_rows[fill[rows[r].b]++] = r;
  }
}

namespace {

/// The fraction of an allowance the check's bound uses (room for the rounding of the sums).
constexpr double kShrink = 1.0 - 1e-6;
/// GeneralCheckRow::skip_until of an inactive row.
constexpr double kInactive = std::numeric_limits<double>::infinity();

/// What a pop or a check found: the velocity change (m/s; -1: none, an open row without
/// impulse) and the growth of the row's drift bound its violation stays within the tolerance
/// for (m/s, see the header).
struct RowVerdict {
  double change;
  double allowance;
};

/// The allowance of a local solution of row c (see the header): `slack` is what the
/// tolerance leaves above the violation, uf_n - u* the free normal velocity's margin.
double allowance_of(const GeneralRow& c, const GeneralBody* bodies, const LocalSolution3& sol,
                    double uf_n, double slack) {
  if (sol.regime == LocalRegime::separating) return uf_n - c.u_target;
  if (sol.regime == LocalRegime::sliding) return 0.0;
  double lambda = bodies[c.a].im;
  if (c.b >= 0) lambda += bodies[c.b].im;
  const double cone = c.mu * sol.P.x() - std::sqrt(sol.P.y() * sol.P.y() + sol.P.z() * sol.P.z());
  return std::max(0.0, std::min({lambda * cone / (1.0 + c.mu), c.u_target - uf_n, slack}));
}

/// The FIFO queue of the general rows and the check's drift book over the work arrays.
struct GeneralQueue {
  const GeneralProblem& p;
  GeneralWork& w;
  const Index* offsets;
  const Index* body_rows;
  GeneralDrift* drift;
  GeneralCheckRow* check;
  char* queued;
  const double du_tol;
  const bool friction;  ///< the check evaluates the Coulomb law (rows without rolling)

  GeneralQueue(const GeneralProblem& p_, GeneralWork& w_)
      : p(p_), w(w_), du_tol(p_.tol / p_.h), friction(p_.check_friction) {
    const Index n_rows = static_cast<Index>(p.rows.size());
    const Index n_bodies = static_cast<Index>(p.bodies.size());
    if (p.body_offsets.empty() && n_rows > 0) {
      build_general_adjacency(p.rows, n_bodies, w.offsets, w.body_rows);
      offsets = w.offsets.data();
      body_rows = w.body_rows.data();
    } else {
      offsets = p.body_offsets.data();
      body_rows = p.body_rows.data();
    }
    w.drift.assign(n_bodies, GeneralDrift{});
    w.check.resize(n_rows);  // (set by the warm start)
    w.queued.assign(n_rows, 1);
    w.queue.reset(n_rows + 1);
    for (Index r = 0; r < n_rows; ++r) w.queue.push(r);
    drift = w.drift.data();
    check = w.check.data();
    queued = w.queued.data();
  }
  void push(Index r) {
    queued[r] = 1;
    w.queue.push(r);
  }
  /// Every other row sharing a body with row r, unless already queued.
  void push_neighbours(Index r) {
    const GeneralRow& c = p.rows[r];
    for (Index body : {c.a, c.b}) {
      if (body < 0) continue;
      for (Index k = offsets[body]; k < offsets[body + 1]; ++k) {
        const Index s = body_rows[k];
        if (s != r && !queued[s]) push(s);
      }
    }
  }
  /// Row s's drift bound D_s (m/s).
  double bound(const GeneralCheckRow& s) const {
    double d = drift[s.a].v + s.lever_a * drift[s.a].w;
    if (s.b >= 0) d += drift[s.b].v + s.lever_b * drift[s.b].w;
    return d;
  }
  /// Body changes dv, dw of row c's bodies (a: +, b: -) added to the drift.
  void add_drift(const GeneralRow& c, double dv_a, double dw_a, double dv_b, double dw_b) {
    drift[c.a].v += dv_a;
    drift[c.a].w += dw_a;
    if (c.b >= 0) {
      drift[c.b].v += dv_b;
      drift[c.b].w += dw_b;
    }
  }
  /// Row r is known to stay within the tolerance while its bound grows by `allowance`.
  void stamp(Index r, double allowance) {
    check[r].skip_until = bound(check[r]) + kShrink * allowance;
  }
};

/// Apply dP (world) and dM to the bodies of row c; the changes' sizes |dv_a|, |dw_a|, |dv_b|,
/// |dw_b| into dv_dw (when not null).
void apply_sized(const GeneralRow& c, const Vec3& dP, const Vec3& dM, GeneralBody* bodies,
                 double* dv_dw) {
  GeneralBody& A = bodies[c.a];
  const Vec3 dwa = A.inv_inertia * (c.ra.cross(dP) + dM);
  A.v += A.im * dP;
  A.w += dwa;
  double dvb = 0.0, dwb = 0.0;
  if (c.b >= 0) {
    GeneralBody& B = bodies[c.b];
    const Vec3 dwb_v = B.inv_inertia * (c.rb.cross(dP) + dM);
    B.v -= B.im * dP;
    B.w -= dwb_v;
    if (dv_dw) {
      dvb = B.im * dP.norm();
      dwb = dwb_v.norm();
    }
  }
  if (dv_dw) {
    dv_dw[0] = A.im * dP.norm();
    dv_dw[1] = dwa.norm();
    dv_dw[2] = dvb;
    dv_dw[3] = dwb;
  }
}

/// The warm start (the rows' P and M applied to the bodies; most open rows have none), and the
/// check rows: bodies, levers' lengths (rounded up), inactive rows marked.
void warm_start(GeneralQueue& q) {
  constexpr double up = 1.0 + 1e-6;
  GeneralBody* bodies = q.p.bodies.data();
  const Index n_rows = static_cast<Index>(q.p.rows.size());
  for (Index r = 0; r < n_rows; ++r) {
    const GeneralRow& c = q.p.rows[r];
    q.check[r] = GeneralCheckRow{c.a, c.b, static_cast<float>(up * c.ra.norm()),
                                 static_cast<float>(up * c.rb.norm()),
                                 c.valid ? 0.0 : kInactive};
    if (c.rolling)
      apply(c, c.P, c.M, bodies);
    else if (!c.P.isZero(0.0))
      apply(c, c.P, Vec3::Zero(), bodies);
  }
}

/// The normal law's verdict on row c at normal relative velocity un: the violation and its
/// allowance (it grows by at most |dU_n|).
RowVerdict normal_verdict(const GeneralQueue& q, const GeneralRow& c, double un) {
  const double d = c.u_target - un;
  const bool pressing = c.P.dot(c.normal()) > 0;
  return {d > 0 ? d : (pressing ? -d : 0.0), q.du_tol - (pressing ? std::abs(d) : d)};
}

/// One pop: the exact local solve of row r, then its rolling torque with the updated spins;
/// returns the velocity change it made (m/s), -1 when nothing changed (an open row), and
/// stamps the row in the drift book.
double pop_general_row(GeneralQueue& q, Index r, double du_requeue, long* inexact) {
  GeneralRow& c = q.p.rows[r];
  GeneralBody* bodies = q.p.bodies.data();
  const bool coulomb = q.friction && !c.rolling;
  const double un = general_relative_velocity(c, bodies).dot(c.normal());
  if (c.P.isZero(0.0) && (!c.rolling || c.M.isZero(0.0)) && un >= c.u_target) {
    q.stamp(r, un - c.u_target + (coulomb ? 0.0 : q.du_tol));
    return -1.0;
  }
  ensure_block(c, bodies);
  Vec3 p_old;
  double uf_n;
  const LocalSolution3 sol = local_solve(c, bodies, p_old, &uf_n);
  if (!sol.exact && inexact) ++*inexact;
  const Vec3 dp_local = sol.P - p_old;
  const Vec3 dP = c.frame.transpose() * dp_local;
  c.P += dP;
  double change = change_of(c, dp_local);
  double sizes[4];
  apply_sized(c, dP, Vec3::Zero(), bodies, sizes);
  if (change <= du_requeue) q.add_drift(c, sizes[0], sizes[1], sizes[2], sizes[3]);
  if (coulomb) {
    q.stamp(r, allowance_of(c, bodies, sol, uf_n, q.du_tol));
  } else {
    const double un1 = general_relative_velocity(c, bodies).dot(c.normal());
    q.stamp(r, normal_verdict(q, c, un1).allowance);
  }
  if (c.rolling) {
    const Vec3 dM = rolling_step(c, bodies, std::max(0.0, sol.P.x()));
    apply_sized(c, Vec3::Zero(), dM, bodies, sizes);
    q.add_drift(c, 0.0, sizes[1], 0.0, sizes[3]);  // the row's own spins too (after its stamp)
    // the rolling spin change (I_a^-1 + I_b^-1) dM times R*: a velocity
    Mat3 wrr = bodies[c.a].inv_inertia;
    if (c.b >= 0) wrr += bodies[c.b].inv_inertia;
    change = std::max(change, (wrr * dM).norm() * c.r_star);
  }
  return change;
}

/// The check pass's verdict on row c (m/s): the change its local solve would make (with
/// check_friction, no rolling), else the normal law's violation; with its allowance.
RowVerdict general_violation(const GeneralQueue& q, GeneralRow& c) {
  const GeneralBody* bodies = q.p.bodies.data();
  const double un = general_relative_velocity(c, bodies).dot(c.normal());
  if (!(q.friction && !c.rolling)) return normal_verdict(q, c, un);
  if (c.P.isZero(0.0) && un >= c.u_target) return {0.0, un - c.u_target};
  ensure_block(c, bodies);
  Vec3 p_old;
  double uf_n;
  const LocalSolution3 sol = local_solve(c, bodies, p_old, &uf_n);
  const double v = change_of(c, sol.P - p_old);
  return {v, allowance_of(c, bodies, sol, uf_n, q.du_tol - v)};
}

/// The check pass: queue the rows whose local solve would still change U by more than tol/h,
/// evaluating those whose drift bound passed their stamp (all with full_check).
void check_pass(GeneralQueue& q, SolveResult& res) {
  const Index n_rows = static_cast<Index>(q.p.rows.size());
  for (Index r = 0; r < n_rows; ++r) {
    if (q.check[r].skip_until == kInactive || q.queued[r]) continue;
    const double d = q.bound(q.check[r]);
    if (!q.p.full_check && d <= q.check[r].skip_until) continue;
    ++res.checked;
    const RowVerdict v = general_violation(q, q.p.rows[r]);
    if (v.change > q.du_tol)
      q.push(r);
    else
      q.check[r].skip_until = d + kShrink * v.allowance;
  }
}

}  // namespace

SolveResult solve_general_queue(const GeneralProblem& p, GeneralWork& work, long* inexact) {
  SolveResult res;
  const Index n_rows = static_cast<Index>(p.rows.size());
  GeneralQueue q(p, work);
  warm_start(q);
  const double du_requeue = p.requeue * p.tol / p.h;
  const long budget = static_cast<long>(p.max_pops_per_contact * std::max<Index>(n_rows, 1));
  for (;;) {
    while (!work.queue.empty()) {
      if (res.pops >= budget) {
        res.status = SolveStatus::budget_exhausted;
        return res;
      }
      const Index r = work.queue.pop();
      ++res.pops;
      if (!p.rows[r].valid) {
        q.queued[r] = 0;
        continue;
      }
      const double change = pop_general_row(q, r, du_requeue, inexact);
      if (change > du_requeue) q.push_neighbours(r);
      q.queued[r] = 0;
      if (change >= 0.0) res.last_change = change * p.h;
    }
    ++res.sweeps;
    check_pass(q, res);
    if (work.queue.empty()) break;
  }
  return res;
}

SolveResult solve_general_queue(const GeneralProblem& p, long* inexact) {
  GeneralWork work;
  return solve_general_queue(p, work, inexact);
}

}  // namespace sortflow::nscd
