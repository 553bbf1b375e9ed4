// Rigid clusters of spheres through GrainSystem's general path (docs/MODEL.md §2.4, issue 17),
// against closed forms. The incline is the plane z = 0 (normal +z) with gravity tilted by θ:
// g = g (sin θ, 0, -cos θ), downhill +x. Tolerances, stated before the runs:
//  (a) a chain of 3 overlapping spheres (cylinder_members, L = 9 mm, D = 3 mm) lying across the
//      slope (long axis along y): with μ = 1 at θ = 20° it rolls without slipping with
//      a = g sin θ / (1 + I_axis / (m r²)) (I_axis the shape's moment about its long axis, r =
//      D/2): v_x at 0.2 s to 1e-6 relative and w_y = v_x / r to 1e-6 relative (Moreau–Jean is
//      exact for constant accelerations; the solve's tol 1e-12 m); with μ = 0.05 at θ = 30°
//      (below the rolling limit tan θ k / (1 + k)) it slides with a = g (sin θ - μ cos θ), v_x to
//      1e-6 relative.
//  (a') the same chain rolling on a horizontal plane (v0 = 0.1 m/s, w = v0 / r, μ = 1) with
//      rolling resistance μ_r = 0.05 (torque μ_r r P_n per member row): a = -μ_r g r² m / (I_axis
//      + m r²), v_x at 0.1 s to 1e-6 relative, still rolling (w_y r = v_x to 1e-6).
//  (b) a block of 2 × 2 × 4 spheres (radius r = 1 mm, centres 1.8 r apart) standing on its
//      2 × 2 face: half-base b = 0.9 r, centre of mass at height h_c = r + 1.5 · 1.8 r, tipping
//      when tan θ > b / h_c = 0.2432 (13.7°). θ = 8°, μ = 0.5: at rest (displacement < 1e-9 m,
//      rotation < 1e-6 rad after 0.3 s); θ = 8°, μ = 0.1: slides, v_x = g (sin θ - μ cos θ) t to
//      1e-6 relative, rotation < 1e-6 rad; θ = 20°, μ = 0.8: tips, the initial angular
//      acceleration about the downhill edge α = m g (h_c sin θ - b cos θ) / (I_yy + m (h_c² + b²))
//      (w_y at 5 ms over 5 ms) within 2 %, the tilt > 0.3 rad within 0.3 s and, when it passes
//      0.3 rad, the downhill bottom members not slipping: their centres' x displacement minus the
//      rolling r φ below 0.1 r. (First written as the displacement at 0.3 s, which measured the
//      block after it had fallen over: changed to the time the tilt passes 0.3 rad.)
//  (c) a plate 6 × 5 × 2 mm (plate_members, 20 spheres) dropped flat from a 1 mm gap on a
//      horizontal plane (μ = 0.5, e = 0): after 0.3 s the kinetic energy < 1e-12 J (it lands with
//      ~2e-7 J), the centre's horizontal drift < 1e-7 m, the tilt < 1e-5 rad; the contact
//      network's force carries the weight to 2e-4 relative (first stated 1e-6, which forgot the
//      solve's tolerance: the velocities are exact to tol/h, so P/h to m tol/h², here
//      tol/(g h²) = 1.0e-4 of the weight).
//  (d) a torque-free plate (three distinct moments) spinning off-axis without contacts, 10^4
//      steps of 1e-3 s through GrainSystem: |L - L0| / |L0| < 1e-10; the contract's arrays
//      (shape, inv_inertia_body, member_spheres) and the 2D refusal.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "contact_nscd/cluster_shape.h"
#include "contact_nscd/grain_system.h"
#include "contact_nscd/rigid_rotation.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

constexpr double g = 9.81;
constexpr double rho = 2500.0;

struct Bench {
  GrainSystem sys;
  int grain = 0;
  Vec3 gravity;
  explicit Bench(double theta, double mu, double tol = 1e-12) : sys(3, settings(tol)) {
    grain = sys.laws().add_material({"grain", rho});
    const int wall = sys.laws().add_material({"wall", 0});
    sys.laws().set(grain, wall, PairLaw{0.0, mu, 0.0});
    sys.laws().set(grain, grain, PairLaw{0.0, mu, 0.0});
    sys.obstacles().add_plane(Vec3::Zero(), Vec3::UnitZ(),
                              sys.obstacles().add_group("floor", wall));
    gravity = g * Vec3(std::sin(theta), 0.0, -std::cos(theta));
  }
  static NscdSettings settings(double tol) {
    NscdSettings s;
    s.tol = tol;
    return s;
  }
  void run(double t_end, double dt = 1e-3) {
    const int steps = static_cast<int>(std::lround(t_end / dt));
    for (int k = 0; k < steps; ++k) {
      Grains& gs = sys.grains();
      for (Index i = 0; i < gs.size(); ++i) gs.force[i] = gs.mass[i] * gravity;
      sys.step(dt);
      REQUIRE(sys.diagnostics().n_warnings == 0);
    }
  }
};

