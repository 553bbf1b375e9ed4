// Rotation of a rigid body with a full inertia tensor (the rigid clusters of docs/MODEL.md §2.4):
// the world-frame inverse inertia for the Delassus blocks, and the Moreau–Jean step of the
// orientation with the gyroscopic term, split so that the contact solve stays linear.
//
// State of a body (world frame unless said): a unit quaternion q (body -> world, R = R(q)), the
// angular velocity w (rad/s) at the start of the step, the principal moments I = (I_1, I_2,
// I_3) (kg m^2, > 0; the body frame is the principal frame, so the body inertia is diag(I)).
// The angular momentum is L = I_w w with I_w = R diag(I) R^T; the energy E = 1/2 w . L.
//
// One step of length h, torque T (N m, world, held constant over the step):
//   1. free_rotation(q^n, w^n, T, I, h) -> {w_free, L~}. The torque impulse is added to the
//      momentum, L~ = I_w(q^n) w^n + h T (first order in T, as the translational v_free =
//      v^n + h F / m of docs/MODEL.md §2.1), then the torque-free motion with momentum L~ over h is
//      integrated (scheme below); its rotation F (body frame, R(q^n) F = the body's end
//      orientation) gives the free step angular velocity w_free = R(q^n) log(F) / h: the
//      constant world angular velocity that carries q^n to the free end orientation.
//   2. The contact solve, linear in the impulses with I_w^-1 = world_inverse_inertia(q^n):
//        w^{n+1} = w_free + I_w^-1(q^n) sum_c r_c x P_c
//      (r_c from the centre of mass to the contact point; I_w^-1 at the start of the step, as
//      in the Delassus blocks). Its contact-point velocities use this step velocity w^{n+1},
//      the one that moves the body in 3.
//   3. advance_orientation(q^n, w^{n+1}, h): q^{n+1} = exp(h w^{n+1}) q^n, normalised.
//   4. end_angular_velocity(free, w^{n+1}, q^n, q^{n+1}, I): the momentum after the contacts,
//      L^{n+1} = L~ + I_w(q^n) (w^{n+1} - w_free) = L~ + sum_c r_c x P_c (exactly the impulses
//      of step 2), is carried by the rotation and the start-of-next-step velocity is
//      w^{n+1}_end = I_w^-1(q^{n+1}) L^{n+1}. Without contacts this is the free motion's end
//      state (the gyroscopic term over the whole step: for a body that does not spin about a
//      principal axis w^{n+1}_end differs from w_free by O(h |w|^2)).
//
// What it conserves (measured in tests/verification/contact_nscd/test_rigid_rotation_free.cpp):
//   * angular momentum balance, exactly (to round-off), with torques and contact impulses:
//     L^{n+1} = L^n + h T + sum_c r_c x P_c, the rotational twin of p^{n+1} = p^n + h F +
//     sum_c P_c; torque-free and without contacts the world L is constant and so is |L|;
//   * torque-free, the energy to second order in h |w| without drift: the free motion is a
//     symplectic, time-reversible splitting (its energy error stays bounded, O(h^2), over
//     long times: Hairer, Lubich & Wanner, Geometric Numerical Integration, 2nd ed. 2006,
//     the rigid body in ch. VII, backward error analysis in ch. IX); exact for a sphere-like body
//     (I_1 = I_2 = I_3: w constant, the orientation turns by h |w| per step) and for an
//     axisymmetric one (two equal moments: the exact free precession);
//   * the quaternion is normalised every step (|q| - 1 ~ 1e-16).
// Measured (I = (1, 2, 3) kg m^2, spin 1 rad/s, h = 2e-3 s, 10^4 steps): |L - L0| / |L0| <=
// 5e-13 (round-off, ~3e-17 per step), |E - E0| / E0 = 4.9e-8 on the Dzhanibekov run (8e-12 and
// 1.4e-10 near the smallest and largest axes), the flip at 13.165 s as predicted; the errors
// at a fixed time fall at rate 2.0. Valid for h |w| < pi (log F is the shorter rotation),
// accurate for h |w| << 1 (here |dE| / E ~ 1.2e-2 (h |w|)^2). The sub-stepping of docs/MODEL.md
// §2.3 bounds the translation per sub-step, not the spin: a bound on h |w| is the caller's.
//
// The free-motion scheme: splitting of the kinetic energy into exactly integrable pieces
// (McLachlan, Phys. Rev. Lett. 71 (1993) 3043; Dullweber, Leimkuhler & McLachlan, J. Chem.
// Phys. 107 (1997) 5840; Fasso, J. Comput. Phys. 189 (2003) 527 for the axisymmetric piece).
// With the body momentum Pi = R^T L and m the index of the median moment,
//   H = 1/2 sum_i Pi_i^2 / I_i = 1/2 |Pi|^2 / I_m  +  1/2 c_a Pi_a^2  +  1/2 c_b Pi_b^2,
//   c_i = 1 / I_i - 1 / I_m  (a, b the two other axes, |c_b| >= |c_a|).
// Each piece has an exact flow that keeps L = R Pi: 1/2 |Pi|^2 / I_m turns the body by
// t Pi / I_m (Pi unchanged); 1/2 c_i Pi_i^2 turns it by t c_i Pi_i about e_i (Pi turns the
// other way about e_i). The isotropic piece and the b piece commute (|Pi|^2 is a Casimir), so
// together they are the exact motion of the axisymmetric body (I_m, I_m, I_b); the a piece
// (the smaller |c|) is Strang-split around it:
//   F = A(h/2) B(h) S(h) A(h/2),   A: about e_a, B: about e_b, S: isotropic.
// Explicit (four elementary rotations, no iteration). Second order, symplectic and
// symmetric; for two equal moments c_a = 0 and the step is exact. (The alternatives: a
// Lie-group variational integrator (Moser–Veselov; Lee, Leok & McClamroch, CMAME 196 (2007)
// 2907) conserves the same quantities but needs a Newton solve per step and is not exact for a
// sphere; an implicit Lie–Euler step (the gyroscopic term at the end of the step, as theta = 1)
// keeps L but dissipates energy at first order.)
//
// Spheres: none of this runs for a sphere. Its caller keeps the scalar-inertia path (w += h T
// / I, the same exponential map), which is what these functions give for equal moments. In 2D
// the rotation is about z, a principal axis, with no gyroscopic term: also the scalar path.
//
// Cost: world_inverse_inertia is a rotation matrix from q and 6 entries of R diag(1/I) R^T
// (about 70 flops); it is constant over a step (q^n), so a solver computes it once per body
// per step. free_rotation: four sin/cos pairs and an atan2.
#pragma once

