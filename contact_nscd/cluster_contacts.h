// Contact rows with full 3×3 Delassus blocks and their queue solve: the general path of
// GrainSystem for systems with rigid clusters of spheres (docs/MODEL.md §2.4, issue 17).
//
// A body is a sphere or a cluster; a row joins a member sphere of body a and a member sphere of
// another body b (b >= 0) or an obstacle (b < 0). With the contact point p (mid-gap between the
// two members, or the obstacle point), the levers r_a = p - x_a, r_b = p - x_b from the bodies'
// centres of mass, the unit normal n from b to a, the relative velocity of a's point w.r.t. b's
//   U = v_a + w_a × r_a - (v_b + w_b × r_b)          (b an obstacle: - u_b)
// and an impulse P (world, on a; -P on b) changes the bodies by
//   v_a += P / m_a,  w_a += I_a⁻¹ (r_a × P),  v_b -= P / m_b,  w_b -= I_b⁻¹ (r_b × P),
// so U = U_f + W P with the Delassus block
//   W = (1/m_a + 1/m_b) 1 - [r_a]× I_a⁻¹ [r_a]× - [r_b]× I_b⁻¹ [r_b]×
// (I⁻¹ the world inverse inertia at the start of the sub-step: ii 1 for a sphere,
// world_inverse_inertia(q, inv_inertia_body) for a cluster). In the contact frame F (rows n, t1,
// t2) the block is F W Fᵀ, a full symmetric positive definite matrix (W_nt ≠ 0 for a cluster),
// and the local problem is solved exactly by solve_local_contact (general_local_solve.h).
//
// Rolling resistance (|M| <= mu_r R* P_n, opposing the tangential relative angular velocity
// w_a - w_b): after the contact impulse, in the same pop, the torque impulse M is updated by
// the projected step M' = proj(M - W_rr⁻¹ w_r,t) on the disk of radius mu_r R* P_n in the
// tangent plane, W_rr the 2×2 tangential block of I_a⁻¹ + I_b⁻¹. This is the exact solution
// when that block is isotropic (spheres, and the sphere path's rule); for an anisotropic block
// it is the Euclidean, not the W_rr-metric, projection: a documented approximation (the
// rolling torque then is on the cone's boundary but its direction may deviate from -w_r,t by
// the anisotropy of W_rr).
//
// The queue solve (solve_general_queue) has the meaning of QueueSolver's (queue_solver.h): all
// rows queued in row order (warm started), FIFO; a pop solves the row's local problem; if the
// velocity change it caused, max(|dU_n|, |dU_t|) h, exceeds requeue · tol, every other row
// sharing a movable body (b >= 0 or a) is queued unless it is already; when the queue is empty
// a check pass queues every row whose local solve would change U by more than tol/h (the normal
// and the Coulomb law: check_friction), converged when it finds none. Budget:
// max_pops_per_contact · n_rows pops, then budget_exhausted (the caller splits the step). A
// row without impulse that stays open (P = 0, U_n >= u*) costs its relative velocity only.
//
// The check pass evaluates only the rows whose violation may exceed tol/h, from a drift bound
// as on the sphere path: each body sums the velocity changes |dv| and |dw| of the pops below
// the requeue threshold (and of every rolling torque); the relative velocity of row s then
// changed by at most D_s = dv_a + |r_a| dw_a + dv_b + |r_b| dw_b since its violation was last
// known (after its pop, or a check of it: D_s was then D_s0). What the violation does while
// D_s - D_s0 stays below an allowance depends on the local solution found then (U_f the free
// velocity in the contact frame, v0 the violation then):
//   separating (P = 0 solves, U_f,n - u* = margin > 0): the solve still separates while
//     D_s - D_s0 <= margin, so the violation stays v0;
//   sticking (P in the cone, mu P_n - |P_t| = m > 0): the sticking solution moves by
//     |W⁻¹ dU_f| <= |dU_f| / lambda_min(W) with lambda_min(W) >= 1/m_a + 1/m_b (W is that
//     times 1 plus positive semidefinite terms), so it stays in the cone and pressing (and the
//     solve does not separate) while D_s - D_s0 <= min(lambda m / (1 + mu), u* - U_f,n); the
//     violation then is |v0 + W dP| <= v0 + (D_s - D_s0);
//   sliding: evaluated as soon as D_s grows;
//   the normal law alone (check_friction off, or a row with rolling resistance): the violation
//     grows by at most |dU_n| <= D_s - D_s0.
// A row is evaluated only when D_s exceeds D_s0 plus its allowance (shrunk by 1e-6 for the
// rounding of the sums), so the check finds the same violators as a pass over every row
// (GeneralProblem::full_check, the reference the tests compare it with) and pushes them in the
// same (row) order: the same pops. In a settled pile almost no row is evaluated.
//
// The pops read the rows' W⁻¹ (GeneralRow::W_inv, set with W by set_block): the sticking
// case is a product, not a factorisation. A row's block is set when a pop or a check first
// needs it (GeneralRow::has_block false: an open row the row update did not expect to press).
#pragma once

