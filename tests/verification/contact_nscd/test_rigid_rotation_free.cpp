// Torque-free rotation of a rigid body with distinct principal moments I = (1, 2, 3) kg m^2
// (contact_nscd/rigid_rotation.h), 10^4 steps per run, spin 1 rad/s about a principal axis
// with a small tilt, from a generic orientation q0. Asserted (issue 17's acceptance):
//   * world angular momentum L = I_w w conserved to 1e-10 (max over the run of |L - L0|/|L0|),
//     kinetic energy to 1e-6 (max |E - E0|/E0);
//   * intermediate axis (Dzhanibekov): from Pi = L (delta, 1, 0) in the body frame, delta =
//     1e-3, the body axis e_2 reverses against the fixed L (Pi_2 = L . R e_2 changes sign, then
//     reaches < -0.99 |L|). Prediction before running: the linearised Euler equations about
//     Pi = (0, L, 0) grow the transverse momentum like exp(lambda t), lambda = w
//     sqrt((I2 - I1)(I3 - I2) / (I1 I3)) = 1/sqrt(3) 1/s (w = 1 rad/s), the tilt delta along
//     e_1 having the unstable component delta; matched to the separatrix, on which the
//     transverse momentum is |L| sech(lambda (t - t_f)), the flip (Pi_2 = 0) comes at
//     t_f = acosh(1/delta) / lambda = ln(2/delta) / lambda + O(delta^2) = 13.165 s. Asserted
//     within 1 % (h = 2e-3 s: 20 s of motion);
//   * smallest and largest axes (stable): from Pi = I_k w (e_k + delta (the other two)), delta
//     = 1e-2, the angle between the body axis e_k and L stays within the cone that energy and
//     momentum allow, sin^2 a_max = (|L|^2 / I_1 - 2E) / ((1/I_1 - 1/I_2) |L|^2) about e_1 and
//     (2E - |L|^2 / I_3) / ((1/I_2 - 1/I_3) |L|^2) about e_3 (the polhode touches it):
//     a_max = 0.01527 and 0.02236 rad. Asserted: max angle <= 1.001 a_max (and >= 0.99 a_max,
//     so the body does precess).
// And the order: the error at t = 2 s against an RK4 reference (h = 1e-4 s) for h = 0.04,
// 0.02, 0.01 s: rates of the body momentum and of the orientation printed and asserted in
// [1.8, 2.2] (the splitting is second order).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "contact_nscd/rigid_rotation.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

const Vec3 kMoments(1.0, 2.0, 3.0);
const Eigen::Quaterniond kQ0 =
    Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Vec3(1.0, -2.0, 0.5).normalized()));

struct Run {
  double max_dL = 0.0;     ///< max |L - L0| / |L0|
  double max_dE = 0.0;     ///< max |E - E0| / E0
  double max_norm = 0.0;   ///< max ||q| - 1|
  double t_flip = -1.0;    ///< first sign change of Pi_axis (s; -1: none)
  double min_pi = 1.0;     ///< min of Pi_axis / |L|
  double max_angle = 0.0;  ///< max angle between R e_axis and L (rad)
};

/// Torque-free run of n steps of h from the body momentum pi_body at orientation kQ0, the
/// diagnostics about body axis `axis`.
Run run(const Vec3& pi_body, int axis, double h, int n) {
  Eigen::Quaterniond q = kQ0;
  Vec3 w = q * pi_body.cwiseQuotient(kMoments);
  const Vec3 L0 = angular_momentum(q, w, kMoments);
  const double E0 = rotational_energy(q, w, kMoments);
  Run r;
  double prev = L0.dot(q * Vec3::Unit(axis));
  for (int k = 1; k <= n; ++k) {
    const FreeRotation f = free_rotation(q, w, Vec3::Zero(), kMoments, h);
    const Eigen::Quaterniond q1 = advance_orientation(q, f.omega, h);
    w = end_angular_velocity(f, f.omega, q, q1, kMoments);
    q = q1;
    const Vec3 L = angular_momentum(q, w, kMoments);
    r.max_dL = std::max(r.max_dL, (L - L0).norm() / L0.norm());
    r.max_dE = std::max(r.max_dE, std::abs(rotational_energy(q, w, kMoments) - E0) / E0);
    r.max_norm = std::max(r.max_norm, std::abs(q.norm() - 1.0));
    const double pi_axis = L.dot(q * Vec3::Unit(axis));
    if (r.t_flip < 0.0 && pi_axis * prev < 0.0) {
      r.t_flip = (k - 1 + prev / (prev - pi_axis)) * h;  // linear interpolation of the zero
    }
    prev = pi_axis;
    r.min_pi = std::min(r.min_pi, pi_axis / L.norm());
    r.max_angle = std::max(r.max_angle, std::acos(std::min(1.0, std::abs(pi_axis) / L.norm())));
  }
  return r;
}

