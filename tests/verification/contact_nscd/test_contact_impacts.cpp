// Two-sphere impacts without gravity: head-on and oblique, frictionless and frictional,
// restitution e in {0, 0.5, 0.9}. Linear and angular momentum are conserved to round-off,
// the normal relative velocity after impact is -e times the one before; grains at rest in
// contact (also under gravity on a floor, with e = 0.9) stay at rest.
#include <catch2/catch.hpp>

#include <cmath>

#include "contact_nscd/grain_system.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

struct Pair {
  GrainSystem sys{3};
  Vec3 n;  // line of centres at impact (from 1 to 0)
};

void setup(GrainSystem& sys, double e, double mu, double offset) {
  sys.settings().tol = 1e-14;
  int m = sys.laws().add_material({"glass", 2500});
  sys.laws().set(m, m, PairLaw{e, mu, 0.0});
  const double r0 = 0.005, r1 = 0.007;
  // grain 0 moving +x, grain 1 moving -x, impact parameter `offset` (m) along y
  sys.grains().add(Vec3(-0.02, 0, 0), r0, 2500, m, Vec3(1.0, 0, 0), Vec3(0, 0, 3.0));
  sys.grains().add(Vec3(0.02, offset, 0), r1, 3670, m, Vec3(-0.5, 0.1, 0));
}

Vec3 momentum(const Grains& g) {
  Vec3 p = Vec3::Zero();
  for (Index i = 0; i < g.size(); ++i) p += g.mass[i] * g.v[i];
  return p;
}
Vec3 angular_momentum(const Grains& g) {
  Vec3 l = Vec3::Zero();
  for (Index i = 0; i < g.size(); ++i)
    l += g.mass[i] * g.x[i].cross(g.v[i]) + g.w[i] / g.inv_inertia[i];
  return l;
}

}  // namespace

TEST_CASE("two-sphere impacts: momentum to round-off, restitution e", "[verification][impact]") {
  for (double e : {0.0, 0.5, 0.9})
    for (double mu : {0.0, 0.4})
      for (double offset : {0.0, 0.006}) {
        INFO("e " << e << " mu " << mu << " offset " << offset);
        GrainSystem sys(3);
        setup(sys, e, mu, offset);
        Grains& g = sys.grains();
        const Vec3 p0 = momentum(g), l0 = angular_momentum(g);
        // hit: the first step with a normal impulse; for e = 0 the gap is closed first
        // (U_n = -g/h), the velocities are matched at the next step.
        double un_before = 0, un_after = 0;
        int hit = -1;
        for (int k = 0; k < 400; ++k) {
          Index i0 = g.index_of(0), i1 = g.index_of(1);
          Vec3 v_rel = g.v[i0] - g.v[i1];
          sys.step(1e-4);
          i0 = g.index_of(0);
          i1 = g.index_of(1);
          bool pressed = false;
          Vec3 n;
          for (const auto& row : sys.rows())
            if (row.P.dot(row.n) > 0) pressed = true, n = row.n;
          if (!pressed) continue;
          double sign = g.id[sys.rows()[0].a] == 0 ? 1.0 : -1.0;  // n from grain 1 to grain 0
          n *= sign;
          Vec3 v_rel1 = g.v[i0] - g.v[i1];
          if (hit < 0) {
            hit = k;
            un_before = v_rel.dot(n);
            un_after = v_rel1.dot(n);
          } else if (e == 0.0 && k == hit + 1) {
            un_after = v_rel1.dot(n);
          }
        }
        REQUIRE(hit >= 0);
        const double pscale = g.mass[0] * 1.0;
        CHECK((momentum(g) - p0).norm() < 1e-14 * pscale);
        // |L| ~ m |x| |v| ~ pscale * 0.02 m; 400 steps of round-off
        const double lscale = pscale * 0.02;
        CHECK((angular_momentum(g) - l0).norm() < 1e-12 * lscale);
        CHECK(un_before < 0);
        if (e > 0.0) {
          CHECK(un_after == Approx(-e * un_before).margin(1e-12));
        } else {
          // perfectly inelastic: the gap closes (U_n = -g/h at the hit step), the step after
          // only closes the second-order gap left by the curved relative path; no rebound
          CHECK(un_after <= 0.0);
          CHECK(std::abs(un_after) < 1e-2 * std::abs(un_before));
        }
        // the grains never overlap
        Index i0 = g.index_of(0), i1 = g.index_of(1);
        CHECK((g.x[i0] - g.x[i1]).norm() >= g.radius[i0] + g.radius[i1] - 1e-12);
      }
}

TEST_CASE("grains at rest in contact stay at rest, also with restitution",
          "[verification][impact]") {
  for (double e : {0.0, 0.5, 0.9}) {
    INFO("e " << e);
    NscdSettings s;
    s.tol = 1e-15;  // |dU| < 1e-12 m/s
    GrainSystem sys(3, s);
    int m = sys.laws().add_material({"glass", 2500});
    int f = sys.laws().add_material({"floor", 0});
    sys.laws().set(m, m, PairLaw{e, 0.5, 0.0});
    sys.laws().set(m, f, PairLaw{e, 0.5, 0.0});
    sys.obstacles().add_plane(Vec3::Zero(), Vec3::UnitY(), sys.obstacles().add_group("floor", f));
    const double r = 0.005;
    // a column of three touching spheres on the floor and a free pair touching in mid-air
    for (int k = 0; k < 3; ++k) sys.grains().add(Vec3(0, r + 2 * r * k, 0), r, 2500, m);
    sys.grains().add(Vec3(0.1, 0.1, 0), r, 2500, m);
    sys.grains().add(Vec3(0.1 + 2 * r, 0.1, 0), r, 2500, m);
    for (int k = 0; k < 200; ++k) {
      Grains& g = sys.grains();
      for (Index i = 0; i < g.size(); ++i)
        g.force[i] = g.id[i] < 3 ? Vec3(g.mass[i] * Vec3(0, -9.81, 0)) : Vec3::Zero();
      sys.step(1e-3);
    }
    const Grains& g = sys.grains();
    for (Index i = 0; i < g.size(); ++i) {
      CHECK(g.v[i].norm() < 1e-10);
      CHECK(g.w[i].norm() < 1e-8);
    }
    CHECK(g.x[g.index_of(2)].y() == Approx(5 * r).epsilon(1e-10));
  }
}
