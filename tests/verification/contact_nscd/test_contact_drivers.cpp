// Kinematic drivers. A grain dropped on a conveyor belt (a fixed plane with a surface
// velocity V): a non-rotating block reaches V after V/(μ g); a free sphere ends rolling at
// 2/7 V (angular momentum about the contact point in the belt frame: 5/7 of -V), and with
// rolling resistance the rolling decays until it is carried at V. A grain on a plate
// vibrating at 50 Hz along a direction 25° from the plate (throw number > 1) is conveyed in
// the direction of the vibration's tangential component, at a speed of the order of A ω cos β.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "contact_nscd/grain_system.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

constexpr double g = 9.81;

struct Setup {
  std::unique_ptr<GrainSystem> sys;
};

std::unique_ptr<GrainSystem> belt_system(double mu, double mu_r, Vec3 belt_v, bool block) {
  NscdSettings s;
  s.tol = 1e-12;
  auto sys = std::make_unique<GrainSystem>(3, s);
  int m = sys->laws().add_material({"grain", 2500});
  int b = sys->laws().add_material({"belt", 0});
  sys->laws().set(m, b, PairLaw{0.0, mu, mu_r});
  int gb = sys->obstacles().add_group("belt", b, std::make_unique<SurfaceVelocityDriver>(belt_v));
  sys->obstacles().add_plane(Vec3::Zero(), Vec3::UnitY(), gb);
  const double r = 0.004;
  if (block)
    sys->grains().add_with_mass(Vec3(0, r, 0), r, 1e-3, 1e300, m);
  else
    sys->grains().add(Vec3(0, r, 0), r, 2500, m);
  return sys;
}

void run(GrainSystem& sys, double t_end, double dt) {
  const long n = std::lround(t_end / dt);
  for (long k = 0; k < n; ++k) {
    Grains& gr = sys.grains();
    for (Index i = 0; i < gr.size(); ++i) gr.force[i] = gr.mass[i] * Vec3(0, -g, 0);
    sys.step(dt);
  }
}

}  // namespace

TEST_CASE("a grain on a conveyor belt is carried", "[verification][belt]") {
  const Vec3 V(1.3, 0, 0);
  const double mu = 0.4;
  SECTION("block reaches the belt speed after V/(μ g)") {
    auto sys = belt_system(mu, 0.0, V, true);
    const double t_star = V.x() / (mu * g);
    run(*sys, 0.5 * t_star, 1e-4);
    // sliding phase: v = μ g t
    CHECK(sys->grains().v[0].x() ==
          Approx(mu * g * std::lround(0.5 * t_star / 1e-4) * 1e-4).epsilon(1e-9));
    run(*sys, t_star, 1e-4);
    CHECK(std::abs(sys->grains().v[0].x() - V.x()) < 1e-9);
    CHECK(std::abs(sys->grains().v[0].z()) < 1e-12);
  }
  SECTION("free sphere ends rolling at 2/7 V") {
    auto sys = belt_system(mu, 0.0, V, false);
    run(*sys, 0.3, 1e-4);
    CHECK(sys->grains().v[0].x() == Approx(2.0 / 7.0 * V.x()).epsilon(1e-9));
    // no slip at the contact point relative to the belt
    const Grains& gr = sys->grains();
    Vec3 u = gr.v[0] + gr.w[0].cross(Vec3(0, -gr.radius[0], 0)) - V;
    CHECK(u.norm() < 1e-9);
  }
  SECTION("sphere with rolling resistance reaches the belt speed") {
    auto sys = belt_system(mu, 0.05, V, false);
    run(*sys, 4.0, 1e-3);
    const Grains& gr = sys->grains();
    CHECK(gr.v[0].x() == Approx(V.x()).epsilon(1e-6));
    CHECK(gr.w[0].norm() < 1e-6);
  }
}

TEST_CASE("a grain on a vibrating plate is conveyed", "[verification][belt]") {
  // a laboratory sorter's feeder: 50 Hz, 25° vibration angle, amplitude 0.3 mm.
  const double f = 50, A = 3e-4, beta = 25 * std::numbers::pi / 180;
  const double omega = 2 * std::numbers::pi * f;
  const Vec3 dir(std::cos(beta), std::sin(beta), 0);
  const double throw_number = A * omega * omega * std::sin(beta) / g;
  REQUIRE(throw_number > 1.0);
  for (bool block : {true, false}) {
    INFO("block " << block);
    NscdSettings s;
    s.tol = 1e-9;
    s.n_min = 2;  // sub-step 1e-4 s = T/200
    GrainSystem sys(3, s);
    int m = sys.laws().add_material({"grain", 823});
    int p = sys.laws().add_material({"plate", 0});
    sys.laws().set(m, p, PairLaw{0.0, 0.5, block ? 0.0 : 0.02});
    int gp = sys.obstacles().add_group("plate", p, std::make_unique<OscillationDriver>(f, A, dir));
    sys.obstacles().add_plane(Vec3::Zero(), Vec3::UnitY(), gp);
    const double r = 0.0025;
    if (block)
      sys.grains().add_with_mass(Vec3(0, r, 0), r, 5e-5, 1e300, m);
    else
      sys.grains().add(Vec3(0, r, 0), r, 823, m);
    run(sys, 0.3, 2e-4);  // transient
    const double x0 = sys.grains().x[0].x();
    run(sys, 0.6, 2e-4);
    const double v_mean = (sys.grains().x[0].x() - x0) / 0.6;
    const double v_scale = A * omega * std::cos(beta);
    WARN("block " << block << ": transport speed " << v_mean << " m/s = " << v_mean / v_scale
                  << " A ω cos β; throw number " << throw_number);
    CHECK(v_mean > 0.2 * v_scale);
    CHECK(v_mean < 1.5 * v_scale);
    CHECK(std::abs(sys.grains().x[0].z()) < 1e-9);
    CHECK(sys.grains().x[0].y() > r - 1e-6);  // never below the plate's mean level by > tol
  }
}
