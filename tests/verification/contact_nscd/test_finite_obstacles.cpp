// Finite obstacles (plates, one-sided walls, cylinders; obstacles.h) against closed forms.
// Gravity -z, the grain of radius r = 4 mm, the step dt = 1e-4 s (one sub-step: 8 v dt / r < 1
// for every speed here), the velocity solve's tol 1e-12 m. Tolerances, stated before the runs:
//  (a) a sphere set down on a belt plate (surface velocity V = 1.3 m/s, μ = 0.4) slips with
//      v = μ g t, ω r = 5/2 μ g t until t* = 2V/(7 μ g) = 94.7 ms, then rolls at 2V/7: t* to
//      1 % (the slip ends within one step, dt / t* = 1e-3), the rolling speed to 1e-9 relative
//      (Moreau–Jean is exact for constant accelerations, as on the infinite belt plane).
//      With rolling resistance μ_r = 0.05 the torque μ_r r N opposes ω: slipping ends at
//      t* = 2V/(g (7μ - 5μ_r)) with v* = μ g t*, then the rolling sphere accelerates at
//      a = 5/7 μ_r g (no slip: m a = F, I a / r = μ_r r m g - r F) until v = V at
//      t_V = t* + (V - v*)/a: t*, the rate and t_V to 1 % (step quantisation as above); then
//      it is carried at V (ω = 0) to 1e-6 relative.
//  (b) a flat-based cluster block (2 x 2 x 1 spheres of r = 2 mm, 3.6 mm apart, μ = 0.4 < its
//      tipping limit 0.9) on the belt plate reaches V after V/(μ g) = 331 ms: v = μ g t at
//      t*/2 to 1e-6 relative, the time it reaches V to 1 %, then v = V to 1e-6 relative.
//  (c) a sphere carried at the belt's speed V = 0.5 m/s off the plate's head edge flies free;
//      the symplectic Euler positions of a free grain lie exactly on the parabola through
//      x_f with velocity v_f + g h/2 (the step velocity lags by half a step): once free, every
//      position to 1e-6 of the distance flown (it is round-off, ~1e-12); it leaves with v_x = V
//      to 1e-3 (the rim contact at v² / r = 62 g barely holds it) and no lateral velocity.
//      The same over a head pulley (R = 5 cm turning at V/R, V² / (R + r) = 0.46 g): it rides
//      over the pulley (leaves > 0.1 rad past the top), then the parabola to 1e-6.
//  (d) a block resting on a plate oscillating along z at f = 10 Hz with corner amplitudes
//      (0.2, 1.0, 0.5, 0.8) mm (throw number A ω² / g <= 0.40: it stays in contact) moves with
//      the bilinear amplitude at its position: z - r = A(x, y) sin(2π f t) to 1e-9 m at every
//      step (the end-of-step gap is closed to the solver's tol; the plate's velocity over a
//      step is its exact mean velocity).
//  (e) a frictionless sphere released at rest on the rim of a plate edge, and on the end rim
//      of a cylinder, at 30° from the vertical: its contact normal is (x - m)/|x - m|, m the
//      rim point, to 1e-12, and the normal force m g cos 30° to 1e-6 relative (at rest the
//      rim carries the normal part of the weight; the centripetal term is zero).
//  (f) a two-sided plate holds one sphere above it (gravity -z) and one below (pushed +z):
//      after 0.1 s both rest at ±r from it to 1e-9 m, each contact carrying m g to 1e-6.
//  (g) a one-sided wall (front +z) passes a sphere coming from behind at 0.5 m/s: no force
//      while its centre is behind (velocity unchanged exactly), and it ends in front.
//  (h) a plate pushed into a sphere at 2 m/s is never missed by the Verlet rule: the pushed
//      sphere overlaps the plate by < 1e-6 m at every step and ends moving with it (e = 0) to
//      1e-9 relative; the plate's speed enters the sub-step rule (4 sub-steps of a 1 ms step).
//  (i) a block on top of a cylinder turning at ω about its axis (rotation driver) is dragged
//      by the surface velocity ω R: v_x = μ g t at t = 0.2 t* to 1 % (it slides off the top
//      by 0.05 mm, tilting the normal by 1e-3: a g t² / (6 R) ~ 1e-3 relative change).
#include <catch2/catch.hpp>

