// The local solve of one contact (normal projection then friction-cone projection with the
// contact's Delassus block), regime by regime (separate, stick, slide), against an
// independent brute-force reference: the minimum of the contact's kinetic-energy functional
//   P_n = argmin_{P_n >= 0} 1/2 W_nn P_n^2 + (U_n - u*) P_n,
//   P_t = argmin_{|P_t| <= μ P_n} 1/2 W_tt |P_t|^2 + U_t . P_t
// found by grid search, and the Coulomb conditions checked on the solution.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "contact_nscd/contact_problem.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

struct Local {
  ContactRow row;
  double w_nn, w_tt;  // the Delassus entries (1/kg)
  Vec3 v, w;
  double im, ii;
};

/// A grain against an obstacle with normal n; U_free is realised by the grain's velocity.
Local make(const Vec3& n, const Vec3& u_free, double mu, double u_target) {
  Local l;
  const double r = 0.005, m = 1.3e-3;
  l.im = 1.0 / m;
  l.ii = 1.0 / (0.4 * m * r * r);
  l.row.a = 0;
  l.row.b = -1;
  l.row.n = n.normalized();
  l.row.ra = r;
  l.w_nn = l.im;
  l.w_tt = l.im + r * r * l.ii;
  l.row.inv_w_nn = 1 / l.w_nn;
  l.row.inv_w_tt = 1 / l.w_tt;
  l.row.mu = mu;
  l.row.u_target = u_target;
  l.v = u_free;
  l.w = Vec3::Zero();
  return l;
}

enum class Regime { separate, stick, slide };

Regime classify(const Local& l, const Vec3& u_after) {
  const Vec3& n = l.row.n;
  double pn = l.row.P.dot(n);
  Vec3 pt = l.row.P - pn * n;
  Vec3 ut = u_after - u_after.dot(n) * n;
  if (pn == 0.0) return Regime::separate;
  if (ut.norm() < 1e-10) return Regime::stick;
  return Regime::slide;
  (void)pt;
}

/// Brute force: grid minimisation of the two functionals.
Vec3 brute_force(const Local& l, const Vec3& u) {
  const Vec3& n = l.row.n;
  const double un = u.dot(n);
  const Vec3 ut = u - un * n;
  const double wnn = l.w_nn, wtt = l.w_tt, ut_s = l.row.u_target;
  auto fn = [&](double p) { return 0.5 * wnn * p * p + (un - ut_s) * p; };
  double pmax = std::max(1e-12, 4 * std::abs(un - ut_s) / wnn);
  double best = 0, fbest = fn(0);
  for (int pass = 0; pass < 3; ++pass) {
    double lo = std::max(0.0, best - pmax), hi = best + pmax;
    for (int k = 0; k <= 2000; ++k) {
      double p = lo + (hi - lo) * k / 2000;
      if (fn(p) < fbest) fbest = fn(p), best = p;
    }
    pmax /= 500;
  }
  const double pn = best;
  // tangential: polar grid over the disk, then refine
  Vec3 e1 = ut.norm() > 0 ? Vec3(ut.normalized()) : n.unitOrthogonal();
  Vec3 e2 = n.cross(e1);
  auto ft = [&](const Vec3& p) { return 0.5 * wtt * p.squaredNorm() + ut.dot(p); };
  double R = l.row.mu * pn;
  Vec3 bt = Vec3::Zero();
  double fb = 0;
  double cx = 0, cy = 0, span = R;
  for (int pass = 0; pass < 4; ++pass) {
    const double x0 = cx, y0 = cy;
    for (int i = -200; i <= 200; ++i)
      for (int j = -200; j <= 200; ++j) {
        double x = x0 + span * i / 200, y = y0 + span * j / 200;
        if (x * x + y * y > R * R * (1 + 1e-15)) continue;
        Vec3 p = x * e1 + y * e2;
        if (ft(p) < fb) fb = ft(p), bt = p, cx = x, cy = y;
      }
    span /= 50;
  }
  return pn * n + bt;
}

}  // namespace

TEST_CASE("friction cone projection against brute force, regime by regime",
          "[verification][cone]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1, 1);
  int count[3] = {0, 0, 0};
  for (int trial = 0; trial < 300; ++trial) {
    Vec3 n(U(rng), U(rng), U(rng));
    Vec3 u(U(rng), U(rng), U(rng));
    double mu = 0.1 + 0.9 * (U(rng) + 1) / 2;
    double u_target = trial % 3 == 0 ? 0.0 : 0.2 * U(rng);
    Local l = make(n, u, mu, u_target);
    const Vec3 u_free = u - l.row.ra * l.w.cross(l.row.n);
    solve_contact(l.row, nullptr, &l.v, &l.w, &l.im, &l.ii);
    const Vec3 u_after = relative_velocity(l.row, &l.v, &l.w);
    const Vec3& nn = l.row.n;
    const double pn = l.row.P.dot(nn);
    const Vec3 pt = l.row.P - pn * nn;
    const Vec3 ut = u_after - u_after.dot(nn) * nn;
    Regime reg = classify(l, u_after);
    ++count[static_cast<int>(reg)];
    INFO("trial " << trial);
    // Signorini: P_n >= 0, U_n >= u*, complementary
    CHECK(pn >= 0.0);
    CHECK(u_after.dot(nn) >= u_target - 1e-12);
    CHECK(pn * (u_after.dot(nn) - u_target) == Approx(0).margin(1e-12));
    // Coulomb
    CHECK(pt.norm() <= mu * pn * (1 + 1e-12) + 1e-15);
    if (reg == Regime::slide) {
      CHECK(pt.norm() == Approx(mu * pn).epsilon(1e-12));
      CHECK(pt.normalized().dot(ut.normalized()) == Approx(-1.0).epsilon(1e-10));
    }
    if (reg == Regime::separate) CHECK(u_free.dot(nn) >= u_target);
    // brute force reference (grid resolution ~1e-6 of the impulse scale)
    Vec3 ref = brute_force(l, u_free);
    const double scale = (u_free.norm() + std::abs(u_target)) * l.row.inv_w_nn;
    CHECK((l.row.P - ref).norm() <= 1e-6 * scale);
  }
  // every regime was exercised
  CHECK(count[0] > 20);
  CHECK(count[1] > 20);
  CHECK(count[2] > 20);
}
