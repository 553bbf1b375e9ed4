// Jet copies of a one-way field (coupling/one_way_field.h, issue 18 item 4): a nozzle's field
// placed in 3D with an origin and an axis per copy.
//  * the axisymmetric map on a field linear in (s, r), which P1 reproduces exactly (so the
//    checks are to rounding, 1e-12): a point on the axis gets u_s a; a point off the axis
//    u_s a + u_r e_r; the radial part points away from the axis at every azimuth; outside the
//    field's s range or radius, 0;
//  * the 3D map on a field linear in the field's coordinates (P1-exact again): the world
//    sample is R u_f(o_f + Rᵀ(x − o)) with R taking a_f to a, to 1e-12;
//  * an axisymmetric jet profile revolved, against the same profile sampled on a 3D mesh and
//    placed by rotation: both are P1 interpolants of one smooth field, so they agree within
//    the sum of their interpolation errors (bound below), and the revolved one has no swirl;
//  * a bar of 12 jet copies along z with schedules: each point samples bit for bit what the
//    brute force (the map written out here, every active copy in index order, larger |u|
//    wins) gives, and neighbours' overlap takes the larger magnitude;
//  * the /jet frame written to and read back from an HDF5 file with load(); a malformed frame
//    is an InputError; misuse (no frame, mixing copy kinds, a frame that does not fit the
//    mesh) throws.
#include <catch2/catch.hpp>

#include <unistd.h>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <random>
#include <stdexcept>

#include <hdf5.h>

#include "core/input_error.h"
#include "core/output.h"
#include "coupling/one_way_field.h"

using namespace sortflow;
using namespace sortflow::coupling;

