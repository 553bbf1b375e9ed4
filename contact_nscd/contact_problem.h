// The problem the contact solvers see (a small problem struct, not the whole world): contact rows with their local
// Delassus blocks, the bodies' velocities, and the topology needed to requeue neighbours.
// Nothing here knows about grids, obstacles' geometry or materials.
//
// Conventions. Contact c joins body a (a grain) and body b (a grain, or an obstacle when
// b < 0). n is the unit normal pointing from b to a; the contact point is x_a - r_a n =
// x_b + r_b n. The relative velocity of a's point with respect to b's point is
//   U = v_a - r_a w_a x n - (v_b + r_b w_b x n)       (b an obstacle: v_b + ... = u_b)
// and the impulse P (N s, world frame) acts on a at its contact point, -P on b:
//   v_a += P/m_a,  w_a += -(r_a/I_a) n x P,   v_b -= P/m_b,  w_b += -(r_b/I_b) n x P.
// For spheres the Delassus block W (U = U_free + W P) is, in the contact frame,
//   W = W_nn n n^T + W_tt (I - n n^T),  W_nn = 1/m_a + 1/m_b,  W_tt = W_nn + r_a^2/I_a + r_b^2/I_b
// (1/m_b = 0 and r_b^2/I_b = 0 for an obstacle), so the local problem decouples into a scalar
// normal problem and an isotropic tangential one, and the exact local solution is
//   P_n = max(0, P_n + (u* - U_n)/W_nn),  P_t = proj_{|P_t| <= mu P_n}(P_t - U_t/W_tt)
// (the Coulomb law with the sliding direction opposite to the post-solve slip velocity).
// Rolling resistance: a torque impulse M on a (-M on b) with |M| <= mu_r R* P_n opposing
// the tangential relative angular velocity w_a - w_b, solved after the contact impulse in the
// same pop with W_rr = 1/I_a + 1/I_b (block Gauss–Seidel inside the contact; exact when
// rolling and sliding do not interact).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "core/types.h"