/// The rotation angle (rad) between two orientations.
double angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return rotation_vector(a.conjugate() * b).norm();
}

/// Put a shape made in the world frame back where its members were given (q = body -> input).
Eigen::Quaterniond input_orientation(const ClusterShape& s) {
  return Eigen::Quaterniond(s.body_to_input);
}

}  // namespace

TEST_CASE("cluster: a chain of spheres across a slope rolls or slides", "[cluster][incline]") {
  const double L = 9e-3, D = 3e-3, r = 0.5 * D;
  const ClusterShape shape = make_cluster_shape("chain", cylinder_members(L, D, 3));
  const double m = rho * shape.volume;
  const double i_axis = rho * shape.inertia.x();  // the long axis: least inertia
  // body x (long axis) -> world y
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.5 * std::numbers::pi, Vec3::UnitZ()));
  const double t_end = 0.2;
  SECTION("rolls without slipping (mu = 1, 20 deg)") {
    const double theta = 20.0 * std::numbers::pi / 180.0;
    Bench b(theta, 1.0);
    b.sys.add_cluster(Vec3(0, 0, r), q, b.sys.add_shape(shape), rho, b.grain);
    b.run(t_end);
    const double a = g * std::sin(theta) / (1.0 + i_axis / (m * r * r));
    const Grains& gs = b.sys.grains();
    INFO("v_x " << gs.v[0].x() << " closed form " << a * t_end << " w_y " << gs.w[0].y());
    CHECK(gs.v[0].x() == Approx(a * t_end).epsilon(1e-6));
    CHECK(gs.w[0].y() * r == Approx(a * t_end).epsilon(1e-6));
    CHECK(std::abs(gs.x[0].z() - r) < 1e-9);
  }
  SECTION("slides (mu = 0.05, 30 deg)") {
    const double theta = 30.0 * std::numbers::pi / 180.0, mu = 0.05;
    Bench b(theta, mu);
    b.sys.add_cluster(Vec3(0, 0, r), q, b.sys.add_shape(shape), rho, b.grain);
    b.run(t_end);
    const double a = g * (std::sin(theta) - mu * std::cos(theta));
    const Grains& gs = b.sys.grains();
    INFO("v_x " << gs.v[0].x() << " closed form " << a * t_end << " w_y r " << gs.w[0].y() * r);
    CHECK(gs.v[0].x() == Approx(a * t_end).epsilon(1e-6));
    CHECK(gs.w[0].y() * r < 0.99 * gs.v[0].x());  // slipping
  }
}

TEST_CASE("cluster: a chain rolling with rolling resistance decelerates", "[cluster][rolling]") {
  const double L = 9e-3, D = 3e-3, r = 0.5 * D, mu_r = 0.05, v0 = 0.1;
  const ClusterShape shape = make_cluster_shape("chain", cylinder_members(L, D, 3));
  const double m = rho * shape.volume, i_axis = rho * shape.inertia.x();
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.5 * std::numbers::pi, Vec3::UnitZ()));
  Bench b(0.0, 1.0);
  const int wall = 1;
  b.sys.laws().set(b.grain, wall, PairLaw{0.0, 1.0, mu_r});
  b.sys.add_cluster(Vec3(0, 0, r), q, b.sys.add_shape(shape), rho, b.grain, Vec3(v0, 0, 0),
                    Vec3(0, v0 / r, 0));
  b.run(0.1);
  const double a = -mu_r * g * r * r * m / (i_axis + m * r * r);
  const Grains& gs = b.sys.grains();
  INFO("v_x " << gs.v[0].x() << " closed form " << v0 + a * 0.1 << " w_y r " << gs.w[0].y() * r);
  CHECK(gs.v[0].x() == Approx(v0 + a * 0.1).epsilon(1e-6));
  CHECK(gs.w[0].y() * r == Approx(gs.v[0].x()).epsilon(1e-6));
}

namespace {

Members block_members(double r, double s) {
  Members out;
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) out.push_back({Vec3((i - 0.5) * s, (j - 0.5) * s, r + k * s), r});
  return out;
}

}  // namespace