#include <Eigen/Geometry>

#include "core/types.h"

namespace sortflow::nscd {

/// I_w^-1 = R diag(inv_moments) R^T (1/(kg m^2)), symmetric by construction: the inverse
/// inertia in the world frame of a body with orientation R and inverse principal moments
/// inv_moments = (1/I_1, 1/I_2, 1/I_3) (> 0).
Mat3 world_inverse_inertia(const Mat3& R, const Vec3& inv_moments);
/// The same from the orientation quaternion q (unit).
Mat3 world_inverse_inertia(const Eigen::Quaterniond& q, const Vec3& inv_moments);
/// I_w = R diag(moments) R^T (kg m^2): the same formula on the principal moments.
Mat3 world_inertia(const Eigen::Quaterniond& q, const Vec3& moments);

/// L = I_w w (kg m^2 / s) of a body with orientation q, principal moments I, world angular
/// velocity w (rad/s).
Vec3 angular_momentum(const Eigen::Quaterniond& q, const Vec3& omega, const Vec3& moments);
/// E = 1/2 w . I_w w (J).
double rotational_energy(const Eigen::Quaterniond& q, const Vec3& omega, const Vec3& moments);

/// The exponential map: the unit quaternion of the rotation by |phi| (rad) about phi / |phi|
/// (identity for phi = 0; series for small angles, no division by zero).
Eigen::Quaterniond rotation_quaternion(const Vec3& phi);
/// The logarithm: the rotation vector phi (rad, |phi| <= pi) of a unit quaternion, the inverse
/// of rotation_quaternion (q and -q give the same phi).
Vec3 rotation_vector(const Eigen::Quaterniond& q);

/// The free part of a step (step 1 above).
struct FreeRotation {
  /// w_free (rad/s, world): the constant angular velocity that carries the orientation over
  /// the step to the end of the torque + gyroscopic motion without contacts.
  Vec3 omega = Vec3::Zero();
  /// L~ = L^n + h T (kg m^2 / s, world): the momentum the free motion keeps.
  Vec3 momentum = Vec3::Zero();
};

/// Step 1: the free rotation over h (s, > 0) of a body with orientation q (unit), angular
/// velocity omega (rad/s, world, at the start of the step), torque (N m, world, held
/// constant) and principal moments (kg m^2, > 0).
FreeRotation free_rotation(const Eigen::Quaterniond& q, const Vec3& omega, const Vec3& torque,
                           const Vec3& moments, double h);

/// Step 3: q^{n+1} = exp(h w) q^n, normalised, for the world angular velocity w (rad/s) held
/// over h (s): the rotation by h |w| about w / |w| (series below h |w| / 2 = 1e-2); the same
/// operations as GrainSystem's sphere update, so either may call it.
Eigen::Quaterniond advance_orientation(const Eigen::Quaterniond& q, const Vec3& omega, double h);

/// Step 4: the angular velocity at the start of the next step (rad/s, world), from the free
/// part, the step velocity omega_step = w^{n+1} after the contacts (= free.omega without
/// contacts), the orientations at the start (q_start = q^n) and end (q_end = q^{n+1}) of the
/// step, and the principal moments (kg m^2).
Vec3 end_angular_velocity(const FreeRotation& free, const Vec3& omega_step,
                          const Eigen::Quaterniond& q_start, const Eigen::Quaterniond& q_end,
                          const Vec3& moments);

}  // namespace sortflow::nscd