#include <span>
#include <vector>

#include "contact_nscd/contact_detection.h"
#include "contact_nscd/contact_problem.h"
#include "contact_nscd/row_fifo.h"
#include "core/types.h"

namespace sortflow::nscd {

/// A body of the general solve: velocities (in: free velocities, out: end of the solve),
/// inverse mass (1/kg) and world inverse inertia (1/(kg m^2)) held over the sub-step. (Two
/// cache lines.)
struct alignas(64) GeneralBody {
  Vec3 v = Vec3::Zero(), w = Vec3::Zero();
  double im = 0.0;
  Mat3 inv_inertia = Mat3::Zero();
};

/// One row of the general path. What every pop reads comes first: an open row's pop and the
/// warm start read the first two cache lines only (an obstacle row's pop also the third, u_b);
/// the contact frame, W and W⁻¹ (the block, the last four lines) are set by set_block, by the
/// row update when the row may press and otherwise by the first pop or check that needs them
/// (has_block).
struct alignas(64) GeneralRow {
  Index a = -1, b = -1;  ///< bodies (grain indices; b < 0: obstacle)
  ContactKind kind = ContactKind::grain;
  bool valid = true;       ///< false: the obstacle feature is not reported (inactive row)
  bool has_block = false;  ///< frame, W and W_inv are set for this sub-step
  bool rolling = false;    ///< mu_r_len > 0 (else M = 0)
  double u_target = 0.0;   ///< u* (m/s)
  double mu = 0.0;
  Vec3 n = Vec3::UnitX();                     ///< unit normal from b to a
  Vec3 ra = Vec3::Zero(), rb = Vec3::Zero();  ///< levers from the centres to the point (m)
  Vec3 P = Vec3::Zero();  ///< impulse on a, world (N s): warm start in, solution out
  // the third and fourth lines
  Vec3 u_b = Vec3::Zero();    ///< obstacle point velocity (m/s)
  double gap = 0.0;           ///< at the start of the sub-step (m)
  Vec3 point = Vec3::Zero();  ///< contact point (m)
  int ka = 0, kb = 0;         ///< member indices in a and b (kb: unused for obstacles)
  Index prim = -1;            ///< obstacle primitive
  int group = -1;             ///< obstacle group (b < 0)
  double r_star = 0.0;    ///< R* (m): a pop's rolling spin change times R* is its velocity change
  double mu_r_len = 0.0;  ///< rolling resistance mu_r R* (m; 0: none)
  Vec3 M = Vec3::Zero();  ///< rolling torque impulse on a (N m s)
  // the block
  alignas(64) Mat3 frame = Mat3::Identity();  ///< rows n, t1, t2 (world)
  Mat3 W = Mat3::Identity();                  ///< Delassus block in the contact frame (1/kg)
  Mat3 W_inv = Mat3::Identity();              ///< its inverse (kg)
  Eigen::Matrix2d inv_w_rr = Eigen::Matrix2d::Zero();  ///< (tangential block of I_a⁻¹+I_b⁻¹)⁻¹