#include <cmath>
#include <memory>
#include <numbers>

#include "contact_nscd/cluster_shape.h"
#include "contact_nscd/grain_system.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

constexpr double g = 9.81;
constexpr double r = 0.004;
constexpr double dt = 1e-4;

struct Scene {
  std::unique_ptr<GrainSystem> sys;
  int grain = 0, wall = 0;
  Vec3 gravity{0, 0, -g};
  explicit Scene(double mu, double mu_r = 0.0, double tol = 1e-12) {
    NscdSettings s;
    s.tol = tol;
    sys = std::make_unique<GrainSystem>(3, s);
    grain = sys->laws().add_material({"grain", 2500});
    wall = sys->laws().add_material({"wall", 0});
    sys->laws().set(grain, wall, PairLaw{0.0, mu, mu_r});
    sys->laws().set(grain, grain, PairLaw{0.0, mu, mu_r});
  }
  int group(const std::string& name, std::unique_ptr<KinematicDriver> d = nullptr) {
    return sys->obstacles().add_group(name, wall, std::move(d));
  }
  void step() {
    Grains& gr = sys->grains();
    for (Index i = 0; i < gr.size(); ++i) gr.force[i] = gr.mass[i] * gravity;
    sys->step(dt);
    REQUIRE(sys->diagnostics().n_warnings == 0);
  }
  void run(double t) {
    for (long k = std::lround(t / dt); k > 0; --k) step();
  }
  double t() const { return sys->time(); }
};

/// A belt plate in z = 0 over [-0.05, x_end] x [-0.05, 0.05] moving its surface at (V, 0, 0).
int belt_plate(Scene& s, double V, double x_end = 0.3) {
  const int gb = s.group("belt", std::make_unique<SurfaceVelocityDriver>(Vec3(V, 0, 0)));
  s.sys->obstacles().add_plate(Vec3(-0.05, -0.05, 0), Vec3(x_end + 0.05, 0, 0), Vec3(0, 0.1, 0),
                               0.0, gb);
  return gb;
}

/// The slip speed of a sphere on the belt (contact point relative to the belt surface).
double slip(const Grains& gr, double V) {
  return (gr.v[0] + gr.w[0].cross(Vec3(0, 0, -gr.radius[0])) - Vec3(V, 0, 0)).norm();
}

/// The time at which f() first turns true, stepping (at most t_max).
template <class F>
double time_until(Scene& s, double t_max, F&& f) {
  while (s.t() < t_max) {
    s.step();
    if (f()) return s.t();
  }
  return 1e300;
}

}  // namespace

TEST_CASE("a sphere on a finite belt plate slips, then rolls at 2V/7",
          "[verification][finite][belt]") {
  const double V = 1.3, mu = 0.4;
  Scene s(mu);
  belt_plate(s, V);
  s.sys->grains().add(Vec3(0, 0, r), r, 2500, s.grain);
  const double t_star = 2 * V / (7 * mu * g);
  const double t_roll = time_until(s, 0.2, [&] { return slip(s.sys->grains(), V) < 1e-9 * V; });
  INFO("rolling from " << t_roll << " s, closed form " << t_star);
  CHECK(t_roll == Approx(t_star).epsilon(0.01));
  s.run(0.1);
  CHECK(s.sys->grains().v[0].x() == Approx(2.0 / 7.0 * V).epsilon(1e-9));
  CHECK(std::abs(s.sys->grains().x[0].z() - r) < 1e-9);
}

