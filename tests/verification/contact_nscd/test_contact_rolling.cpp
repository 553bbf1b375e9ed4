// A sphere (disk) launched sliding without spin on a horizontal plane: friction decelerates
// it at μ g while the spin grows, until rolling without slip at t* = 2 v0 / (7 μ g) with
// v = 5/7 v0 (3D; disk: t* = v0 / (3 μ g), v = 2/3 v0), then it rolls at constant speed.
#include <catch2/catch.hpp>

#include <cmath>

#include "contact_nscd/grain_system.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

constexpr double g = 9.81;

struct Result {
  double v_half;   // speed at t*/2
  double t_roll;   // first time the contact point stopped slipping
  double v_final;  // speed at the end
  double slip_final;
};

Result run(int dim, double v0, double mu, double t_end) {
  NscdSettings s;
  s.tol = 1e-12;
  GrainSystem sys(dim, s);
  int grain = sys.laws().add_material({"grain", 2500});
  int wall = sys.laws().add_material({"floor", 0});
  sys.laws().set(grain, wall, PairLaw{0.0, mu, 0.0});
  sys.obstacles().add_plane(Vec3::Zero(), Vec3::UnitY(), sys.obstacles().add_group("floor", wall));
  const double r = 0.005;
  sys.grains().add(Vec3(0, r, 0), r, 2500, grain, Vec3(v0, 0, 0));
  const double dt = 1e-4;
  const double t_star = (dim == 3 ? 2.0 / 7.0 : 1.0 / 3.0) * v0 / (mu * g);
  Result res{0, -1, 0, 0};
  const int steps = static_cast<int>(std::lround(t_end / dt));
  const int half = static_cast<int>(std::lround(0.5 * t_star / dt));
  for (int k = 1; k <= steps; ++k) {
    Grains& gs = sys.grains();
    gs.force[0] = gs.mass[0] * Vec3(0, -g, 0);
    sys.step(dt);
    // contact-point velocity v + w x (-r e_y)
    double slip = (gs.v[0] + gs.w[0].cross(Vec3(0, -r, 0))).norm();
    if (k == half) res.v_half = gs.v[0].x();
    if (res.t_roll < 0 && slip < 1e-9) res.t_roll = k * dt;
    res.slip_final = slip;
  }
  res.v_final = sys.grains().v[0].norm();
  return res;
}

}  // namespace

TEST_CASE("sliding sphere ends rolling at 5/7 v0 after 2 v0/(7 μ g)", "[verification][rolling]") {
  const double v0 = 1.0, mu = 0.3;
  const double t_star = 2.0 * v0 / (7.0 * mu * g);
  Result r = run(3, v0, mu, 2.0 * t_star);
  CHECK(r.v_half == Approx(v0 - mu * g * 0.5 * t_star).epsilon(1e-3));
  CHECK(std::abs(r.v_half - (v0 - mu * g * std::lround(0.5 * t_star / 1e-4) * 1e-4)) < 1e-9);
  CHECK(std::abs(r.t_roll - t_star) <= 1e-4);  // within one step
  CHECK(std::abs(r.v_final - 5.0 / 7.0 * v0) < 1e-9);
  CHECK(r.slip_final < 1e-9);
}

TEST_CASE("sliding disk ends rolling at 2/3 v0 after v0/(3 μ g)", "[verification][rolling]") {
  const double v0 = 0.8, mu = 0.4;
  const double t_star = v0 / (3.0 * mu * g);
  Result r = run(2, v0, mu, 2.0 * t_star);
  CHECK(std::abs(r.v_half - (v0 - mu * g * std::lround(0.5 * t_star / 1e-4) * 1e-4)) < 1e-9);
  CHECK(std::abs(r.t_roll - t_star) <= 1e-4);
  CHECK(std::abs(r.v_final - 2.0 / 3.0 * v0) < 1e-9);
  CHECK(r.slip_final < 1e-9);
}
