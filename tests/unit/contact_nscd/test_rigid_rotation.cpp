// Unit tests of the rigid-body rotation (contact_nscd/rigid_rotation.h): the world inverse
// inertia against R diag(1/I) R^T; the exponential map of a constant angular velocity over n
// steps against the rotation by n h w; a sphere-like body (equal moments) turning at constant
// w (and with a torque, the scalar path w += h T / I); an axisymmetric body against the closed
// form of its free precession (the splitting is exact for two equal moments); the momentum
// balance with a torque and a contact impulse, exact to round-off.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "contact_nscd/rigid_rotation.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

/// The angle (rad) of the rotation between two unit quaternions.
double angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b);
}

Eigen::Quaterniond random_orientation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
}

/// One torque-free step without contacts: free part, orientation, end velocity.
void free_step(Eigen::Quaterniond& q, Vec3& w, const Vec3& torque, const Vec3& moments, double h) {
  const FreeRotation f = free_rotation(q, w, torque, moments, h);
  const Eigen::Quaterniond q1 = advance_orientation(q, f.omega, h);
  w = end_angular_velocity(f, f.omega, q, q1, moments);
  q = q1;
}

}  // namespace

TEST_CASE("world inverse inertia is symmetric and equals R diag(1/I) R^T", "[rigid_rotation]") {
  std::mt19937 rng(17);
  const Vec3 moments(0.7, 2.0, 3.1);
  const Vec3 inv = moments.cwiseInverse();
  for (int k = 0; k < 20; ++k) {
    const Eigen::Quaterniond q = random_orientation(rng);
    const Mat3 R = q.toRotationMatrix();
    const Mat3 M = world_inverse_inertia(q, inv);
    const Mat3 ref = R * inv.asDiagonal() * R.transpose();
    CHECK((world_inverse_inertia(R, inv) - ref).norm() < 1e-15 * ref.norm());
    CHECK((M - ref).norm() < 2e-15 * ref.norm());
    CHECK(M == M.transpose());  // symmetric by construction, bit for bit
    const Mat3 Iw = world_inertia(q, moments);
    CHECK((Iw * M - Mat3::Identity()).norm() < 1e-14);
    // L and E from the same formulas
    const Vec3 w(0.3, -1.1, 0.4);
    CHECK((angular_momentum(q, w, moments) - Iw * w).norm() < 1e-14);
    CHECK(rotational_energy(q, w, moments) == Approx(0.5 * w.dot(Iw * w)).epsilon(1e-14));
  }
}

TEST_CASE("the exponential map and its logarithm", "[rigid_rotation]") {
  for (double angle : {0.0, 1e-12, 1e-6, 1e-3, 0.019, 0.021, 0.5, 2.0, 3.0}) {
    const Vec3 phi = angle * Vec3(0.48, -0.6, 0.64);  // a unit axis
    const Eigen::Quaterniond q = rotation_quaternion(phi);
    CHECK(std::abs(q.norm() - 1.0) < 1e-15);
    const Eigen::Quaterniond exact(Eigen::AngleAxisd(angle, Vec3(0.48, -0.6, 0.64)));
    CHECK(angle_between(q, exact) < 1e-15);
    CHECK((rotation_vector(q) - phi).norm() <= 1e-15 * std::max(1.0, angle));
    CHECK((rotation_vector(Eigen::Quaterniond(-q.coeffs())) - phi).norm() <=
          1e-15 * std::max(1.0, angle));
  }
}

TEST_CASE("the orientation update of a constant w over n steps is the rotation by n h w",
          "[rigid_rotation]") {
  const Vec3 axis = Vec3(1.0, 2.0, -2.0).normalized();
  const Eigen::Quaterniond q0(Eigen::AngleAxisd(0.4, Vec3(0.0, 0.6, 0.8)));
  const int n = 2000;
  // h |w| / 2 below and above the series threshold (1e-2)
  for (double wn : {3.0, 50.0}) {
    const Vec3 w = wn * axis;
    const double h = 1e-3;
    Eigen::Quaterniond q = q0;
    double worst_norm = 0.0;
    for (int k = 0; k < n; ++k) {
      q = advance_orientation(q, w, h);
      worst_norm = std::max(worst_norm, std::abs(q.norm() - 1.0));
    }
    const Eigen::Quaterniond exact = Eigen::Quaterniond(Eigen::AngleAxisd(n * h * wn, axis)) * q0;
    INFO("|w| = " << wn << ", angle error " << angle_between(q, exact));
    CHECK(angle_between(q, exact) < 1e-12);
    CHECK(worst_norm < 1e-14);
  }
  CHECK(advance_orientation(q0, Vec3::Zero(), 1e-3).coeffs() == q0.coeffs());
}

