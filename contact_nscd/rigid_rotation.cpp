#include "contact_nscd/rigid_rotation.h"

#include <cassert>
#include <cmath>
#include <utility>

namespace sortflow::nscd {

namespace {

/// The rotation matrix of q / |q| (Shoemake's formula with s = 2 / |q|^2 where Eigen's
/// toRotationMatrix takes s = 2 for a unit q), so that the round-off |q|^2 - 1 of a
/// normalised quaternion does not stretch the rotated vectors.
Mat3 rotation_matrix(const Eigen::Quaterniond& q) {
  const double s = 2.0 / q.squaredNorm();
  const double x = q.x(), y = q.y(), z = q.z(), w = q.w();
  Mat3 R;
  R << 1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y),  //
      s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x),   //
      s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y);
  return R;
}

/// R (d o (R^T v)) for the rotation matrix R and principal moments (or inverses) d.
Vec3 rotate_scale(const Mat3& R, const Vec3& d, const Vec3& v) {
  return R * d.cwiseProduct(R.transpose() * v);
}

/// The rotation by phi (rad) about the body axis k: (cos(phi/2), sin(phi/2) e_k), and the
/// body momentum pi turned by -phi about e_k (the elementary flow keeps L = R pi).
Eigen::Quaterniond turn_about_axis(int k, double phi, Vec3& pi) {
  const double c2 = std::cos(0.5 * phi), s2 = std::sin(0.5 * phi);
  const double c = c2 * c2 - s2 * s2, s = 2.0 * s2 * c2;  // cos(phi), sin(phi)
  const int j = (k + 1) % 3, l = (k + 2) % 3;
  const double pj = pi[j], pl = pi[l];
  pi[j] = c * pj + s * pl;
  pi[l] = -s * pj + c * pl;
  Eigen::Quaterniond e(c2, 0.0, 0.0, 0.0);
  e.vec()[k] = s2;
  return e;
}

/// The body-frame rotation F of the torque-free motion with body momentum pi over h: the
/// splitting A(h/2) B(h) S(h) A(h/2) of the header (m the median moment, a/b the other axes
/// with |c_a| <= |c_b|, c_i = 1/I_i - 1/I_m).
Eigen::Quaterniond free_flow(Vec3 pi, const Vec3& moments, double h) {
  // the median moment's index (ties: the lowest index), then the two others
  const double i0 = moments[0], i1 = moments[1], i2 = moments[2];
  int m;
  if ((i0 <= i1 && i1 <= i2) || (i2 <= i1 && i1 <= i0))
    m = 1;
  else if ((i1 <= i0 && i0 <= i2) || (i2 <= i0 && i0 <= i1))
    m = 0;
  else
    m = 2;
  const double inv_m = 1.0 / moments[m];
  int a = (m + 1) % 3, b = (m + 2) % 3;
  double c_a = 1.0 / moments[a] - inv_m, c_b = 1.0 / moments[b] - inv_m;
  if (std::abs(c_a) > std::abs(c_b)) {
    std::swap(a, b);
    std::swap(c_a, c_b);
  }
  Eigen::Quaterniond f = turn_about_axis(a, 0.5 * h * c_a * pi[a], pi);
  f = f * turn_about_axis(b, h * c_b * pi[b], pi);
  f = f * rotation_quaternion((h * inv_m) * pi);  // pi unchanged
  f = f * turn_about_axis(a, 0.5 * h * c_a * pi[a], pi);
  return f;
}

}  // namespace

Mat3 world_inverse_inertia(const Mat3& R, const Vec3& inv_moments) {
  // M_ij = sum_k R_ik d_k R_jk, the upper triangle then mirrored
  Mat3 A = R;
  A.col(0) *= inv_moments[0];
  A.col(1) *= inv_moments[1];
  A.col(2) *= inv_moments[2];
  Mat3 M;
  for (int i = 0; i < 3; ++i)
    for (int j = i; j < 3; ++j) M(i, j) = M(j, i) = A.row(i).dot(R.row(j));
  return M;
}

Mat3 world_inverse_inertia(const Eigen::Quaterniond& q, const Vec3& inv_moments) {
  assert(std::abs(q.squaredNorm() - 1.0) < 1e-10);
  return world_inverse_inertia(rotation_matrix(q), inv_moments);
}

Mat3 world_inertia(const Eigen::Quaterniond& q, const Vec3& moments) {
  return world_inverse_inertia(q, moments);
}

