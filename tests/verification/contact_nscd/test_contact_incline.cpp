// A block and a sphere on an incline (plane and triangulated), 3D and 2D: stick when
// tan θ <= μ, slide with a = g (sin θ - μ cos θ) otherwise (block), roll with a = 5/7 g sin θ
// (sphere, when tan θ <= 7/2 μ). Moreau–Jean is exact for constant accelerations, so the
// velocities are compared with the closed forms to 1e-6 relative.
#include <catch2/catch.hpp>

#include <cmath>

#include "contact_nscd/grain_system.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

constexpr double g = 9.81;

struct Incline {
  Vec3 n, s;  // normal, downhill direction
};

Incline incline(double theta) {
  return {Vec3(std::sin(theta), std::cos(theta), 0), Vec3(std::cos(theta), -std::sin(theta), 0)};
}

enum class Surface { plane, triangles, segments };

/// Velocity along the slope after `t_end` of a grain starting at rest on the incline.
Vec3 run(int dim, double theta, double mu, bool block, Surface surface, double t_end = 0.2) {
  NscdSettings s;
  s.tol = 1e-12;
  GrainSystem sys(dim, s);
  int grain = sys.laws().add_material({"grain", 2500});
  int wall = sys.laws().add_material({"wall", 0});
  sys.laws().set(grain, wall, PairLaw{0.0, mu, 0.0});
  int gr = sys.obstacles().add_group("incline", wall);
  Incline in = incline(theta);
  const double r = 0.005;
  if (surface == Surface::plane) {
    sys.obstacles().add_plane(Vec3::Zero(), in.n, gr);
  } else if (surface == Surface::triangles) {
    // A 2 x 2 patch of 8 triangles in the incline plane (the grain crosses flat edges).
    Vec3 t2(0, 0, 1);
    auto p = [&](double a, double b) { return Vec3(a * in.s + b * t2); };
    for (int i = -1; i < 3; ++i)
      for (int j = -1; j < 1; ++j) {
        double a0 = 0.1 * i, a1 = 0.1 * (i + 1), b0 = 0.1 * j, b1 = 0.1 * (j + 1);
        // n_in = (b - a) x (c - a) must point along +n: s x t2 = n? check orientation below
        sys.obstacles().add_triangle(p(a0, b0), p(a1, b0), p(a1, b1), gr,
                                     in.s.cross(t2).dot(in.n) < 0);
        sys.obstacles().add_triangle(p(a0, b0), p(a1, b1), p(a0, b1), gr,
                                     in.s.cross(t2).dot(in.n) < 0);
      }
  } else {
    for (int i = -1; i < 3; ++i) {
      Vec3 a = 0.1 * i * in.s, b = 0.1 * (i + 1) * in.s;
      // left normal of (a -> b) = n_in must be +n
      Vec3 t = (b - a).normalized();
      bool flip = Vec3(-t.y(), t.x(), 0).dot(in.n) < 0;
      sys.obstacles().add_segment(a, b, gr, flip);
    }
  }
  if (block) {
    double m = grain_mass(dim, r, 2500);
    sys.grains().add_with_mass(r * in.n + Vec3(0.02 * in.s), r, m, 1e300, grain);
  } else {
    sys.grains().add(r * in.n + Vec3(0.02 * in.s), r, 2500, grain);
  }
  const double dt = 1e-3;
  const int steps = static_cast<int>(std::lround(t_end / dt));
  for (int k = 0; k < steps; ++k) {
    Grains& gs = sys.grains();
    gs.force[0] = gs.mass[0] * Vec3(0, -g, 0);
    sys.step(dt);
    REQUIRE(sys.diagnostics().n_warnings == 0);
  }
  const Grains& gs = sys.grains();
  CHECK(std::abs(gs.v[0].dot(in.n)) < 1e-9);
  CHECK((gs.x[0] - Vec3::Zero()).dot(in.n) == Approx(r).epsilon(1e-9));
  return gs.v[0];
}

}  // namespace

TEST_CASE("block on an incline sticks when tan θ <= μ", "[verification][incline]") {
  const double mu = 0.5;
  for (double theta : {0.2, std::atan(0.999 * mu)}) {
    Vec3 v = run(3, theta, mu, true, Surface::plane);
    INFO("theta " << theta);
    CHECK(v.norm() < 1e-12);
  }
}

TEST_CASE("block on an incline slides with a = g (sin θ - μ cos θ)", "[verification][incline]") {
  for (int dim : {3, 2})
    for (double mu : {0.0, 0.3, 0.5}) {
      const double theta = 0.7;  // tan 0.7 = 0.84 > μ
      const double t = 0.2;
      const double a = g * (std::sin(theta) - mu * std::cos(theta));
      Vec3 v = run(dim, theta, mu, true, Surface::plane, t);
      INFO("dim " << dim << " mu " << mu);
      CHECK(std::abs(v.dot(incline(theta).s) - a * t) <= 1e-6 * a * t);
    }
}

TEST_CASE("sphere rolls down an incline at 5/7 g sin θ, disk at 2/3 g sin θ",
          "[verification][incline]") {
  const double theta = 0.4, mu = 0.5, t = 0.2;  // tan θ = 0.42 <= 7/2 μ
  Vec3 v3 = run(3, theta, mu, false, Surface::plane, t);
  CHECK(std::abs(v3.dot(incline(theta).s) - 5.0 / 7.0 * g * std::sin(theta) * t) <= 1e-6 * g * t);
  Vec3 v2 = run(2, theta, mu, false, Surface::plane, t);
  CHECK(std::abs(v2.dot(incline(theta).s) - 2.0 / 3.0 * g * std::sin(theta) * t) <= 1e-6 * g * t);
  // Too steep for rolling without slip: slides with a = g (sin θ - μ cos θ).
  const double steep = 1.2, mu2 = 0.2;  // tan 1.2 = 2.57 > 7/2 * 0.2
  Vec3 v4 = run(3, steep, mu2, false, Surface::plane, t);
  CHECK(std::abs(v4.dot(incline(steep).s) - g * (std::sin(steep) - mu2 * std::cos(steep)) * t) <=
        1e-6 * g * t);
}

TEST_CASE("triangulated and segmented inclines give the same closed forms",
          "[verification][incline]") {
  const double theta = 0.7, mu = 0.3, t = 0.2;
  const double a = g * (std::sin(theta) - mu * std::cos(theta));
  Vec3 v = run(3, theta, mu, true, Surface::triangles, t);
  CHECK(std::abs(v.dot(incline(theta).s) - a * t) <= 1e-6 * a * t);
  Vec3 v2 = run(2, theta, mu, true, Surface::segments, t);
  CHECK(std::abs(v2.dot(incline(theta).s) - a * t) <= 1e-6 * a * t);
  const double th2 = 0.4;  // rolling sphere across flat triangle edges
  Vec3 v3 = run(3, th2, 0.5, false, Surface::triangles, t);
  CHECK(std::abs(v3.dot(incline(th2).s) - 5.0 / 7.0 * g * std::sin(th2) * t) <= 1e-6 * g * t);
}