TEST_CASE("with rolling resistance it then approaches V at 5/7 mu_r g",
          "[verification][finite][belt]") {
  const double V = 1.3, mu = 0.4, mu_r = 0.05;
  Scene s(mu, mu_r);
  belt_plate(s, V, 5.0);  // it rolls ~2.5 m before it is carried at V
  s.sys->grains().add(Vec3(0, 0, r), r, 2500, s.grain);
  const double t_star = 2 * V / (g * (7 * mu - 5 * mu_r)), v_star = mu * g * t_star;
  const double a = 5.0 / 7.0 * mu_r * g, t_v = t_star + (V - v_star) / a;
  const Grains& gr = s.sys->grains();
  const double t_roll = time_until(s, 0.2, [&] { return slip(gr, V) < 1e-9 * V; });
  CHECK(t_roll == Approx(t_star).epsilon(0.01));
  CHECK(gr.v[0].x() == Approx(v_star).epsilon(0.01));
  const double t1 = t_roll + 0.2, v1 = (s.run(0.2), gr.v[0].x());
  const double t2 = t1 + 0.4, v2 = (s.run(0.4), gr.v[0].x());
  const double rate = (v2 - v1) / (t2 - t1);
  INFO("t* " << t_roll << " (" << t_star << "), rolling acceleration " << rate << " (" << a << ")");
  CHECK(rate == Approx(a).epsilon(0.01));
  const double t_reach = time_until(s, 2 * t_v, [&] { return gr.v[0].x() > V * (1 - 1e-6); });
  WARN("rolling resistance " << mu_r << ": carried at V from " << t_reach << " s, closed form "
                             << t_v);
  CHECK(t_reach == Approx(t_v).epsilon(0.01));
  s.run(0.1);  // then carried at V (the step reaching V may overshoot by up to a dt)
  CHECK(gr.v[0].x() == Approx(V).epsilon(1e-6));
  CHECK(gr.w[0].norm() * r < 1e-6 * V);
}

TEST_CASE("a flat-based cluster block on a belt plate reaches V after V/(mu g)",
          "[verification][finite][belt][cluster]") {
  const double V = 1.3, mu = 0.4, rb = 0.002, sp = 1.8 * rb;
  Scene s(mu);
  belt_plate(s, V, 0.6);
  Members m;
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) m.push_back({Vec3((i - 0.5) * sp, (j - 0.5) * sp, rb), rb});
  const ClusterShape shape = make_cluster_shape("block", m);
  s.sys->add_cluster(shape.input_centroid, Eigen::Quaterniond(shape.body_to_input),
                     s.sys->add_shape(shape), 2500, s.grain);
  const double t_star = V / (mu * g);
  const Grains& gr = s.sys->grains();
  s.run(0.5 * t_star);
  CHECK(gr.v[0].x() == Approx(mu * g * s.t()).epsilon(1e-6));
  const double t_reach = time_until(s, 2 * t_star, [&] { return gr.v[0].x() > V * (1 - 1e-9); });
  CHECK(t_reach == Approx(t_star).epsilon(0.01));
  s.run(0.05);
  CHECK(gr.v[0].x() == Approx(V).epsilon(1e-6));
  CHECK(gr.w[0].norm() < 1e-6);
}

TEST_CASE("a sphere leaving the belt's head end flies on the ballistic parabola",
          "[verification][finite][belt]") {
  const double V = 0.5;
  Scene s(0.4);
  belt_plate(s, V, 0.0);  // head edge at x = 0
  s.sys->grains().add(Vec3(-0.02, 0, r), r, 2500, s.grain);
  s.sys->grains().v[0] = Vec3(V, 0, 0);
  const Grains& gr = s.sys->grains();
  const double t_free =
      time_until(s, 0.2, [&] { return gr.x[0].x() > 0 && s.sys->diagnostics().n_contacts == 0; });
  REQUIRE(t_free < 0.2);
  REQUIRE(s.sys->diagnostics().n_substeps == 1);
  const Vec3 xf = gr.x[0], uf = gr.v[0] + 0.5 * dt * s.gravity;
  INFO("free at " << t_free << " s, x " << xf.transpose() << ", v " << gr.v[0].transpose());
  CHECK(gr.v[0].x() == Approx(V).epsilon(1e-3));
  CHECK(std::abs(gr.v[0].y()) < 1e-12);
  double worst = 0.0;
  for (int k = 1; k <= 1000; ++k) {
    s.step();
    const double tau = s.t() - t_free;
    const Vec3 parabola = xf + uf * tau + 0.5 * s.gravity * tau * tau;
    worst = std::max(worst, (gr.x[0] - parabola).norm() / (gr.x[0] - xf).norm());
  }
  WARN("ballistic flight over 0.1 s: largest relative deviation from the parabola " << worst);
  CHECK(worst < 1e-6);
}