namespace {

/// A 2D x–r field [0, 1] × [0, 0.5] with the nozzle at x = 0.1, values of u(s, r).
template <class F>
OneWayField axisymmetric_field(F u, std::array<int, 3> n = {20, 10, 0}) {
  Mesh m = make_box_mesh(2, n, Vec3(1.0, 0.5, 0.0));
  std::vector<Vec3> v(m.n_nodes());
  for (std::size_t i = 0; i < m.n_nodes(); ++i) {
    const Vec3 p = m.node(static_cast<Index>(i));
    v[i] = u(p.x() - 0.1, p.y());
  }
  OneWayField f(std::move(m), std::move(v));
  JetFrame frame;
  frame.origin = Vec3(0.1, 0.0, 0.0);
  f.set_jet_frame(frame);
  return f;
}

// Linear in (s, r) with u_r = 0 on the axis, as a jet's radial velocity.
Vec3 linear_sr(double s, double r) {
  return Vec3(2.0 - 0.5 * s + 0.3 * r, 0.7 * r, 0.0);
}

/// A unit vector normal to a.
Vec3 normal_to(const Vec3& a) {
  const Vec3 t = std::abs(a.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  return a.cross(t).normalized();
}

bool same_bits(const Vec3& a, const Vec3& b) {
  for (int k = 0; k < 3; ++k)
    if (std::bit_cast<std::uint64_t>(a[k]) != std::bit_cast<std::uint64_t>(b[k])) return false;
  return true;
}

}  // namespace

TEST_CASE("an axisymmetric jet copy maps a point to (s, r) and the velocity to u_s a + u_r e_r",
          "[one_way][jet]") {
  OneWayField f = axisymmetric_field(linear_sr);
  const Vec3 o(1.0, 2.0, 3.0), a = Vec3(1.0, -2.0, 0.5).normalized();
  const int k = f.add_copy(o, Vec3(2.0, -4.0, 1.0));  // any length: normalised
  REQUIRE(f.is_jet(k));
  CHECK((f.axis(k) - a).norm() < 1e-15);
  const double tol = 1e-12;  // P1 reproduces a linear field: rounding only
  SECTION("on the axis: the axial velocity along a") {
    for (double s : {-0.05, 0.0, 0.3, 0.85}) {
      const Vec3 u = f.sample(o + s * a, 0.0);
      CHECK((u - linear_sr(s, 0.0).x() * a).norm() < tol);
    }
  }
  SECTION("off the axis: u_s a + u_r e_r at every azimuth, u_r pointing away from the axis") {
    const Vec3 e1 = normal_to(a), e2 = a.cross(e1);
    for (int i = 0; i < 12; ++i) {
      const double phi = 2 * M_PI * i / 12, s = 0.2 + 0.05 * i, r = 0.03 + 0.035 * i;
      const Vec3 e_r = std::cos(phi) * e1 + std::sin(phi) * e2;
      const Vec3 x = o + s * a + r * e_r;
      const Vec3 u = f.sample(x, 0.0), want = linear_sr(s, r);
      CHECK((u - (want.x() * a + want.y() * e_r)).norm() < tol);
      const Vec3 radial = u - u.dot(a) * a;
      CHECK(radial.dot(e_r) > 0.0);  // outward: u_r = 0.7 r > 0
      CHECK(radial.cross(e_r).norm() < tol);
    }
  }
  SECTION("outside the field: zero") {
    const Vec3 e = normal_to(a);
    CHECK(f.sample(o - 0.2 * a, 0.0).norm() == 0.0);             // behind the domain (s < −0.1)
    CHECK(f.sample(o + 0.95 * a, 0.0).norm() == 0.0);            // past its end (s > 0.9)
    CHECK(f.sample(o + 0.5 * a + 0.51 * e, 0.0).norm() == 0.0);  // beyond its radius 0.5
    CHECK(f.sample(o + 0.5 * a + 0.49 * e, 0.0).norm() > 1.0);
  }
}

// Linear in the field's coordinates p: exact in P1.
Vec3 linear_3d(const Vec3& p) {
  return Vec3(1.0 + 0.5 * p.x() - 0.2 * p.y(), 0.3 * p.z() - 0.1, 0.4 * p.x() + p.y());
}

/// The 3D field [0, 1] × [0, 0.6]² of `u`, its nozzle at (0, 0.3, 0.3) blowing along +x.
template <class F>
OneWayField field_3d(F u, std::array<int, 3> n = {4, 4, 4}) {
  Mesh m = make_box_mesh(3, n, Vec3(1.0, 0.6, 0.6));
  std::vector<Vec3> v(m.n_nodes());
  for (std::size_t i = 0; i < m.n_nodes(); ++i) v[i] = u(m.node(static_cast<Index>(i)));
  OneWayField f(std::move(m), std::move(v));
  JetFrame frame;
  frame.axisymmetric = false;
  frame.origin = Vec3(0.0, 0.3, 0.3);
  frame.axis = Vec3(2.0, 0.0, 0.0);  // normalised by set_jet_frame
  f.set_jet_frame(frame);
  return f;
}

TEST_CASE("a 3D jet copy rotates the field's axis onto the copy's", "[one_way][jet]") {
  const Vec3 o(-1.0, 0.5, 2.0), o_f(0.0, 0.3, 0.3);
  for (const Vec3& axis : {Vec3(0, 0, -1), Vec3(1, 1, 1), Vec3(-1, 0, 0), Vec3(1, 0, 0)}) {
    OneWayField f = field_3d(linear_3d);
    REQUIRE(f.jet_frame()->axis == Vec3::UnitX());
    f.add_switched_copy(o, axis, true);
    const Vec3 a = axis.normalized();
    const Mat3 R = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitX(), a).toRotationMatrix();
    CHECK((R * Vec3::UnitX() - a).norm() < 1e-14);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    for (int i = 0; i < 50; ++i) {
      const Vec3 p(0.02 + 0.96 * u01(rng), 0.02 + 0.56 * u01(rng),
                   0.02 + 0.56 * u01(rng));  // inside the box
      const Vec3 x = o + R * (p - o_f);
      CHECK((f.sample(x, 0.0) - R * linear_3d(p)).norm() < 1e-12);
    }
    CHECK(f.sample(o + R * (Vec3(1.05, 0.3, 0.3) - o_f), 0.0).norm() == 0.0);  // past the end
  }
}

TEST_CASE("a revolved axisymmetric jet matches the same jet on a 3D mesh placed by rotation",
          "[one_way][jet]") {
  const double U = 10.0, w = 0.25;  // a Gaussian jet of width w decaying along s
  auto jet = [&](double s, double r) {
    const double g = std::exp(-r * r / (w * w));
    return Vec3(U * (1.0 - 0.3 * s) * g, 0.1 * U * (r / w) * g, 0.0);
  };
  auto jet_3d = [&](const Vec3& p) {  // the same jet, in 3D around the axis (y, z) = (0.3, 0.3)
    const Vec3 d(0.0, p.y() - 0.3, p.z() - 0.3);
    const double r = d.norm();
    const Vec3 u = jet(p.x(), r);
    return Vec3(u.x() * Vec3::UnitX() + (r > 0 ? Vec3(u.y() * d / r) : Vec3::Zero()));
  };
  OneWayField revolved = axisymmetric_field(jet, {100, 50, 0});  // squares of 0.01
  OneWayField solid = field_3d(jet_3d, {20, 24, 24});            // cells 0.05 × 0.025 × 0.025
  const Vec3 o(0.4, -0.2, 1.0), a = Vec3(0.0, -1.0, 1.0).normalized();
  revolved.add_copy(o, a);
  solid.add_copy(o, a);
  // Both are P1 interpolants of one smooth field: |u − I u| ≤ ½ h² M with h the longest cell
  // edge (2D: 0.01 √2; 3D: √(0.05² + 2·0.025²)) and M the largest second derivative of u,
  // ≤ 2.5 U/w² (the Gaussian's 2/w² at the axis, u_r's ≤ 0.3/w², 10 % for the s terms).
  const double M = 2.5 * U / (w * w), h2 = 0.01 * std::sqrt(2.0),
               h3 = std::sqrt(0.05 * 0.05 + 2 * 0.025 * 0.025);
  const double tol = 0.5 * (h2 * h2 + h3 * h3) * M;
  const Vec3 e1 = normal_to(a), e2 = a.cross(e1);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  double worst = 0.0;
  for (int i = 0; i < 300; ++i) {
    const double s = 0.05 + 0.8 * u01(rng), r = 0.25 * u01(rng), phi = 2 * M_PI * u01(rng);
    const Vec3 e_r = std::cos(phi) * e1 + std::sin(phi) * e2;
    const Vec3 x = o + s * a + r * e_r;
    const Vec3 ur = revolved.sample(x, 0.0), us = solid.sample(x, 0.0);
    worst = std::max(worst, (ur - us).norm());
    CHECK((ur - us).norm() < tol);
    CHECK(std::abs(ur.dot(a.cross(e_r))) < 1e-12 * U);  // no swirl in the revolved field
  }
  std::printf("revolved vs 3D jet: max |difference| %.3e m/s (bound %.3e, U = %.1f)\n", worst, tol,
              U);
}