namespace sortflow::nscd {

/// One contact row: the fields a local solve reads (bodies, normal, impulse, obstacle velocity,
/// lever arms, inverse Delassus entries, mu, u*), in exactly two cache lines (rolling resistance
/// is in RollingRow).
struct alignas(128) ContactRow {
  Index a = -1, b = -1;               ///< bodies (b < 0: obstacle)
  Vec3 n = Vec3::UnitY();             ///< unit normal from b to a
  Vec3 P = Vec3::Zero();              ///< impulse on a (N s): warm start in, solution out
  Vec3 u_b = Vec3::Zero();            ///< obstacle point velocity (b < 0) (m/s)
  double ra = 0, rb = 0;              ///< lever arms (m)
  double inv_w_nn = 0, inv_w_tt = 0;  ///< inverses of the Delassus entries (kg)
  double mu = 0;                      ///< Coulomb coefficient
  double u_target = 0;                ///< u*: normal velocity asked by the law (m/s)
};

/// A row's rolling resistance (ContactProblem::rolling_rows, one per row, with the same index),
/// kept apart from the rows so that the solvers' passes over the rows stream two cache lines
/// per row.
struct RollingRow {
  Vec3 M = Vec3::Zero();  ///< rolling torque impulse on a (N m s): warm start in, solution out
  double inv_w_rr = 0;    ///< 1/(1/I_a + 1/I_b) (kg m^2)
  double mu_r_len = 0;    ///< mu_r R* (m); 0: no rolling resistance on this row
};

struct ContactProblem {
  std::span<ContactRow> rows;
  /// With `rolling`: one per row (M in: warm start; out: solution); otherwise unused (may be
  /// empty).
  std::span<RollingRow> rolling_rows;
  std::span<Vec3> v, w;  ///< in: free velocities; out: end-of-step velocities
  std::span<const double> inv_mass, inv_inertia;
  /// Body -> rows in CSR form (row indices of contacts touching each grain), for requeueing.
  std::span<const Index> body_offsets, body_rows;
  double h = 1e-3;    ///< sub-step (s)
  double tol = 1e-6;  ///< interpenetration tolerance (m): a pop changing U by dU with
                      ///< |dU| h > tol requeues the neighbours
  double max_pops_per_contact = 100;  ///< work budget
  bool warm_start = true;             ///< apply the rows' P and M to v, w first
  bool rolling = false;  ///< true: rolling resistance (rolling_rows one per row); false: M = 0
  /// Over-relaxation of the normal impulse (-, 1, [1, 2)): the normal update is
  /// P_n = max(0, P_n + omega (u* - U_n)/W_nn). The fixed point (and so the converged
  /// answer) is the same for any omega; omega > 1 damps the slow, long-wavelength error of
  /// Gauss–Seidel in deep piles. With friction, convergence for omega > 1 is not guaranteed
  /// for every visiting order: only the serial queue solver applies it (the region-parallel
  /// queue and GaussSeidelSolver use omega = 1).
  double relax = 1.0;
  /// Requeue threshold as a fraction of tol (-, 1, (0, 1]): a pop whose |dU| h exceeds
  /// requeue * tol requeues its neighbours; the acceptance (check pass) stays at tol.
  double requeue = 1.0;
  /// The queue solver's check pass also requires the Coulomb law to hold to tol/h (the change
  /// a local solve would make to the tangential relative velocity), not only the normal law.
  /// Not with rolling resistance (rolling = true): there the check is on the normal law.
  bool check_friction = false;
  /// Initial queue order of the queue solver (row indices, a permutation of all rows); empty:
  /// row order.
  std::span<const Index> order;
};

/// The body -> rows adjacency of `rows` over n_bodies bodies in CSR form
/// (ContactProblem::body_offsets, body_rows): body i's rows, in row order, are
/// body_rows[offsets[i]], ..., body_rows[offsets[i + 1] - 1].
inline void build_body_rows(std::span<const ContactRow> rows, Index n_bodies,
                            std::vector<Index>& offsets, std::vector<Index>& body_rows) {
  offsets.assign(n_bodies + 1, 0);
  for (const ContactRow& c : rows) {
    ++offsets[c.a + 1];
    if (c.b >= 0) ++offsets[c.b + 1];
  }
  for (Index i = 0; i < n_bodies; ++i) offsets[i + 1] += offsets[i];
  body_rows.resize(offsets[n_bodies]);
  std::vector<Index> fill(offsets.begin(), offsets.end() - 1);
  for (Index r = 0; r < static_cast<Index>(rows.size()); ++r) {
    body_rows[fill[rows[r].a]++] = r;
    if (rows[r].b >= 0) body_rows[fill[rows[r].b]++] = r;
  }
}

/// Row r's rolling resistance, or null when the problem has none.
inline RollingRow* rolling_row(const ContactProblem& p, std::size_t r) {
  return p.rolling ? &p.rolling_rows[r] : nullptr;
}

enum class SolveStatus { converged, budget_exhausted };

struct SolveResult {
  long pops = 0;
  int sweeps = 0;            ///< Gauss–Seidel sweeps (0 for the queue solver)
  long checked = 0;          ///< queue solver: rows its check passes evaluated (their drift bound
                             ///< exceeded the tolerance)
  double last_change = 0.0;  ///< largest |dU| h of the last sweep / the last pop (m)
  SolveStatus status = SolveStatus::converged;
};

/// Relative velocity U of contact c.
[[gnu::always_inline]] inline Vec3 relative_velocity(const ContactRow& c, const Vec3* v,
                                                     const Vec3* w) {
  Vec3 u = v[c.a] - c.ra * w[c.a].cross(c.n);
  if (c.b >= 0)
    u -= v[c.b] + c.rb * w[c.b].cross(c.n);
  else
    u -= c.u_b;
  return u;
}

/// Violation of the normal law (m/s) at the normal relative velocity un: U_n below the target,
/// or a pressed contact (P_n > 0) pulling away from it.
inline double normal_violation_at(const ContactRow& c, double un) {
  const double d = c.u_target - un;
  if (d > 0) return d;
  return c.P.dot(c.n) > 0 ? -d : 0.0;
}
inline double normal_violation(const ContactRow& c, const Vec3* v, const Vec3* w) {
  return normal_violation_at(c, relative_velocity(c, v, w).dot(c.n));
}

/// Apply an impulse change dP (and rolling dM) of contact c to its bodies.
[[gnu::always_inline]] inline void apply_impulse(const ContactRow& c, const Vec3& dP,
                                                 const Vec3& dM, Vec3* v, Vec3* w, const double* im,
                                                 const double* ii) {
  Vec3 nxp = c.n.cross(dP);
  v[c.a] += im[c.a] * dP;
  w[c.a] += ii[c.a] * (dM - c.ra * nxp);
  if (c.b >= 0) {
    v[c.b] -= im[c.b] * dP;
    w[c.b] -= ii[c.b] * (dM + c.rb * nxp);
  }
}

/// Apply an impulse change dP of contact c (no rolling torque) to its bodies.
[[gnu::always_inline]] inline void apply_impulse_no_rolling(const ContactRow& c, const Vec3& dP,
                                                            Vec3* v, Vec3* w, const double* im,
                                                            const double* ii) {
  const Vec3 nxp = c.n.cross(dP);
  v[c.a] += im[c.a] * dP;
  w[c.a] -= (ii[c.a] * c.ra) * nxp;
  if (c.b >= 0) {
    v[c.b] -= im[c.b] * dP;
    w[c.b] -= (ii[c.b] * c.rb) * nxp;
  }
}

/// The local normal projection and Coulomb cone of one contact at the relative velocity u
/// (docs/MODEL.md §2.2): old and new normal impulse, tangential impulse, and the new impulse.
struct LocalProjection {
  double pn, pn1;
  Vec3 pt, pt1, p1;
};
[[gnu::always_inline]] inline LocalProjection project_contact(const ContactRow& c, const Vec3& u,
                                                              double relax) {
  const Vec3& n = c.n;
  LocalProjection r;
  const double un = u.dot(n);
  r.pn = c.P.dot(n);
  r.pt = c.P - r.pn * n;
  r.pn1 = std::max(0.0, r.pn + relax * (c.u_target - un) * c.inv_w_nn);
  r.pt1 = r.pt - (u - un * n) * c.inv_w_tt;
  const double lim = c.mu * r.pn1;
  const double s2 = r.pt1.squaredNorm();
  if (s2 > lim * lim) r.pt1 *= lim / std::sqrt(s2);
  r.p1 = r.pn1 * n + r.pt1;
  return r;
}

/// The exact local solve of one contact; updates c.P, rr.M and the bodies' velocities and
/// returns dP_n and |dP_t|^2 through dpn, dpt2. `Rolling` = false skips the rolling step (rr
/// is not read: valid without rolling resistance, rr may be null).
template <bool Rolling>
[[gnu::always_inline]] inline void solve_contact_impl(ContactRow& c, RollingRow* rr, Vec3* v,
                                                      Vec3* w, const double* im, const double* ii,
                                                      double& dpn, double& dpt2,
                                                      double relax = 1.0) {
  const Vec3 u = relative_velocity(c, v, w);
  const Vec3& n = c.n;
  const LocalProjection lp = project_contact(c, u, relax);
  const double pn = lp.pn, pn1 = lp.pn1;
  const Vec3 &pt = lp.pt, &pt1 = lp.pt1, &p1 = lp.p1;
  const Vec3 dP = p1 - c.P;
  Vec3 dM = Vec3::Zero();
  if (Rolling && rr->mu_r_len > 0.0) {
    // rolling, with the angular velocities after the impulse change
    Vec3 wr = w[c.a] - ii[c.a] * c.ra * n.cross(dP);
    if (c.b >= 0) wr -= w[c.b] - ii[c.b] * c.rb * n.cross(dP);
    wr -= wr.dot(n) * n;
    Vec3 m1 = rr->M - wr * rr->inv_w_rr;
    const double lr = rr->mu_r_len * pn1;
    const double r2 = m1.squaredNorm();
    if (r2 > lr * lr) m1 *= lr / std::sqrt(r2);
    dM = m1 - rr->M;
    rr->M = m1;
  }
  c.P = p1;
  if (Rolling)
    apply_impulse(c, dP, dM, v, w, im, ii);
  else
    apply_impulse_no_rolling(c, dP, v, w, im, ii);
  dpn = pn1 - pn;
  dpt2 = (pt1 - pt).squaredNorm();
}

/// The exact local solve of one contact; updates c.P, rr->M (rr null: no rolling resistance)
/// and the bodies' velocities. Returns the squared velocity change max(|dU_n|, |dU_t|)^2 it
/// caused ((m/s)^2).
[[gnu::always_inline]] inline double solve_contact(ContactRow& c, RollingRow* rr, Vec3* v, Vec3* w,
                                                   const double* im, const double* ii) {
  double dpn, dpt2;
  if (rr)
    solve_contact_impl<true>(c, rr, v, w, im, ii, dpn, dpt2);
  else
    solve_contact_impl<false>(c, nullptr, v, w, im, ii, dpn, dpt2);
  const double dun = dpn / c.inv_w_nn;
  return std::max(dun * dun, dpt2 / (c.inv_w_tt * c.inv_w_tt));
}

/// One body's solver state packed in one cache line (the queue solver's working copy of v, w,
/// 1/m, 1/I): a local solve touches two lines of bodies instead of eight.
struct alignas(64) BodyState {
  Vec3 v, w;
  double im, ii;
};

/// Whether contact c carries no impulse and stays open at the normal relative velocity un
/// (P = 0 and U_n >= u*): its projection gives P = 0 again.
[[gnu::always_inline]] inline bool open_without_impulse(const ContactRow& c, double un) {
  return c.P.x() == 0.0 && c.P.y() == 0.0 && c.P.z() == 0.0 && un >= c.u_target;
}

/// Relative velocity U of contact c on packed bodies.
[[gnu::always_inline]] inline Vec3 relative_velocity(const ContactRow& c, const BodyState* bs) {
  const BodyState& A = bs[c.a];
  Vec3 u = A.v - c.ra * A.w.cross(c.n);
  if (c.b >= 0) {
    const BodyState& B = bs[c.b];
    u -= B.v + c.rb * B.w.cross(c.n);
  } else {
    u -= c.u_b;
  }
  return u;
}

/// normal_violation on packed bodies.
inline double normal_violation(const ContactRow& c, const BodyState* bs) {
  return normal_violation_at(c, relative_velocity(c, bs).dot(c.n));
}

/// Violation of the local laws at the relative velocity u (m/s): the larger of the normal
/// violation (normal_violation) and the change a local solve would make to the tangential
/// relative velocity, |P_t' - P_t| W_tt.
inline double local_violation(const ContactRow& c, const Vec3& u) {
  const LocalProjection lp = project_contact(c, u, 1.0);
  return std::max(normal_violation_at(c, u.dot(c.n)), (lp.pt1 - lp.pt).norm() / c.inv_w_tt);
}
/// local_violation on packed bodies.
inline double local_violation(const ContactRow& c, const BodyState* bs) {
  return local_violation(c, relative_velocity(c, bs));
}

/// solve_contact_impl on packed bodies (the same arithmetic, in the same order). Returns false
/// when nothing changed because the contact carries no impulse and stays open (P = 0 and
/// U_n >= u*: the projection gives P = 0 again; without rolling only): the bodies are not
/// written (a separated candidate row costs its relative velocity only), dpt2 = 0 and dpn is
/// the row's normal margin U_n - u* >= 0 (m/s).
template <bool Rolling>
[[gnu::always_inline]] inline bool solve_contact_packed(ContactRow& c, RollingRow* rr,
                                                        BodyState* bs, double& dpn, double& dpt2,
                                                        double relax) {
  BodyState& A = bs[c.a];
  BodyState* B = c.b >= 0 ? bs + c.b : nullptr;
  const Vec3& n = c.n;
  Vec3 u = A.v - c.ra * A.w.cross(n);
  if (B)
    u -= B->v + c.rb * B->w.cross(n);
  else
    u -= c.u_b;
  if (const double un = u.dot(n); !Rolling && open_without_impulse(c, un)) {
    dpn = un - c.u_target;
    dpt2 = 0.0;
    return false;
  }
  const LocalProjection lp = project_contact(c, u, relax);
  const double pn = lp.pn, pn1 = lp.pn1;
  const Vec3 &pt = lp.pt, &pt1 = lp.pt1, &p1 = lp.p1;
  const Vec3 dP = p1 - c.P;
  const Vec3 nxp = n.cross(dP);
  if (Rolling && rr->mu_r_len > 0.0) {
    Vec3 wr = A.w - A.ii * c.ra * nxp;
    if (B) wr -= B->w - B->ii * c.rb * nxp;
    wr -= wr.dot(n) * n;
    Vec3 m1 = rr->M - wr * rr->inv_w_rr;
    const double lr = rr->mu_r_len * pn1;
    const double r2 = m1.squaredNorm();
    if (r2 > lr * lr) m1 *= lr / std::sqrt(r2);
    const Vec3 dM = m1 - rr->M;
    rr->M = m1;
    A.v += A.im * dP;
    A.w += A.ii * (dM - c.ra * nxp);
    if (B) {
      B->v -= B->im * dP;
      B->w -= B->ii * (dM + c.rb * nxp);
    }
  } else {
    A.v += A.im * dP;
    A.w -= (A.ii * c.ra) * nxp;
    if (B) {
      B->v -= B->im * dP;
      B->w -= (B->ii * c.rb) * nxp;
    }
  }
  c.P = p1;
  dpn = pn1 - pn;
  dpt2 = (pt1 - pt).squaredNorm();
  return true;
}

}  // namespace sortflow::nscd