TEST_CASE("cluster: a 2x2x4 block on a slope rests, slides or tips", "[cluster][incline]") {
  const double r = 1e-3, s = 1.8 * r, half_base = 0.5 * s, h_c = r + 1.5 * s;
  const ClusterShape shape = make_cluster_shape("block", block_members(r, s));
  REQUIRE(shape.input_centroid.z() == Approx(h_c).epsilon(1e-9));
  const Eigen::Quaterniond q0 = input_orientation(shape);
  const Vec3 x0 = shape.input_centroid;
  const double m = rho * shape.volume;
  auto make = [&](double theta_deg, double mu) {
    auto b = std::make_unique<Bench>(theta_deg * std::numbers::pi / 180.0, mu);
    b->sys.add_cluster(x0, q0, b->sys.add_shape(shape), rho, b->grain);
    return b;
  };
  SECTION("at rest: 8 deg, mu = 0.5") {
    auto b = make(8.0, 0.5);
    b->run(0.3);
    const Grains& gs = b->sys.grains();
    INFO("displacement " << (gs.x[0] - x0).norm() << " rotation " << angle_between(gs.q[0], q0));
    CHECK((gs.x[0] - x0).norm() < 1e-9);
    CHECK(angle_between(gs.q[0], q0) < 1e-6);
  }
  SECTION("slides: 8 deg, mu = 0.1") {
    const double theta = 8.0 * std::numbers::pi / 180.0, mu = 0.1;
    auto b = make(8.0, mu);
    b->run(0.3);
    const Grains& gs = b->sys.grains();
    const double v = g * (std::sin(theta) - mu * std::cos(theta)) * 0.3;
    INFO("v_x " << gs.v[0].x() << " closed form " << v << " rotation "
                << angle_between(gs.q[0], q0));
    CHECK(gs.v[0].x() == Approx(v).epsilon(1e-6));
    CHECK(angle_between(gs.q[0], q0) < 1e-6);
  }
  SECTION("tips: 20 deg, mu = 0.8") {
    const double theta = 20.0 * std::numbers::pi / 180.0;
    auto b = make(20.0, 0.8);
    // the moment of inertia about the world y axis through the centre of mass
    const Mat3 I = world_inertia(q0, rho * shape.inertia);
    const double alpha = m * g * (h_c * std::sin(theta) - half_base * std::cos(theta)) /
                         (I(1, 1) + m * (h_c * h_c + half_base * half_base));
    b->run(5e-3, 1e-4);
    const double alpha_num = b->sys.grains().w[0].y() / 5e-3;
    INFO("alpha " << alpha_num << " closed form " << alpha);
    CHECK(alpha_num == Approx(alpha).epsilon(2e-2));
    // run until the tilt passes 0.3 rad (within 0.3 s): the downhill bottom members then have
    // rolled by the tilt phi on the plane without slipping, their centres moved by r phi
    const Members in = block_members(r, s);
    double tilt = 0.0, t = 5e-3;
    while (tilt <= 0.3 && t < 0.3) {
      b->run(1e-3, 1e-4);
      t += 1e-3;
      tilt = angle_between(b->sys.grains().q[0], q0);
    }
    std::vector<Vec3> xm;
    std::vector<double> rm;
    std::vector<Index> body;
    b->sys.member_spheres(xm, rm, body);
    double slide = 0.0;
    for (std::size_t k = 0; k < in.size(); ++k)
      if (in[k].centre.z() < 1.5 * r && in[k].centre.x() > 0)
        slide = std::max(slide, std::abs(xm[k].x() - in[k].centre.x() - r * tilt));
    INFO("tilt " << tilt << " at t = " << t << " s, downhill members' slip " << slide);
    CHECK(tilt > 0.3);
    CHECK(slide < 0.1 * r);
  }
}