TEST_CASE("a bar of jet copies samples what every active copy in index order gives",
          "[one_way][jet]") {
  OneWayField f = axisymmetric_field(linear_sr);
  const Vec3 a(0.0, -1.0, 0.0);  // blowing down, nozzles along z every 0.3 (radius 0.5: overlaps)
  for (int k = 0; k < 12; ++k) {
    const Vec3 o(0.0, 0.0, 0.3 * k);
    if (k % 4 == 3)
      f.add_switched_copy(o, a, k % 8 == 3);
    else
      f.add_copy(o, a,
                 k % 4 == 0 ? std::vector<Interval>{}
                            : std::vector<Interval>{{0.1 * (k % 4), 0.1 * (k % 4) + 0.15}});
  }
  REQUIRE(f.n_copies() == 12);
  // The map written out for one copy, against sample_copy (rounding only: a linear field).
  for (int k : {0, 5, 11}) {
    const Vec3 x(0.13, -0.4, 0.3 * k + 0.07);
    const Vec3 d = x - f.offset(k);
    const double s = d.dot(a);
    const Vec3 rad = d - s * a;
    const Vec3 want = linear_sr(s, rad.norm());
    CHECK((f.sample_copy(k, x) - (want.x() * a + want.y() * rad.normalized())).norm() < 1e-12);
  }
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  int n_hit = 0, n_overlap = 0;
  for (int i = 0; i < 4000; ++i) {
    const Vec3 x(-0.7 + 1.4 * u01(rng), 0.2 - 1.3 * u01(rng), -0.7 + 4.8 * u01(rng));
    const double t = 0.5 * u01(rng);
    Vec3 best = Vec3::Zero();
    double best_norm = -1.0;
    int n_in = 0;
    for (int k = 0; k < f.n_copies(); ++k) {
      if (!f.active(k, t)) continue;
      const Vec3 u = f.sample_copy(k, x);
      n_in += u.squaredNorm() > 0.0;
      if (u.squaredNorm() > best_norm) {
        best = u;
        best_norm = u.squaredNorm();
      }
    }
    n_hit += n_in > 0;
    n_overlap += n_in > 1;
    INFO("x = (" << x.x() << ", " << x.y() << ", " << x.z() << "), t = " << t);
    CHECK(same_bits(f.sample(x, t), best));
  }
  std::printf("bar of 12 jets: %d of 4000 points in a jet, %d in overlapping jets\n", n_hit,
              n_overlap);
  // The always-on copies 3 and 4 alone overlap in a lens of 0.49 of the 6.72 (x, z) area
  // and over 1.0 of the 1.3 in y: ~230 of 4000 points (±15), more with the scheduled ones.
  CHECK(n_overlap > 150);
}

