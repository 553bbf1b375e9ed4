// The exact local solve of one contact whose Delassus block is a full 3×3 matrix (rigid
// clusters: a row's Jacobian carries the body's full inverse inertia, so the normal and the
// tangential impulses are coupled, W_nt ≠ 0; docs/MODEL.md §2.4).
//
// In the contact frame (n, t1, t2), with the free relative velocity U_f (the velocity before
// this contact's impulse, all other impulses held) and U = U_f + W P, find P = (P_n, P_t):
//   normal:   P_n >= 0,  U_n >= u*,  P_n (U_n - u*) = 0;
//   Coulomb:  |P_t| <= mu P_n;  |P_t| < mu P_n  =>  U_t = 0;
//             |P_t| = mu P_n   =>  U_t = -lambda P_t/|P_t|, lambda >= 0.
// The cases are tried in turn and the first consistent one is the solution:
//   1. separation  P = 0, if U_f,n >= u*;
//   2. sticking    P = W^-1 (u* - U_f,n, -U_f,t), if P_n >= 0 and |P_t| <= mu P_n;
//   3. sliding     P = P_n (n + mu c(θ)), c(θ) = cos θ t1 + sin θ t2 on the cone's boundary:
//                  U_n = u* gives P_n(θ) = (u* - U_f,n)/(W_nn + mu W_n· c(θ)), and θ solves
//                  g(θ) = U_t(θ) × c(θ) = 0 with U_t(θ)·c(θ) <= 0 (the slip opposes the
//                  friction force), U_t(θ) = U_f,t + P_n(θ) (W_tn + mu W_tt c(θ)).
//                  Newton's iteration on g from the isotropic guess (the direction of -U_f,t;
//                  analytic g', steps of at most 0.5 rad, one step more once a root is
//                  accepted: θ to machine precision) gives the root in a few steps; if it
//                  finds no admissible root in 30, g is scanned on kScan equal intervals of
//                  [0, 2π) from the same guess — 1,024 and 16,384 intervals when 64 find none,
//                  next to a pole of P_n(θ) — and the first admissible sign change is refined
//                  by bisection to machine precision (about 60 halvings). (On 260,000 random
//                  sliding problems, blocks of condition up to ~50, mu <= 1.2, both found the
//                  same impulse to 1e-13 wherever Newton found one, 93-100 % of them; Newton
//                  costs ~1/10 of the scan.)
// For an isotropic block (a sphere: W = W_nn n nᵀ + W_tt (I − n nᵀ)) the answer is the
// classical projection of QueueSolver's sphere path; the tests check both agree.
// Reference: M. Jean, CMAME 177 (1999) (the local problem); P. Alart, A. Curnier, CMAME 92
// (1991) (its complementarity form).
#pragma once

#include "core/types.h"

namespace sortflow::nscd {

/// The local problem of one contact in its frame (index 0 = normal, 1, 2 = tangents).
struct LocalProblem3 {
  Mat3 W;                      ///< Delassus block, symmetric positive definite (1/kg)
  Vec3 u_free = Vec3::Zero();  ///< free relative velocity (m/s)
  double u_target = 0.0;       ///< u*, the normal velocity the law asks (m/s)
  double mu = 0.0;             ///< Coulomb coefficient (>= 0)
  /// W⁻¹ when the caller has it (the sticking case is then a product), else null (solved by
  /// LDLᵀ); the same answer to rounding.
  const Mat3* w_inv = nullptr;
};

enum class LocalRegime { separating, sticking, sliding };

struct LocalSolution3 {
  Vec3 P = Vec3::Zero();  ///< impulse in the contact frame (N s)
  LocalRegime regime = LocalRegime::separating;
  /// False when no case was consistent (never seen in 200,000 random coupled blocks with
  /// μ <= 1.2): P is then 200 passes of the projected fixed point, and callers count it.
  bool exact = true;
};

/// The exact solution of the local problem (see above).
LocalSolution3 solve_local_contact(const LocalProblem3& p);

/// Cases 1 and 2 of solve_local_contact inline, from U_f, u*, mu and W⁻¹: true with out set when
/// the contact separates or sticks (the answer of solve_local_contact with w_inv), false when
/// it slides (then call solve_local_contact).
inline bool separate_or_stick(const Vec3& u_free, double u_target, double mu, const Mat3& w_inv,
                              LocalSolution3& out) {
  if (u_free.x() >= u_target) {  // separation
    out = LocalSolution3{};
    return true;
  }
  const Vec3 stick = w_inv * Vec3(u_target - u_free.x(), -u_free.y(), -u_free.z());
  const double lim = mu * stick.x();
  if (stick.x() >= 0.0 && stick.y() * stick.y() + stick.z() * stick.z() <= lim * lim) {
    out.P = stick;
    out.regime = LocalRegime::sticking;
    out.exact = true;
    return true;
  }
  return false;
}

/// The violation of the local laws at impulse P (m/s): the largest of the normal
/// complementarity error, the friction-cone excess (times the tangential stiffness) and the
/// slip's misalignment; zero (to rounding) at the solution. For tests and checks.
double local_law_residual(const LocalProblem3& p, const Vec3& P);

}  // namespace sortflow::nscd