/// The body momentum and orientation at t = n h by RK4 on Euler's equations dPi/dt = Pi x
/// I^-1 Pi and the kinematics dq/dt = q (0, I^-1 Pi) / 2 (a reference independent of the
/// splitting).
void rk4(Vec3& pi, Eigen::Quaterniond& q, double h, int n) {
  using V = Eigen::Matrix<double, 7, 1>;
  auto rhs = [](const V& y) {
    const Vec3 p = y.head<3>();
    const Vec3 w = p.cwiseQuotient(kMoments);
    const Eigen::Quaterniond qq(y[3], y[4], y[5], y[6]);
    const Eigen::Quaterniond dq = qq * Eigen::Quaterniond(0.0, w.x(), w.y(), w.z());
    V d;
    d.head<3>() = p.cross(w);
    d.tail<4>() << 0.5 * dq.w(), 0.5 * dq.x(), 0.5 * dq.y(), 0.5 * dq.z();
    return d;
  };
  V y;
  y << pi, q.w(), q.x(), q.y(), q.z();
  for (int k = 0; k < n; ++k) {
    const V k1 = rhs(y), k2 = rhs(y + 0.5 * h * k1), k3 = rhs(y + 0.5 * h * k2),
            k4 = rhs(y + h * k3);
    y += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  pi = y.head<3>();
  q = Eigen::Quaterniond(y[3], y[4], y[5], y[6]).normalized();
}

}  // namespace

TEST_CASE("torque-free rotation: momentum, energy, Dzhanibekov flip, stable axes",
          "[rigid_rotation][verification]") {
  const int n = 10000;
  const double h = 2e-3;
  const double lambda = std::sqrt((kMoments[1] - kMoments[0]) * (kMoments[2] - kMoments[1]) /
                                  (kMoments[0] * kMoments[2]));

  SECTION("intermediate axis flips") {
    const double delta = 1e-3;
    const Vec3 pi = kMoments[1] * Vec3(delta, 1.0, 0.0);
    const double t_pred = std::acosh(1.0 / delta) / lambda;
    const Run r = run(pi, 1, h, n);
    std::printf(
        "intermediate axis: |dL|/L = %.2e, dE/E = %.2e, ||q|-1| = %.1e, flip at %.4f s "
        "(predicted %.4f s), min Pi_2/|L| = %.4f\n",
        r.max_dL, r.max_dE, r.max_norm, r.t_flip, t_pred, r.min_pi);
    CHECK(r.max_dL < 1e-10);
    CHECK(r.max_dE < 1e-6);
    CHECK(r.max_norm < 1e-14);
    REQUIRE(r.t_flip > 0.0);
    CHECK(std::abs(r.t_flip / t_pred - 1.0) < 0.01);
    CHECK(r.min_pi < -0.99);
  }

  for (int axis : {0, 2}) {
    DYNAMIC_SECTION("stable axis " << axis) {
      const double delta = 1e-2;
      Vec3 dir = Vec3::Constant(delta);
      dir[axis] = 1.0;
      const Vec3 pi = kMoments[axis] * dir;
      const double L2 = pi.squaredNorm(), E2 = pi.dot(pi.cwiseQuotient(kMoments));
      const double s2 = axis == 0
                            ? (L2 / kMoments[0] - E2) / ((1 / kMoments[0] - 1 / kMoments[1]) * L2)
                            : (E2 - L2 / kMoments[2]) / ((1 / kMoments[1] - 1 / kMoments[2]) * L2);
      const double a_max = std::asin(std::sqrt(s2));
      const Run r = run(pi, axis, h, n);
      std::printf(
          "axis %d: |dL|/L = %.2e, dE/E = %.2e, ||q|-1| = %.1e, max angle to L %.6f rad "
          "(cone %.6f rad)\n",
          axis, r.max_dL, r.max_dE, r.max_norm, r.max_angle, a_max);
      CHECK(r.max_dL < 1e-10);
      CHECK(r.max_dE < 1e-6);
      CHECK(r.max_norm < 1e-14);
      CHECK(r.t_flip < 0.0);
      CHECK(r.max_angle <= 1.001 * a_max);
      CHECK(r.max_angle >= 0.99 * a_max);
    }
  }
}

TEST_CASE("torque-free rotation is second order", "[rigid_rotation][verification]") {
  const Vec3 pi0 = kMoments.cwiseProduct(Vec3(1.0, 0.5, -0.8));
  const double t_end = 2.0;
  Vec3 pi_ref = pi0;
  Eigen::Quaterniond q_ref = kQ0;
  rk4(pi_ref, q_ref, 1e-4, 20000);
  double err_pi[3], err_q[3];
  const double hs[3] = {0.04, 0.02, 0.01};
  for (int m = 0; m < 3; ++m) {
    const double h = hs[m];
    const int n = static_cast<int>(std::lround(t_end / h));
    Eigen::Quaterniond q = kQ0;
    Vec3 w = q * pi0.cwiseQuotient(kMoments);
    for (int k = 0; k < n; ++k) {
      const FreeRotation f = free_rotation(q, w, Vec3::Zero(), kMoments, h);
      const Eigen::Quaterniond q1 = advance_orientation(q, f.omega, h);
      w = end_angular_velocity(f, f.omega, q, q1, kMoments);
      q = q1;
    }
    const Vec3 pi = kMoments.cwiseProduct(q.conjugate() * w);
    err_pi[m] = (pi - pi_ref).norm() / pi_ref.norm();
    err_q[m] = q.angularDistance(q_ref);
  }
  for (int m = 1; m < 3; ++m) {
    const double rate_pi = std::log2(err_pi[m - 1] / err_pi[m]);
    const double rate_q = std::log2(err_q[m - 1] / err_q[m]);
    std::printf(
        "h = %.3f: body momentum error %.2e (rate %.1f), orientation error %.2e rad "
        "(rate %.1f)\n",
        hs[m], err_pi[m], rate_pi, err_q[m], rate_q);
    CHECK(rate_pi > 1.8);
    CHECK(rate_pi < 2.2);
    CHECK(rate_q > 1.8);
    CHECK(rate_q < 2.2);
  }
}