TEST_CASE("a jet field's frame is written to and read back from its HDF5 file", "[one_way][jet]") {
  const auto dir =
      std::filesystem::temp_directory_path() / ("sortflow_jet_frame_" + std::to_string(getpid()));
  Mesh m = make_box_mesh(2, {6, 4, 0}, Vec3(1.0, 0.5, 0.0));
  std::vector<double> u(3 * m.n_nodes());
  for (std::size_t i = 0; i < m.n_nodes(); ++i) {
    const Vec3 v =
        linear_sr(m.node(static_cast<Index>(i)).x() - 0.1, m.node(static_cast<Index>(i)).y());
    for (int k = 0; k < 3; ++k) u[3 * i + k] = v[k];
  }
  {
    XdmfFieldWriter w(dir, "jet_field", m);
    w.write(0.5, {{"velocity", 3, u.data()}});
  }
  const auto h5 = dir / "jet_field.h5";
  CHECK(!read_jet_frame(h5));
  {
    OneWayField plain = OneWayField::load(h5);
    CHECK(!plain.jet_frame());
    CHECK_THROWS_AS(plain.add_copy(Vec3::Zero(), Vec3::UnitX()), std::logic_error);  // no frame
  }
  JetFrame frame;
  frame.origin = Vec3(0.1, 0.0, 0.0);
  frame.exit_diameter = 2.2e-3;
  frame.nozzle_diameter = 2e-3;
  frame.exit_velocity = 323.9;
  frame.density = 1.204;
  frame.viscosity = 1.81e-5;
  write_jet_frame(h5, frame);
  write_jet_frame(h5, frame);  // replaces
  const auto back = read_jet_frame(h5);
  REQUIRE(back);
  CHECK(back->axisymmetric);
  CHECK(back->origin == frame.origin);
  CHECK(back->axis == Vec3::UnitX());
  CHECK(back->exit_diameter == frame.exit_diameter);
  CHECK(back->nozzle_diameter == frame.nozzle_diameter);
  CHECK(back->exit_velocity == frame.exit_velocity);
  CHECK(back->density == frame.density);
  CHECK(back->viscosity == frame.viscosity);
  OneWayField f = OneWayField::load(h5);
  REQUIRE(f.jet_frame());
  const Vec3 o(0.0, 1.0, 0.0), a(0.0, 0.0, 1.0);
  f.add_copy(o, a);
  CHECK((f.sample(o + 0.4 * a + 0.2 * Vec3::UnitX(), 0.0) -
         (linear_sr(0.4, 0.2).x() * a + linear_sr(0.4, 0.2).y() * Vec3::UnitX()))
            .norm() < 1e-12);
  CHECK_THROWS_AS(f.add_copy(o), std::logic_error);  // all jets or all translations
  // A malformed frame: origin with two values.
  {
    hid_t file = H5Fopen(h5.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    hid_t g = H5Gopen2(file, "/jet", H5P_DEFAULT);
    H5Adelete(g, "origin");
    hsize_t n = 2;
    hid_t space = H5Screate_simple(1, &n, nullptr);
    hid_t at = H5Acreate2(g, "origin", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT);
    const double two[2] = {0.1, 0.0};
    H5Awrite(at, H5T_NATIVE_DOUBLE, two);
    H5Aclose(at);
    H5Sclose(space);
    H5Gclose(g);
    H5Fclose(file);
  }
  CHECK_THROWS_WITH(OneWayField::load(h5), Catch::Contains("origin") && Catch::Contains("3 value"));
  CHECK_THROWS_AS(OneWayField::load(h5), InputError);
  std::filesystem::remove_all(dir);
}

TEST_CASE("jet copies refuse a frame or an axis that does not fit", "[one_way][jet]") {
  OneWayField f2 = axisymmetric_field(linear_sr);
  CHECK_THROWS_AS(f2.add_copy(Vec3::Zero(), Vec3::Zero()), std::invalid_argument);
  CHECK_THROWS_AS(f2.add_copy(Vec3::Zero(), Vec3::UnitX(), {{0.3, 0.2}}), std::invalid_argument);
  JetFrame bent;
  bent.axis = Vec3(1.0, 0.1, 0.0);
  Mesh m2 = make_box_mesh(2, {2, 2, 0}, Vec3(1.0, 1.0, 0.0));
  OneWayField g(std::move(m2), std::vector<Vec3>(9, Vec3::Zero()));
  CHECK_THROWS_AS(g.set_jet_frame(bent), std::invalid_argument);  // axisymmetric: the axis is +x
  JetFrame off_axis;
  off_axis.origin = Vec3(0.0, 0.2, 0.0);
  CHECK_THROWS_AS(g.set_jet_frame(off_axis), std::invalid_argument);
  JetFrame solid;
  solid.axisymmetric = false;
  CHECK_THROWS_AS(g.set_jet_frame(solid), std::invalid_argument);  // a 3D frame on a 2D mesh
  OneWayField h = field_3d(linear_3d);
  CHECK_THROWS_AS(h.set_jet_frame(JetFrame{}), std::invalid_argument);  // axisymmetric on a 3D mesh
  h.add_copy(Vec3::Zero(), Vec3::UnitY());
  solid.axis = Vec3::UnitX();
  CHECK_THROWS_AS(h.set_jet_frame(solid), std::invalid_argument);  // after jet copies
}