TEST_CASE("cluster: a plate dropped flat comes to rest without drift", "[cluster][rest]") {
  const double c = 2e-3;
  const ClusterShape shape = make_cluster_shape("plate", plate_members(6e-3, 5e-3, c));
  NscdSettings st;
  st.tol = 1e-9;
  GrainSystem sys(3, st);
  const int grain = sys.laws().add_material({"wood", 700});
  const int wall = sys.laws().add_material({"wall", 0});
  sys.laws().set(grain, wall, PairLaw{0.0, 0.5, 0.0});
  sys.obstacles().add_plane(Vec3::Zero(), Vec3::UnitZ(), sys.obstacles().add_group("floor", wall));
  const Eigen::Quaterniond q0 = input_orientation(shape);
  const Vec3 x0(0, 0, 0.5 * c + 1e-3);
  sys.add_cluster(x0, q0, sys.add_shape(shape), 700, grain);
  REQUIRE(sys.has_clusters());
  double ke_max = 0.0;
  for (int k = 0; k < 300; ++k) {
    Grains& gs = sys.grains();
    gs.force[0] = gs.mass[0] * Vec3(0, 0, -g);
    sys.step(1e-3);
    REQUIRE(sys.diagnostics().n_warnings == 0);
    ke_max = std::max(ke_max, gs.kinetic_energy());
  }
  const Grains& gs = sys.grains();
  const double ke = gs.kinetic_energy();
  const double drift = Vec3(gs.x[0].x() - x0.x(), gs.x[0].y() - x0.y(), 0).norm();
  const double tilt = angle_between(gs.q[0], q0);
  INFO("KE max " << ke_max << " end " << ke << " drift " << drift << " tilt " << tilt
                 << " contacts " << sys.diagnostics().n_contacts << " z " << gs.x[0].z());
  CHECK(ke < 1e-12);
  CHECK(drift < 1e-7);
  CHECK(tilt < 1e-5);
  CHECK(sys.diagnostics().n_contacts >= 3);
  CHECK(std::abs(gs.x[0].z() - 0.5 * c) < 1e-8);
  // the network carries the weight
  double fz = 0.0;
  for (const ContactRecord& rec : sys.contact_network()) fz += rec.force.z();
  CHECK(fz == Approx(gs.mass[0] * g).epsilon(2e-4));
  CHECK(sys.overlap_mode_used() == "velocity");
}

TEST_CASE("cluster: torque-free rotation keeps the angular momentum", "[cluster][rotation]") {
  const ClusterShape shape = make_cluster_shape("plate", plate_members(6e-3, 5e-3, 2e-3));
  GrainSystem sys(3);
  const int mat = sys.laws().add_material({"wood", 700});
  const int k = sys.add_shape(shape);
  const Eigen::Quaterniond q0(Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()));
  const Vec3 w0(20.0, 5.0, 2.0);
  sys.add_cluster(Vec3(0, 0, 0), q0, k, 700, mat, Vec3(1e-3, 0, 0), w0);
  sys.grains().add(Vec3(1.0, 0, 0), 1e-3, 700, mat);  // a sphere far away: a mixed system
  const Grains& gs = sys.grains();
  REQUIRE(gs.shape[0] == k);
  REQUIRE(gs.shape[1] == -1);
  REQUIRE(gs.inv_inertia_body[1].x() == gs.inv_inertia[1]);
  REQUIRE(gs.mass[0] == Approx(700 * shape.volume));
  REQUIRE(gs.radius[0] == shape.bounding_radius);
  std::vector<Vec3> xm;
  std::vector<double> rm;
  std::vector<Index> body;
  sys.member_spheres(xm, rm, body);
  REQUIRE(xm.size() == static_cast<std::size_t>(shape.size() + 1));
  REQUIRE(body.back() == 1);
  const Vec3 moments = 700 * shape.inertia;
  const Vec3 L0 = angular_momentum(gs.q[0], gs.w[0], moments);
  double worst = 0.0;
  for (int n = 0; n < 10000; ++n) {
    sys.step(1e-3);
    worst = std::max(worst, (angular_momentum(gs.q[0], gs.w[0], moments) - L0).norm() / L0.norm());
  }
  INFO("|L - L0| / |L0| " << worst);
  CHECK(worst < 1e-10);
  CHECK(gs.x[0].x() == Approx(10 * 1e-3).epsilon(1e-12));
  // removal moves the cluster arrays with the others; the last cluster gone, the sphere path
  sys.grains().remove(1);
  REQUIRE(gs.shape.size() == 1);
  REQUIRE(gs.inv_inertia_body.size() == 1);
  REQUIRE(sys.has_clusters());
  sys.step(1e-3);
  sys.grains().add(Vec3(1.0, 0, 0), 1e-3, 700, mat);
  sys.grains().remove(0);
  CHECK(!sys.has_clusters());
  CHECK(gs.shape[0] == -1);
  sys.step(1e-3);
  GrainSystem flat(2);
  CHECK_THROWS_AS(flat.add_shape(shape), std::invalid_argument);
  CHECK_THROWS_AS(flat.add_cluster(Vec3::Zero(), Eigen::Quaterniond::Identity(), 0, 700, 0),
                  std::invalid_argument);
}
