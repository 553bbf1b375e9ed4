// Rigid clusters against mesh obstacles (triangulated surfaces, obstacles.h), issue 17: the
// closed forms of test_cluster_contacts.cpp (an analytic plane) on a plane made of triangles.
// The surface is a grid of right triangles of side h = 4 mm (diagonals alternating) in a frame
// whose plane is z' = 0, turned into the world by R = R_y(θ): downhill d = R x' = (cos θ, 0,
// -sin θ), normal n = R z' = (sin θ, 0, cos θ), gravity (0, 0, -g) vertical. The grid's interior
// edges and vertices are flat (not sharp), so a member sphere meets one face row wherever it
// is, possibly two while it crosses an edge (the same plane twice: the velocity solution is
// unchanged). The members therefore see the same plane as in the analytic test and the same
// tolerances hold, stated before the runs:
//  (a) a chain of 3 spheres (cylinder_members, L = 9 mm, D = 3 mm) lying across the slope,
//      θ = 20°, μ = 1: rolls without slipping over ~11 triangle edges in 0.2 s with
//      a = g sin θ / (1 + I_axis / (m r²)) (I_axis its computed moment about the long axis,
//      r = D/2): the downhill velocity at 0.2 s to 1e-6 relative, w·(n × d) r = v·d to 1e-6
//      relative, the centre's height over the plane r to 1e-9 m (Moreau–Jean is exact for
//      constant accelerations; the solve's tol 1e-12 m).
//  (b) a block of 2 × 2 × 4 spheres (r = 1 mm, centres 1.8 r apart, tipping limit 13.7°) on
//      the mesh at θ = 8° with μ = 0.5, its four bottom members on four triangles around a
//      grid vertex: at rest, displacement < 1e-9 m and rotation < 1e-6 rad after 0.3 s (as on
//      the analytic plane).
//  (c) the same block dropped on a horizontal mesh floor (θ = 0) from a 0.5 mm gap, μ = 0.5,
//      e = 0: after 0.3 s the kinetic energy < 1e-12 J (it lands with m g 0.5 mm = 8e-7 J), the
//      horizontal drift < 1e-7 m, the tilt < 1e-5 rad, and the contact network carries the weight
//      to 2e-4 relative (the velocities are exact to tol/h, the forces to m tol/h²: with tol = 1e-9
//      m and h = 1 ms, tol/(g h²) = 1.0e-4 of the weight; as for the plate on a plane).
#include <catch2/catch.hpp>

#include <cmath>
#include <memory>
#include <numbers>

#include "contact_nscd/cluster_shape.h"
#include "contact_nscd/grain_system.h"
#include "contact_nscd/rigid_rotation.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

constexpr double g = 9.81;
constexpr double rho = 2500.0;
constexpr double kCell = 4e-3;  // triangle legs (m)

/// A grain system whose floor is the triangulated plane z' = 0 of [x0, x1] x [y0, y1] in the
/// frame turned by R_y(theta).
struct MeshIncline {
  GrainSystem sys;
  int grain = 0;
  Mat3 R;
  MeshIncline(double theta, double mu, double tol, double x0, double x1, double y0, double y1)
      : sys(3, settings(tol)), R(Eigen::AngleAxisd(theta, Vec3::UnitY()).toRotationMatrix()) {
    grain = sys.laws().add_material({"grain", rho});
    const int wall = sys.laws().add_material({"wall", 0});
    sys.laws().set(grain, wall, PairLaw{0.0, mu, 0.0});
    sys.laws().set(grain, grain, PairLaw{0.0, mu, 0.0});
    const int group = sys.obstacles().add_group("mesh floor", wall);
    const int nx = static_cast<int>(std::lround((x1 - x0) / kCell)),
              ny = static_cast<int>(std::lround((y1 - y0) / kCell));
    auto node = [&](int i, int j) { return Vec3(R * Vec3(x0 + i * kCell, y0 + j * kCell, 0.0)); };
    for (int i = 0; i < nx; ++i)
      for (int j = 0; j < ny; ++j) {
        const Vec3 a = node(i, j), b = node(i + 1, j), c = node(i + 1, j + 1), d = node(i, j + 1);
        if ((i + j) % 2 == 0) {  // counter-clockwise seen from +n: normals to the grains' side
          sys.obstacles().add_triangle(a, b, c, group);
          sys.obstacles().add_triangle(a, c, d, group);
        } else {
          sys.obstacles().add_triangle(a, b, d, group);
          sys.obstacles().add_triangle(b, c, d, group);
        }
      }
  }
  static NscdSettings settings(double tol) {
    NscdSettings s;
    s.tol = tol;
    return s;
  }
  /// A point and orientation of the incline's frame in the world.
  Vec3 world(const Vec3& p) const { return R * p; }
  Eigen::Quaterniond world(const Eigen::Quaterniond& q) const { return Eigen::Quaterniond(R) * q; }
  void run(double t_end, double dt = 1e-3) {
    const int steps = static_cast<int>(std::lround(t_end / dt));
    for (int k = 0; k < steps; ++k) {
      Grains& gs = sys.grains();
      for (Index i = 0; i < gs.size(); ++i) gs.force[i] = gs.mass[i] * Vec3(0, 0, -g);
      sys.step(dt);
      REQUIRE(sys.diagnostics().n_warnings == 0);
    }
  }
};

double angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return rotation_vector(a.conjugate() * b).norm();
}

Members block_members(double r, double s) {
  Members out;
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) out.push_back({Vec3((i - 0.5) * s, (j - 0.5) * s, r + k * s), r});
  return out;
}

}  // namespace

TEST_CASE("cluster on a mesh: a chain rolls down a triangulated incline",
          "[cluster][mesh][incline]") {
  const double L = 9e-3, D = 3e-3, r = 0.5 * D, theta = 20.0 * std::numbers::pi / 180.0,
               t_end = 0.2;
  const ClusterShape shape = make_cluster_shape("chain", cylinder_members(L, D, 3));
  const double m = rho * shape.volume, i_axis = rho * shape.inertia.x();
  const double a = g * std::sin(theta) / (1.0 + i_axis / (m * r * r));
  // ~4.5 cm downhill in 0.2 s: the grid spans [-1, 6] cm x [-2, 2] cm
  MeshIncline b(theta, 1.0, 1e-12, -0.01, 0.06, -0.02, 0.02);
  // body x (long axis) along y', in the plane; the chain's centre r above it, off the grid lines
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.5 * std::numbers::pi, Vec3::UnitZ()));
  b.sys.add_cluster(b.world(Vec3(1e-3, 0.5e-3, r)), b.world(q), b.sys.add_shape(shape), rho,
                    b.grain);
  b.run(t_end);
  const Grains& gs = b.sys.grains();
  const Vec3 v = b.R.transpose() * gs.v[0], w = b.R.transpose() * gs.w[0],
             x = b.R.transpose() * gs.x[0];
  INFO("v' " << v.transpose() << " closed form " << a * t_end << " w' " << w.transpose() << " x' "
             << x.transpose());
  CHECK(v.x() == Approx(a * t_end).epsilon(1e-6));
  CHECK(w.y() * r == Approx(v.x()).epsilon(1e-6));
  CHECK(std::abs(x.z() - r) < 1e-9);
  CHECK(x.x() > 1e-3 + 10 * kCell);  // it crossed at least 10 cells' edges
}

TEST_CASE("cluster on a mesh: a block rests on a triangulated incline and floor",
          "[cluster][mesh][rest]") {
  const double r = 1e-3, s = 1.8 * r;
  const ClusterShape shape = make_cluster_shape("block", block_members(r, s));
  // the frame's point under the centre: a grid vertex (x', y') = (0, 0), the four bottom
  // members on four triangles around it
  const Vec3 c0 = shape.input_centroid;
  const Eigen::Quaterniond q0(shape.body_to_input);
  SECTION("at rest on the 8 deg mesh incline, mu = 0.5") {
    MeshIncline b(8.0 * std::numbers::pi / 180.0, 0.5, 1e-12, -0.012, 0.012, -0.012, 0.012);
    const Vec3 x0 = b.world(c0);
    const Eigen::Quaterniond qw = b.world(q0);
    b.sys.add_cluster(x0, qw, b.sys.add_shape(shape), rho, b.grain);
    b.run(0.3);
    const Grains& gs = b.sys.grains();
    INFO("displacement " << (gs.x[0] - x0).norm() << " rotation " << angle_between(gs.q[0], qw));
    CHECK((gs.x[0] - x0).norm() < 1e-9);
    CHECK(angle_between(gs.q[0], qw) < 1e-6);
  }
  SECTION("dropped on a horizontal mesh floor, comes to rest without drift") {
    MeshIncline b(0.0, 0.5, 1e-9, -0.012, 0.012, -0.012, 0.012);
    const Vec3 x0 = c0 + Vec3(0, 0, 0.5e-3);
    b.sys.add_cluster(x0, q0, b.sys.add_shape(shape), rho, b.grain);
    double ke_max = 0.0;
    for (int k = 0; k < 300; ++k) {
      b.run(1e-3);
      ke_max = std::max(ke_max, b.sys.grains().kinetic_energy());
    }
    const Grains& gs = b.sys.grains();
    const double ke = gs.kinetic_energy();
    const double drift = Vec3(gs.x[0].x() - x0.x(), gs.x[0].y() - x0.y(), 0).norm();
    const double tilt = angle_between(gs.q[0], q0);
    double fz = 0.0;
    for (const ContactRecord& rec : b.sys.contact_network()) fz += rec.force.z();
    INFO("KE max " << ke_max << " end " << ke << " drift " << drift << " tilt " << tilt
                   << " contacts " << b.sys.diagnostics().n_contacts << " z " << gs.x[0].z()
                   << " Fz " << fz << " weight " << gs.mass[0] * g);
    CHECK(ke < 1e-12);
    CHECK(drift < 1e-7);
    CHECK(tilt < 1e-5);
    CHECK(std::abs(gs.x[0].z() - c0.z()) < 1e-8);
    CHECK(b.sys.diagnostics().n_contacts >= 4);
    CHECK(fz == Approx(gs.mass[0] * g).epsilon(2e-4));
  }
}