  const Vec3& normal() const { return n; }
};

/// U of row c (world) with the bodies' current velocities.
inline Vec3 general_relative_velocity(const GeneralRow& c, const GeneralBody* bodies) {
  const GeneralBody& A = bodies[c.a];
  Vec3 u = A.v + A.w.cross(c.ra);
  if (c.b >= 0) {
    const GeneralBody& B = bodies[c.b];
    u -= B.v + B.w.cross(c.rb);
  } else {
    u -= c.u_b;
  }
  return u;
}

/// The Delassus block W (world frame) of a row (see the header comment).
Mat3 general_delassus(const GeneralBody& a, const GeneralBody* b, const Vec3& ra, const Vec3& rb);

/// Row c's block: its frame contact_frame(c.n), W in that frame, F W Fᵀ = (1/m_a + 1/m_b) 1 +
/// A I_a⁻¹ Aᵀ + B I_b⁻¹ Bᵀ with the rows of A the f_k × r_a (of B: f_k × r_b), and W_inv its
/// inverse (from c.n, c.ra, c.rb and the bodies; b null for an obstacle); has_block set. The
/// same block as F general_delassus Fᵀ to rounding.
void set_block(GeneralRow& c, const GeneralBody& a, const GeneralBody* b);
/// set_block with the row's bodies in `bodies`, unless c has its block already.
inline void ensure_block(GeneralRow& c, const GeneralBody* bodies) {
  if (!c.has_block) set_block(c, bodies[c.a], c.b >= 0 ? bodies + c.b : nullptr);
}

/// A right-handed contact frame with first row n (unit).
Mat3 contact_frame(const Vec3& n);

struct GeneralProblem {
  std::span<GeneralRow> rows;
  std::span<GeneralBody> bodies;
  /// The rows of each body (CSR: rows of body i at body_rows[body_offsets[i] ..
  /// body_offsets[i + 1] - 1], a row under a and b), as build_general_adjacency makes them;
  /// empty: built by the solve.
  std::span<const Index> body_offsets, body_rows;
  double h = 1e-3, tol = 1e-6;
  double max_pops_per_contact = 400;
  double requeue = 1.0;
  bool check_friction = true;
  /// Every row evaluated by the check pass (no drift bound): the reference for tests.
  bool full_check = false;
};

/// The rows of each of n_bodies bodies (see GeneralProblem::body_offsets), in row order.
void build_general_adjacency(std::span<const GeneralRow> rows, Index n_bodies,
                             std::vector<Index>& offsets, std::vector<Index>& body_rows);

/// Per body: the summed |dv| (m/s) and |dw| (rad/s) of the pops counted by the check's bound.
struct GeneralDrift {
  double v = 0, w = 0;
};

/// Per row, what the check pass reads: its bodies, its levers' lengths (rounded up) and the
/// drift bound D_s up to which its violation is known to stay within the tolerance (+inf: an
/// inactive row, never checked).
struct GeneralCheckRow {
  Index a, b;
  float lever_a, lever_b;
  double skip_until;
};

/// The work arrays of solve_general_queue, kept between solves (no allocation per sub-step).
struct GeneralWork {
  RowFifo queue;
  std::vector<char> queued;
  std::vector<GeneralDrift> drift;
  std::vector<GeneralCheckRow> check;
  std::vector<Index> offsets, body_rows;  ///< the adjacency when the problem has none
};

/// The queue solve (see the header comment). Applies the rows' warm-start impulses first.
/// SolveResult::sweeps counts the check passes, checked the rows they evaluated; `inexact` (if
/// not null) the local solves that fell back to the fixed point (LocalSolution3::exact false).
SolveResult solve_general_queue(const GeneralProblem& p, GeneralWork& work,
                                long* inexact = nullptr);
/// The same with work arrays of its own.
SolveResult solve_general_queue(const GeneralProblem& p, long* inexact = nullptr);

}  // namespace sortflow::nscd