TEST_CASE("a sphere carried over the head pulley flies on the ballistic parabola",
          "[verification][finite][belt]") {
  // the belt's top ends at x = 0 on a pulley of R = 5 cm turning with it (ω R = V): at
  // V² / (R + r) = 0.46 g the sphere rides over the pulley before it leaves
  const double V = 0.5, R = 0.05;
  Scene s(0.4);
  belt_plate(s, V, 0.0);
  const int gp =
      s.group("pulley", std::make_unique<RotationDriver>(Vec3(0, V / R, 0), Vec3(0, 0, -R)));
  s.sys->obstacles().add_cylinder(Vec3(0, 0, -R), Vec3::UnitY(), 0.1, R, true, gp);
  s.sys->grains().add(Vec3(-0.02, 0, r), r, 2500, s.grain);
  s.sys->grains().v[0] = Vec3(V, 0, 0);
  const Grains& gr = s.sys->grains();
  const double t_free = time_until(
      s, 0.5, [&] { return gr.x[0].x() > 0.01 && s.sys->diagnostics().n_contacts == 0; });
  REQUIRE(t_free < 0.5);
  REQUIRE(s.sys->diagnostics().n_substeps == 1);
  const Vec3 xf = gr.x[0], uf = gr.v[0] + 0.5 * dt * s.gravity;
  const double angle = std::atan2(xf.x(), xf.z() + R);
  // reported, not asserted: a frictionless point mass would leave at cos θ = (V²/(g ρ) + 2)/3
  const double rho = R + r, theta_pm = std::acos((V * V / (g * rho) + 2) / 3);
  WARN("leaves the pulley at " << angle * 180 / std::numbers::pi
                               << " deg from the top (a sliding point mass: "
                               << theta_pm * 180 / std::numbers::pi << " deg), v "
                               << gr.v[0].transpose());
  CHECK(angle > 0.1);  // it rode over the pulley (at 0.46 g it cannot leave at the top)
  double worst = 0.0;
  for (int k = 1; k <= 1000; ++k) {
    s.step();
    const double tau = s.t() - t_free;
    const Vec3 parabola = xf + uf * tau + 0.5 * s.gravity * tau * tau;
    worst = std::max(worst, (gr.x[0] - parabola).norm() / (gr.x[0] - xf).norm());
  }
  CHECK(worst < 1e-6);
}

TEST_CASE("a plate with four corner amplitudes moves each point with the bilinear amplitude",
          "[verification][finite][oscillation]") {
  const double f = 10, L1 = 0.1, L2 = 0.08;
  const std::array<double, 4> A{2e-4, 1e-3, 5e-4, 8e-4};
  Scene s(0.5);
  auto drv = std::make_unique<OscillationDriver>(f, 0.0, Vec3::UnitZ());
  drv->set_corner_amplitudes(Vec3::Zero(), Vec3::UnitX(), L1, Vec3::UnitY(), L2, A);
  const int gp = s.group("feeder", std::move(drv));
  s.sys->obstacles().add_plate(Vec3::Zero(), Vec3(L1, 0, 0), Vec3(0, L2, 0), 0.0, gp);
  const std::vector<Vec3> at{{0.025, 0.02, r}, {0.07, 0.06, r}};
  std::vector<double> amp;
  for (const Vec3& p : at) {
    s.sys->grains().add_with_mass(p, r, 1e-3, 1e300, s.grain);
    const double u = p.x() / L1, w = p.y() / L2;
    amp.push_back((1 - u) * (1 - w) * A[0] + u * (1 - w) * A[1] + (1 - u) * w * A[2] +
                  u * w * A[3]);
  }
  const double omega = 2 * std::numbers::pi * f;
  REQUIRE(A[1] * omega * omega / g < 1.0);
  double worst = 0.0;
  for (int k = 0; k < 2000; ++k) {
    s.step();
    for (std::size_t i = 0; i < at.size(); ++i)
      worst = std::max(worst,
                       std::abs(s.sys->grains().x[i].z() - r - amp[i] * std::sin(omega * s.t())));
  }
  INFO("largest deviation from A(x, y) sin(2 pi f t): " << worst << " m");
  CHECK(worst < 1e-9);
}

