#include "contact_nscd/cluster_contacts.h"

#include <algorithm>
#include <cmath>
#include <deque>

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
/// frame and the old one.
LocalSolution3 local_solve(const GeneralRow& c, const GeneralBody* bodies, Vec3& p_old_local) {
  const Vec3 u = c.frame * general_relative_velocity(c, bodies);
  p_old_local = c.frame * c.P;
  LocalProblem3 lp;
  lp.W = c.W;
  lp.u_free = u - c.W * p_old_local;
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

namespace {

/// The FIFO queue of the general rows with the body -> rows adjacency (CSR) for requeueing.
struct GeneralQueue {
  std::vector<Index> offsets, body_rows;
  std::deque<Index> queue;
  std::vector<char> queued;

  explicit GeneralQueue(const GeneralProblem& p) {
    const Index n_rows = static_cast<Index>(p.rows.size());
    const Index n_bodies = static_cast<Index>(p.bodies.size());
    offsets.assign(n_bodies + 1, 0);
    for (const GeneralRow& c : p.rows) {
      ++offsets[c.a + 1];
      if (c.b >= 0) ++offsets[c.b + 1];
    }
    for (Index i = 0; i < n_bodies; ++i) offsets[i + 1] += offsets[i];
    body_rows.resize(offsets[n_bodies]);
    std::vector<Index> fill(offsets.begin(), offsets.end() - 1);
    for (Index r = 0; r < n_rows; ++r) {
      body_rows[fill[p.rows[r].a]++] = r;
      if (p.rows[r].b >= 0) body_rows[fill[p.rows[r].b]++] = r;
    }
    queued.assign(p.rows.size(), 1);
    for (Index r = 0; r < n_rows; ++r) queue.push_back(r);
  }
  void push(Index r) {
    queued[r] = 1;
    queue.push_back(r);
  }
  /// Every other row sharing a body with row r, unless already queued.
  void push_neighbours(const GeneralProblem& p, Index r) {
    const GeneralRow& c = p.rows[r];
    for (Index body : {c.a, c.b}) {
      if (body < 0) continue;
      for (Index k = offsets[body]; k < offsets[body + 1]; ++k) {
        const Index s = body_rows[k];
        if (s != r && !queued[s]) push(s);
      }
    }
  }
};

/// One pop: the exact local solve of row c, then its rolling torque with the updated spins;
/// returns the velocity change it made (m/s), -1 when nothing changed (an open row).
double pop_general_row(GeneralRow& c, GeneralBody* bodies, long* inexact) {
  const Vec3 u = general_relative_velocity(c, bodies);
  if (c.P.isZero(0.0) && c.M.isZero(0.0) && u.dot(c.normal()) >= c.u_target) return -1.0;
  Vec3 p_old;
  const LocalSolution3 sol = local_solve(c, bodies, p_old);
  if (!sol.exact && inexact) ++*inexact;
  const Vec3 dp_local = sol.P - p_old;
  const Vec3 dP = c.frame.transpose() * dp_local;
  c.P += dP;
  apply(c, dP, Vec3::Zero(), bodies);
  double change = change_of(c, dp_local);
  if (c.mu_r_len > 0.0) {
    const Vec3 dM = rolling_step(c, bodies, std::max(0.0, sol.P.x()));
    apply(c, Vec3::Zero(), dM, bodies);
    // the rolling spin change (I_a^-1 + I_b^-1) dM times R*: a velocity
    Mat3 wrr = bodies[c.a].inv_inertia;
    if (c.b >= 0) wrr += bodies[c.b].inv_inertia;
    change = std::max(change, (wrr * dM).norm() * c.r_star);
  }
  return change;
}

/// The check pass's violation of row c (m/s): the change its local solve would make (with
/// check_friction, no rolling), else the normal law's.
double general_violation(const GeneralProblem& p, const GeneralRow& c, GeneralBody* bodies) {
  const Vec3 u = general_relative_velocity(c, bodies);
  const double un = u.dot(c.normal());
  if (c.P.isZero(0.0) && un >= c.u_target) return 0.0;
  if (p.check_friction && c.mu_r_len == 0.0) {
    Vec3 p_old;
    const LocalSolution3 sol = local_solve(c, bodies, p_old);
    return change_of(c, sol.P - p_old);
  }
  const double d = c.u_target - un;
  return d > 0 ? d : (c.P.dot(c.normal()) > 0 ? -d : 0.0);
}

}  // namespace

SolveResult solve_general_queue(const GeneralProblem& p, long* inexact) {
  SolveResult res;
  const Index n_rows = static_cast<Index>(p.rows.size());
  GeneralBody* bodies = p.bodies.data();
  GeneralQueue q(p);
  for (const GeneralRow& c : p.rows) apply(c, c.P, c.M, bodies);  // warm start
  const double du_requeue = p.requeue * p.tol / p.h;
  const double du_tol = p.tol / p.h;
  const long budget = static_cast<long>(p.max_pops_per_contact * std::max<Index>(n_rows, 1));
  for (;;) {
    while (!q.queue.empty()) {
      if (res.pops >= budget) {
        res.status = SolveStatus::budget_exhausted;
        return res;
      }
      const Index r = q.queue.front();
      q.queue.pop_front();
      q.queued[r] = 0;
      GeneralRow& c = p.rows[r];
      ++res.pops;
      if (!c.valid) continue;
      const double change = pop_general_row(c, bodies, inexact);
      if (change < 0.0) continue;
      res.last_change = change * p.h;
      if (change > du_requeue) q.push_neighbours(p, r);
    }
    // check pass: queue the rows whose local solve would still change U by more than tol/h
    ++res.sweeps;
    for (Index r = 0; r < n_rows; ++r) {
      if (!p.rows[r].valid) continue;
      ++res.checked;
      if (general_violation(p, p.rows[r], bodies) > du_tol) q.push(r);
    }
    if (q.queue.empty()) break;
  }
  return res;
}

}  // namespace sortflow::nscd