Vec3 angular_momentum(const Eigen::Quaterniond& q, const Vec3& omega, const Vec3& moments) {
  return rotate_scale(rotation_matrix(q), moments, omega);
}

double rotational_energy(const Eigen::Quaterniond& q, const Vec3& omega, const Vec3& moments) {
  const Vec3 w_body = rotation_matrix(q).transpose() * omega;
  return 0.5 * w_body.dot(moments.cwiseProduct(w_body));
}

Eigen::Quaterniond rotation_quaternion(const Vec3& phi) {
  // cos(x), sin(x) phi / |phi| with x = |phi| / 2, by their series below x = 1e-2
  // (truncation x^6 / 720 < 2e-15: round-off)
  const double theta = phi.norm();
  const double x = 0.5 * theta;
  double c, s_over_theta;
  if (x < 1e-2) {
    const double x2 = x * x;
    c = 1.0 - x2 * (0.5 - x2 * (1.0 / 24.0));
    s_over_theta = 0.5 * (1.0 - x2 * (1.0 / 6.0 - x2 * (1.0 / 120.0)));
  } else {
    c = std::cos(x);
    s_over_theta = std::sin(x) / theta;
  }
  return Eigen::Quaterniond(c, s_over_theta * phi.x(), s_over_theta * phi.y(),
                            s_over_theta * phi.z());
}

Vec3 rotation_vector(const Eigen::Quaterniond& q) {
  // phi = 2 atan2(|v|, w) v / |v| with w >= 0 (the shorter of the two rotations q, -q);
  // atan2(s, w) / s -> 1 / w without cancellation as s -> 0
  double w = q.w();
  Vec3 v = q.vec();
  if (w < 0.0) {
    w = -w;
    v = -v;
  }
  const double s = v.norm();
  if (s == 0.0) return Vec3::Zero();
  return (2.0 * std::atan2(s, w) / s) * v;
}

FreeRotation free_rotation(const Eigen::Quaterniond& q, const Vec3& omega, const Vec3& torque,
                           const Vec3& moments, double h) {
  assert(h > 0.0 && moments.minCoeff() > 0.0);
  assert(std::abs(q.squaredNorm() - 1.0) < 1e-10);
  const Mat3 R = rotation_matrix(q);
  // body momentum after the torque impulse: Pi~ = diag(I) R^T w + h R^T T
  const Vec3 pi = moments.cwiseProduct(R.transpose() * omega) + h * (R.transpose() * torque);
  FreeRotation out;
  out.momentum = R * pi;
  out.omega = R * (rotation_vector(free_flow(pi, moments, h)) / h);
  return out;
}

Eigen::Quaterniond advance_orientation(const Eigen::Quaterniond& q, const Vec3& omega, double h) {
  const double wn = omega.norm();
  if (!(wn > 0.0)) return q;
  // the rotation by the angle wn h about w / wn: cos(x), sin(x) w / wn with x = wn h / 2,
  // by their series below x = 1e-2 (truncation x^6 / 720 < 2e-15: round-off), sincos above
  const double x = 0.5 * wn * h;
  double c, s_over_wn;
  if (x < 1e-2) {
    const double x2 = x * x;
    c = 1.0 - x2 * (0.5 - x2 * (1.0 / 24.0));
    s_over_wn = 0.5 * h * (1.0 - x2 * (1.0 / 6.0 - x2 * (1.0 / 120.0)));
  } else {
    c = std::cos(x);
    s_over_wn = std::sin(x) / wn;
  }
  const Eigen::Quaterniond dq(c, s_over_wn * omega.x(), s_over_wn * omega.y(),
                              s_over_wn * omega.z());
  return (dq * q).normalized();
}

Vec3 end_angular_velocity(const FreeRotation& free, const Vec3& omega_step,
                          const Eigen::Quaterniond& q_start, const Eigen::Quaterniond& q_end,
                          const Vec3& moments) {
  // L^{n+1} = L~ + I_w(q^n) (w^{n+1} - w_free): the contact impulses' angular momentum
  const Vec3 dw = omega_step - free.omega;
  const Vec3 L = free.momentum + rotate_scale(rotation_matrix(q_start), moments, dw);
  // w = R (R^T L / I): dividing by I, not multiplying by fl(1/I), avoids the systematic
  // round-off of I fl(1/I) != 1 in the next step's I w (a drift of |L| step after step)
  const Mat3 R = rotation_matrix(q_end);
  return R * (R.transpose() * L).cwiseQuotient(moments);
}

}  // namespace sortflow::nscd