TEST_CASE("a sphere on the rim of a plate or a cylinder gets the rim's normal",
          "[verification][finite][rim]") {
  const double phi = std::numbers::pi / 6;
  for (bool cylinder : {false, true}) {
    INFO((cylinder ? "cylinder end rim" : "plate edge"));
    Scene s(0.0);
    const int gp = s.group("edge");
    Vec3 m;  // the rim point under the sphere
    if (cylinder) {
      s.sys->obstacles().add_cylinder(Vec3::Zero(), Vec3::UnitY(), 0.05, 0.02, true, gp);
      m = Vec3(0, 0.025, 0.02);
    } else {
      s.sys->obstacles().add_plate(Vec3(-0.1, -0.05, 0), Vec3(0.1, 0, 0), Vec3(0, 0.1, 0), 0.0, gp);
      m = Vec3::Zero();
    }
    const Vec3 off =
        cylinder ? Vec3(0, std::sin(phi), std::cos(phi)) : Vec3(std::sin(phi), 0, std::cos(phi));
    s.sys->grains().add(m + r * off, r, 2500, s.grain);
    const Vec3 x0 = s.sys->grains().x[0];
    const double weight = s.sys->grains().mass[0] * g;
    s.step();
    const auto net = s.sys->contact_network();
    REQUIRE(net.size() == 1);
    CHECK((net[0].normal - (x0 - m).normalized()).norm() < 1e-12);
    CHECK(net[0].normal_force == Approx(weight * std::cos(phi)).epsilon(1e-6));
    const ObstacleContact c = s.sys->obstacles().contact(ContactKind::finite, 0, x0, r);
    CHECK((c.q - m).norm() < 1e-15);
    CHECK(std::abs(c.gap) < 1e-15);
  }
}

TEST_CASE("a two-sided plate holds grains on both sides; a one-sided wall passes them from behind",
          "[verification][finite][sides]") {
  SECTION("plate") {
    Scene s(0.3);
    const int gp = s.group("plate");
    s.sys->obstacles().add_plate(Vec3(-0.05, -0.05, 0), Vec3(0.1, 0, 0), Vec3(0, 0.1, 0), 0.0, gp);
    s.sys->grains().add(Vec3(0, 0, r + 1e-4), r, 2500, s.grain);
    s.sys->grains().add(Vec3(0.02, 0, -r - 1e-4), r, 2500, s.grain);
    for (long k = 0; k < 1000; ++k) {  // the one below is pushed up (gravity +z for it)
      Grains& gr = s.sys->grains();
      gr.force[0] = gr.mass[0] * s.gravity;
      gr.force[1] = -gr.mass[1] * s.gravity;
      s.sys->step(dt);
    }
    const Grains& gr = s.sys->grains();
    CHECK(std::abs(gr.x[0].z() - r) < 1e-9);
    CHECK(std::abs(gr.x[1].z() + r) < 1e-9);
    const auto net = s.sys->contact_network();
    REQUIRE(net.size() == 2);
    for (const auto& c : net) {
      CHECK(c.normal_force == Approx(gr.mass[0] * g).epsilon(1e-6));
      CHECK(std::abs(std::abs(c.normal.z()) - 1) < 1e-12);
    }
  }
  SECTION("wall") {
    Scene s(0.3);
    s.gravity.setZero();
    const int gw = s.group("wall");
    s.sys->obstacles().add_wall(Vec3(-0.05, -0.05, 0), Vec3(0.1, 0, 0), Vec3(0, 0.1, 0), gw);
    s.sys->grains().add(Vec3(0, 0, -2 * r), r, 2500, s.grain);
    s.sys->grains().v[0] = Vec3(0, 0, 0.5);
    const Grains& gr = s.sys->grains();
    while (gr.x[0].z() + 0.5 * dt < 0) {  // the centre stays behind over the next step
      s.step();
      REQUIRE(gr.v[0] == Vec3(0, 0, 0.5));
    }
    s.run(0.05);
    CHECK(gr.x[0].z() > r);
    CHECK(gr.v[0].z() > 0);
  }
}

