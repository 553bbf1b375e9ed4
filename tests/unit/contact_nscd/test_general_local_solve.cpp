// The exact local solve with a full 3×3 Delassus block (general_local_solve.h), regime by
// regime: against the classical sphere projection when the block is isotropic (where that
// projection is exact), and against the local laws themselves (complementarity, the cone, the
// slip opposing the friction) for coupled blocks drawn at random.
#include <catch2/catch.hpp>

#include <random>

#include "contact_nscd/general_local_solve.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

/// A random symmetric positive definite block with a condition number up to ~50.
Mat3 random_spd(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Mat3 a;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) a(i, j) = u(rng);
  return a * a.transpose() + 0.05 * Mat3::Identity();
}

}  // namespace

TEST_CASE("an isotropic block gives the sphere projection", "[local_solve]") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0), m(0.0, 1.0);
  for (int k = 0; k < 2000; ++k) {
    LocalProblem3 p;
    const double wnn = 0.5 + m(rng), wtt = wnn + m(rng);
    p.W = Mat3::Zero();
    p.W(0, 0) = wnn;
    p.W(1, 1) = p.W(2, 2) = wtt;
    p.u_free = Vec3(u(rng), u(rng), u(rng));
    p.u_target = 0.2 * u(rng);
    p.mu = m(rng);
    // the sphere path: P_n = max(0, (u* - U_n)/W_nn), P_t = the cone's projection of -U_t/W_tt
    const double pn = std::max(0.0, (p.u_target - p.u_free.x()) / wnn);
    Eigen::Vector2d pt(-p.u_free.y() / wtt, -p.u_free.z() / wtt);
    if (pt.norm() > p.mu * pn) pt *= p.mu * pn / pt.norm();
    const LocalSolution3 s = solve_local_contact(p);
    CHECK(s.P.x() == Approx(pn).margin(1e-13));
    CHECK(s.P.y() == Approx(pt.x()).margin(1e-12));
    CHECK(s.P.z() == Approx(pt.y()).margin(1e-12));
  }
}

TEST_CASE("a coupled block: every regime satisfies the local laws", "[local_solve]") {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0), m(0.0, 1.2);
  int n[3] = {0, 0, 0};
  double worst = 0.0;
  for (int k = 0; k < 5000; ++k) {
    LocalProblem3 p;
    p.W = random_spd(rng);
    p.u_free = Vec3(u(rng), u(rng), u(rng));
    p.u_target = 0.1 * u(rng);
    p.mu = m(rng);
    const LocalSolution3 s = solve_local_contact(p);
    ++n[static_cast<int>(s.regime)];
    REQUIRE(s.exact);
    // Velocities are O(1) m/s here: the laws hold to 1e-9 m/s (bisection to machine precision
    // in θ, then one evaluation; the residual's scale is |U| ~ 1).
    const double r = local_law_residual(p, s.P);
    worst = std::max(worst, r);
    if (r >= 1e-9) {
      INFO("W = " << p.W << "\nU_f = " << p.u_free.transpose() << ", u* = " << p.u_target
                  << ", mu = " << p.mu << "\nP = " << s.P.transpose() << ", regime "
                  << static_cast<int>(s.regime) << "\nU = " << (p.u_free + p.W * s.P).transpose());
      REQUIRE(r < 1e-9);
    }
  }
  INFO("separating " << n[0] << ", sticking " << n[1] << ", sliding " << n[2] << ", worst "
                     << worst);
  CHECK(n[0] > 100);
  CHECK(n[1] > 100);
  CHECK(n[2] > 100);
}

TEST_CASE("sliding on a coupled block: the slip is opposite to the friction force",
          "[local_solve]") {
  LocalProblem3 p;
  p.W << 2.0, 0.6, -0.3,  //
      0.6, 3.0, 0.4,      //
      -0.3, 0.4, 2.5;
  p.u_free = Vec3(-1.0, 2.0, 0.5);  // approaching and slipping fast: it must slide
  p.u_target = 0.0;
  p.mu = 0.3;
  const LocalSolution3 s = solve_local_contact(p);
  REQUIRE(s.regime == LocalRegime::sliding);
  const Vec3 U = p.u_free + p.W * s.P;
  CHECK(U.x() == Approx(0.0).margin(1e-12));  // the contact closes exactly
  const Eigen::Vector2d pt(s.P.y(), s.P.z()), ut(U.y(), U.z());
  CHECK(pt.norm() == Approx(p.mu * s.P.x()).epsilon(1e-12));  // on the cone
  CHECK(ut.normalized().dot(pt.normalized()) == Approx(-1.0).epsilon(1e-10));
}