TEST_CASE("a sphere-like body turns at constant w; with a torque w += h T / I",
          "[rigid_rotation]") {
  const Vec3 moments(2.0, 2.0, 2.0);
  const Vec3 w0(0.3, -1.2, 0.7);
  const double h = 1e-3;
  const int n = 1000;
  const Eigen::Quaterniond q0(Eigen::AngleAxisd(1.0, Vec3(0.0, 0.0, 1.0)));
  SECTION("torque-free") {
    Eigen::Quaterniond q = q0;
    Vec3 w = w0;
    double worst_w = 0.0, worst_norm = 0.0;
    for (int k = 0; k < n; ++k) {
      free_step(q, w, Vec3::Zero(), moments, h);
      worst_w = std::max(worst_w, (w - w0).norm() / w0.norm());
      worst_norm = std::max(worst_norm, std::abs(q.norm() - 1.0));
    }
    const Eigen::Quaterniond exact =
        Eigen::Quaterniond(Eigen::AngleAxisd(n * h * w0.norm(), w0.normalized())) * q0;
    INFO("|dw|/|w| = " << worst_w << ", angle error " << angle_between(q, exact));
    CHECK(worst_w < 1e-13);  // round-off, ~3e-17 per step
    CHECK(angle_between(q, exact) < 1e-12);
    CHECK(worst_norm < 1e-14);
  }
  SECTION("constant torque") {
    const Vec3 torque(0.5, 0.0, -0.2);
    Eigen::Quaterniond q = q0;
    Vec3 w = w0, w_scalar = w0;
    for (int k = 0; k < n; ++k) {
      free_step(q, w, torque, moments, h);
      w_scalar += h * torque / moments[0];
    }
    CHECK((w - w_scalar).norm() < 1e-13 * w_scalar.norm());
  }
}

TEST_CASE("an axisymmetric body precesses as the closed form (the step is exact)",
          "[rigid_rotation]") {
  // I = (I_t, I_t, I_s) about axis s: in the body frame w turns about e_s at the rate
  // W = (I_s - I_t) / I_t w_s with w_s and the transverse magnitude constant.
  const double It = 1.0, Is = 2.5, h = 1e-2;
  const int n = 1000;
  for (int s : {2, 0}) {
    Vec3 moments = Vec3::Constant(It);
    moments[s] = Is;
    const int t1 = (s + 1) % 3, t2 = (s + 2) % 3;
    Vec3 wb = Vec3::Zero();
    wb[t1] = 0.8;
    wb[s] = 1.5;
    const Eigen::Quaterniond q0(Eigen::AngleAxisd(0.3, Vec3(1.0, 1.0, 0.0).normalized()));
    Eigen::Quaterniond q = q0;
    Vec3 w = q0 * wb;
    const double E0 = rotational_energy(q, w, moments);
    for (int k = 0; k < n; ++k) free_step(q, w, Vec3::Zero(), moments, h);
    const double W = (Is - It) / It * wb[s], t = n * h;
    Vec3 exact = Vec3::Zero();
    exact[t1] = 0.8 * std::cos(W * t);
    exact[t2] = 0.8 * std::sin(W * t);
    exact[s] = 1.5;
    const Vec3 w_body = q.conjugate() * w;
    INFO("symmetry axis " << s << ": body w " << w_body.transpose() << ", closed form "
                          << exact.transpose());
    CHECK((w_body - exact).norm() < 1e-11);
    CHECK(rotational_energy(q, w, moments) == Approx(E0).epsilon(1e-13));
  }
}

TEST_CASE("momentum balance with a torque and a contact impulse is exact", "[rigid_rotation]") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Vec3 moments(0.4, 1.3, 1.6);
  for (int k = 0; k < 20; ++k) {
    const Eigen::Quaterniond q = random_orientation(rng);
    const Vec3 w(2 * u(rng), 2 * u(rng), 2 * u(rng));
    const Vec3 torque(u(rng), u(rng), u(rng)), dL(u(rng), u(rng), u(rng));
    const double h = 1e-3;
    const FreeRotation f = free_rotation(q, w, torque, moments, h);
    const Vec3 L0 = angular_momentum(q, w, moments);
    CHECK((f.momentum - (L0 + h * torque)).norm() < 1e-14 * L0.norm());
    // the contact solve: w^{n+1} = w_free + I_w^-1(q^n) sum r x P, here sum r x P = dL
    const Vec3 w_step = f.omega + world_inverse_inertia(q, moments.cwiseInverse()) * dL;
    const Eigen::Quaterniond q1 = advance_orientation(q, w_step, h);
    const Vec3 w1 = end_angular_velocity(f, w_step, q, q1, moments);
    const Vec3 L1 = angular_momentum(q1, w1, moments);
    CHECK((L1 - (L0 + h * torque + dL)).norm() < 1e-14 * L0.norm());
    // w_free is the free motion's mean angular velocity: w + O(h)
    CHECK((f.omega - w).norm() < 10 * h * w.squaredNorm() + 2 * h * torque.norm() / 0.4);
  }
}