TEST_CASE("a moving plate is never missed; a turning cylinder drags with omega R",
          "[verification][finite][drivers]") {
  SECTION("pushed by a plate at 2 m/s") {
    Scene s(0.0);
    s.gravity.setZero();
    const Vec3 U(0, 0, 2.0);
    const int gp = s.group("pusher", std::make_unique<TranslationDriver>(U, 0.0, 1e300));
    s.sys->obstacles().add_plate(Vec3(-0.01, -0.01, -0.01), Vec3(0.02, 0, 0), Vec3(0, 0.02, 0), 0.0,
                                 gp);
    s.sys->grains().add(Vec3(0, 0, r), r, 2500, s.grain);
    // the plate counts as a grain of its speed in the sub-step rule: ceil(8 U dt / r) at rest
    CHECK(s.sys->n_substeps_for(1e-3) == 4);
    double deepest = 0.0;
    for (int k = 0; k < 200; ++k) {
      s.step();
      s.sys->obstacles().update(s.t());  // the plate where it is now (the step left it at t - dt)
      const ObstacleContact c =
          s.sys->obstacles().contact(ContactKind::finite, 0, s.sys->grains().x[0], r);
      deepest = std::max(deepest, -c.gap);
    }
    CHECK(deepest < 1e-6);
    CHECK(s.sys->grains().v[0].z() == Approx(U.z()).epsilon(1e-9));
  }
  SECTION("a block on a turning pulley") {
    const double R = 0.05, omega = 2.0, mu = 0.4;
    Scene s(mu);
    const int gc =
        s.group("pulley", std::make_unique<RotationDriver>(Vec3(0, omega, 0), Vec3::Zero()));
    s.sys->obstacles().add_cylinder(Vec3::Zero(), Vec3::UnitY(), 0.05, R, true, gc);
    s.sys->grains().add_with_mass(Vec3(0, 0, R + r), r, 1e-3, 1e300, s.grain);
    const double t_star = omega * R / (mu * g);
    s.run(0.2 * t_star);
    CHECK(s.sys->grains().v[0].x() == Approx(mu * g * s.t()).epsilon(0.01));
  }
}

TEST_CASE("cluster members rest on a one-sided wall and under a two-sided plate",
          "[verification][finite][cluster]") {
  // the 2 x 2 x 1 block of (b) at rest on a wall (front +z) and pressed up against a plate's
  // underside: after 0.05 s it has not moved (1e-9 m) and the group force carries its weight
  // to 1e-4 (the forces are exact to m tol / h² = 1e-5 of the weight at tol 1e-12 m, h 1e-4 s)
  const double rb = 0.002, sp = 1.8 * rb;
  for (bool below : {false, true}) {
    INFO((below ? "under a plate" : "on a wall"));
    Scene s(0.4);
    if (below) s.gravity = Vec3(0, 0, g);
    const int gw = s.group("surface");
    if (below)
      s.sys->obstacles().add_plate(Vec3(-0.05, -0.05, 0), Vec3(0.1, 0, 0), Vec3(0, 0.1, 0), 0.0,
                                   gw);
    else
      s.sys->obstacles().add_wall(Vec3(-0.05, -0.05, 0), Vec3(0.1, 0, 0), Vec3(0, 0.1, 0), gw);
    Members m;
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i)
        m.push_back({Vec3((i - 0.5) * sp, (j - 0.5) * sp, below ? -rb : rb), rb});
    const ClusterShape shape = make_cluster_shape("block", m);
    s.sys->add_cluster(shape.input_centroid, Eigen::Quaterniond(shape.body_to_input),
                       s.sys->add_shape(shape), 2500, s.grain);
    const Vec3 x0 = s.sys->grains().x[0];
    s.run(0.05);
    const Grains& gr = s.sys->grains();
    CHECK((gr.x[0] - x0).norm() < 1e-9);
    const Vec3 f = s.sys->diagnostics().group_force[gw];
    CHECK(std::abs(f.z()) == Approx(gr.mass[0] * g).epsilon(1e-4));
    CHECK(f.z() * (below ? 1.0 : -1.0) > 0);  // the group force is the grains' push on it
  }
}
