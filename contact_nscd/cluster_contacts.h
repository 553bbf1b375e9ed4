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
#pragma once

#include <span>
#include <vector>

#include "contact_nscd/contact_detection.h"
#include "contact_nscd/contact_problem.h"
#include "core/types.h"

namespace sortflow::nscd {

/// A body of the general solve: velocities (in: free velocities, out: end of the solve),
/// inverse mass (1/kg) and world inverse inertia (1/(kg m^2)) held over the sub-step.
struct GeneralBody {
  Vec3 v = Vec3::Zero(), w = Vec3::Zero();
  double im = 0.0;
  Mat3 inv_inertia = Mat3::Zero();
};

/// One row of the general path.
struct GeneralRow {
  Index a = -1, b = -1;  ///< bodies (grain indices; b < 0: obstacle)
  int ka = 0, kb = 0;    ///< member indices in a and b (kb: unused for obstacles)
  ContactKind kind = ContactKind::grain;
  Index prim = -1;                            ///< obstacle primitive
  int group = -1;                             ///< obstacle group (b < 0)
  Mat3 frame = Mat3::Identity();              ///< rows n, t1, t2 (world)
  Vec3 ra = Vec3::Zero(), rb = Vec3::Zero();  ///< levers from the centres to the point (m)
  Vec3 point = Vec3::Zero();                  ///< contact point (m)
  Mat3 W = Mat3::Identity();                  ///< Delassus block in the contact frame (1/kg)
  Vec3 P = Vec3::Zero();    ///< impulse on a, world (N s): warm start in, solution out
  Vec3 u_b = Vec3::Zero();  ///< obstacle point velocity (m/s)
  double mu = 0.0, u_target = 0.0;
  double gap = 0.0;   ///< at the start of the sub-step (m)
  bool valid = true;  ///< false: the obstacle feature is not reported (inactive row)
  // rolling resistance (mu_r_len = 0: none)
  Vec3 M = Vec3::Zero();  ///< rolling torque impulse on a (N m s)
  double mu_r_len = 0.0;  ///< mu_r R* (m)
  double r_star = 0.0;    ///< R* (m): a pop's rolling spin change times R* is its velocity change
  Eigen::Matrix2d inv_w_rr = Eigen::Matrix2d::Zero();  ///< (tangential block of I_a⁻¹+I_b⁻¹)⁻¹

  Vec3 normal() const { return frame.row(0).transpose(); }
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

/// A right-handed contact frame with first row n (unit).
Mat3 contact_frame(const Vec3& n);

struct GeneralProblem {
  std::span<GeneralRow> rows;
  std::span<GeneralBody> bodies;
  double h = 1e-3, tol = 1e-6;
  double max_pops_per_contact = 400;
  double requeue = 1.0;
  bool check_friction = true;
};

/// The queue solve (see the header comment). Applies the rows' warm-start impulses first.
/// SolveResult::sweeps counts the check passes; `inexact` (if not null) the local solves that
/// fell back to the fixed point (LocalSolution3::exact false).
SolveResult solve_general_queue(const GeneralProblem& p, long* inexact = nullptr);

}  // namespace sortflow::nscd
