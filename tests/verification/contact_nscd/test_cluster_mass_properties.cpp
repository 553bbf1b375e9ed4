// Verification of the mass properties of rigid clusters of spheres (contact_nscd/cluster_shape.h)
// against closed forms, with the tolerances the header states:
//
// * two overlapping spheres against the union written with the exact lens formulas (the two
//   spherical caps: V = π h² (3R - h)/3, centroid 3 (2R - h)² / (4 (3R - h)) from the sphere's
//   centre, axial moment π h³ (20 R² - 15 R h + 3 h²)/30, transverse moment about the sphere's
//   centre π h² (60 R³ - 80 R² h + 45 R h² - 9 h³)/60; lens volume π (r1 + r2 - d)² (d² +
//   2 d (r1 + r2) - 3 (r1 - r2)²)/(12 d)): the closed form to 1e-12 (issue 17 asks 1e-6) and
//   the N-member quadrature to its stated 1e-10;
// * rings of spheres in which only neighbours overlap (no point in three balls): the union by
//   inclusion–exclusion (balls minus lenses) is exact, and exercises the quadrature with caps
//   that no single pole can centre (tangency breakpoints): stated 1e-10;
// * a 20-sphere cylinder (9 × 3 mm): the quadrature against the exact union of a collinear chain
//   of equal spheres (its profile is the nearest sphere's), against itself at higher resolution,
//   and against the solid cylinder with the deficit the sphere approximation implies, computed
//   before running from the missing volume (two end rims, cylinder minus hemisphere, and n - 1
//   grooves between neighbours): expected relative deficits V 11.36 %, J_axis 16.05 %,
//   J_transverse 27.32 % (rigorous cruder bounds: ΔJ_a <= ΔV r², ΔJ_t <= ΔV (L²/4 + r²), i.e.
//   22.7 % and 34.9 %); asserted to 1e-9 of the solid's values;
// * seeded fragments and a plate: converged (default against n_azimuth = 40, n_polar = 24) and
//   invariant under a rotation of the input (another choice of poles): stated 1e-10;
// * the sphericity of a sphere is 1 within the area accuracy, by the closed form and by the
//   quadrature (a ball with members buried inside and duplicates);
// * the projected-area table against the exact projected area at 2000 random directions: stated
//   1e-2 worst, 1e-3 mean.
// Measured errors are printed.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "contact_nscd/cluster_shape.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

constexpr double pi = std::numbers::pi;
constexpr double quadrature_tol = 1e-10;  // stated in cluster_shape.h

/// Moments of a solid of revolution (or a ball) about its own axis: volume, centroid on the
/// axis (from a reference point), axial moment and transverse moment about the centroid.
struct AxialBody {
  double v = 0, xc = 0, ja = 0, jt = 0;
};

/// A spherical cap of a ball of radius R, height h, lying at x in [R - h, R] from the centre.
AxialBody cap(double R, double h) {
  AxialBody c;
  c.v = pi * h * h * (3 * R - h) / 3;
  c.xc = 3 * (2 * R - h) * (2 * R - h) / (4 * (3 * R - h));
  c.ja = pi * std::pow(h, 3) * (20 * R * R - 15 * R * h + 3 * h * h) / 30;
  const double jt_centre =
      pi * h * h * (60 * R * R * R - 80 * R * R * h + 45 * R * h * h - 9 * h * h * h) / 60;
  c.jt = jt_centre - c.v * c.xc * c.xc;
  return c;
}

/// The lens of balls (r1 at x = 0, r2 at x = d), from its two caps; x from ball 1's centre.
AxialBody lens(double r1, double r2, double d) {
  const double a = (d * d + r1 * r1 - r2 * r2) / (2 * d);
  const AxialBody c1 = cap(r1, r1 - a), c2 = cap(r2, r2 - (d - a));
  const double x1 = c1.xc, x2 = d - c2.xc;  // cap 2 points back towards ball 1
  AxialBody l;
  l.v = c1.v + c2.v;
  l.xc = (c1.v * x1 + c2.v * x2) / l.v;
  l.ja = c1.ja + c2.ja;
  l.jt = c1.jt + c1.v * (x1 - l.xc) * (x1 - l.xc) + c2.jt + c2.v * (x2 - l.xc) * (x2 - l.xc);
  return l;
}

/// Inertia tensor of an axisymmetric body (axis e) about its centroid.
Mat3 axial_tensor(const AxialBody& b, const Vec3& e) {
  return b.ja * e * e.transpose() + b.jt * (Mat3::Identity() - e * e.transpose());
}
/// Parallel-axis shift of a body of volume v whose centroid is at y from the reference point.
Mat3 shift(double v, const Vec3& y) {
  return v * (y.squaredNorm() * Mat3::Identity() - y * y.transpose());
}

/// The union by inclusion–exclusion of pairwise lenses: exact when no point is in three balls.
UnionMoments union_without_triples(const Members& m) {
  double v = 0, area = 0;
  Vec3 first = Vec3::Zero();
  struct Part {
    double v;
    Vec3 c;
    Mat3 j;
  };
  std::vector<Part> parts;
  for (const auto& s : m) {
    const double vb = 4.0 / 3.0 * pi * std::pow(s.radius, 3);
    parts.push_back({vb, s.centre, 0.4 * vb * s.radius * s.radius * Mat3::Identity()});
    area += 4 * pi * s.radius * s.radius;
  }
  for (std::size_t i = 0; i < m.size(); ++i)
    for (std::size_t j = i + 1; j < m.size(); ++j) {
      const double r1 = m[i].radius, r2 = m[j].radius;
      const Vec3 dv = m[j].centre - m[i].centre;
      const double d = dv.norm();
      if (d >= r1 + r2) continue;
      REQUIRE(d > std::abs(r1 - r2));
      const Vec3 e = dv / d;
      const AxialBody l = lens(r1, r2, d);
      parts.push_back({-l.v, m[i].centre + l.xc * e, -axial_tensor(l, e)});
      const double a = (d * d + r1 * r1 - r2 * r2) / (2 * d);
      area -= 2 * pi * r1 * (r1 - a) + 2 * pi * r2 * (r2 - (d - a));  // the caps' areas
    }
  for (const auto& p : parts) {
    v += p.v;
    first += p.v * p.c;
  }
  UnionMoments u;
  u.volume = v;
  u.area = area;
  u.centroid = first / v;
  for (const auto& p : parts) u.inertia += p.j + shift(p.v, p.c - u.centroid);
  return u;
}

/// Largest relative difference of volume, area, centroid (relative to V^(1/3)) and tensor.
double difference(const UnionMoments& a, const UnionMoments& b) {
  double e = std::abs(a.volume / b.volume - 1);
  e = std::max(e, std::abs(a.area / b.area - 1));
  e = std::max(e, (a.centroid - b.centroid).norm() / std::cbrt(b.volume));
  return std::max(e, (a.inertia - b.inertia).norm() / b.inertia.norm());
}

Vec3 principal(const Mat3& j) {
  return Eigen::SelfAdjointEigenSolver<Mat3>(j).eigenvalues();
}

/// The exact union of equal spheres (radius r) with centres on the z axis, spacing s <= 2 r:
/// the cross-section is the nearest centre's disk, ρ² = r² - (z - c_k)², so every moment is a
/// sum of polynomial integrals; the area is 2 π r L (Archimedes: a zone's area is 2 π r h).
UnionMoments collinear_chain(double r, const std::vector<double>& c) {
  // ∫ over z in [z0, z1] of ball k (centre ck): V = π ∫ρ², ∫z² dV, ∫ρ² dV (= 2 J_axis).
  double v = 0, z1m = 0, z2m = 0, rho2 = 0;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const double lo = k == 0 ? c[k] - r : 0.5 * (c[k - 1] + c[k]);
    const double hi = k + 1 == c.size() ? c[k] + r : 0.5 * (c[k] + c[k + 1]);
    // Gauss–Legendre with 5 points is exact for these polynomials of degree <= 4 in z.
    const double gx[5] = {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831,
                          0.9061798459386640};
    const double gw[5] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889,
                          0.4786286704993665, 0.2369268850561891};
    for (int q = 0; q < 5; ++q) {
      const double z = 0.5 * (lo + hi) + 0.5 * (hi - lo) * gx[q], w = 0.5 * (hi - lo) * gw[q];
      const double p2 = r * r - (z - c[k]) * (z - c[k]);
      v += w * pi * p2;
      z1m += w * pi * p2 * z;
      z2m += w * pi * p2 * z * z;
      rho2 += w * 0.5 * pi * p2 * p2;
    }
  }
  UnionMoments u;
  u.volume = v;
  const double zc = z1m / v;
  u.centroid = Vec3(0, 0, zc);
  const double ja = rho2, jt = (z2m - v * zc * zc) + 0.5 * rho2;
  u.inertia = Vec3(jt, jt, ja).asDiagonal();
  u.area = 2 * pi * r * (c.back() - c.front() + 2 * r);
  return u;
}

}  // namespace

TEST_CASE("two overlapping spheres: exact lens formulas, closed form and quadrature",
          "[cluster_mass][verification]") {
  double worst_closed = 0, worst_quad = 0, worst_shape = 0;
  for (double r2 : {1.0, 0.6, 0.25})
    for (double f : {1e-6, 0.05, 0.3, 0.5, 0.8, 0.999}) {
      const double r1 = 1.0, gap = r1 + r2 - std::abs(r1 - r2);
      const double d = std::abs(r1 - r2) + f * gap;
      const Vec3 e = Vec3(2, -1, 3).normalized(), c1(0.3, 0.1, -0.2);
      const Members m{{c1, r1}, {c1 + d * e, r2}};
      // The lens volume two ways (the caps against the closed formula).
      const double v_lens = pi * std::pow(r1 + r2 - d, 2) *
                            (d * d + 2 * d * (r1 + r2) - 3 * std::pow(r1 - r2, 2)) / (12 * d);
      CHECK(lens(r1, r2, d).v == Approx(v_lens).epsilon(1e-12));
      const UnionMoments exact = union_without_triples(m);
      const double e_closed = difference(union_moments(m), exact);
      const double e_quad = difference(union_moments_quadrature(m), exact);
      worst_closed = std::max(worst_closed, e_closed);
      worst_quad = std::max(worst_quad, e_quad);
      CHECK(e_closed < 1e-12);
      CHECK(e_quad < quadrature_tol);
      // Through make_cluster_shape on the N-member path: a third member buried in ball 1.
      const ClusterShape s =
          make_cluster_shape("lens", {m[0], m[1], {c1 + 0.2 * r1 * Vec3(0, 1, 0), 0.5 * r1}});
      const Vec3 j = principal(exact.inertia);
      double e_shape = std::abs(s.volume / exact.volume - 1);
      for (int k = 0; k < 3; ++k) e_shape = std::max(e_shape, std::abs(s.inertia[k] / j[k] - 1));
      worst_shape = std::max(worst_shape, e_shape);
      CHECK(e_shape < quadrature_tol);
    }
  std::printf(
      "two spheres vs exact lens formulas: closed form %.1e, quadrature %.1e, shape "
      "(3 members) %.1e\n",
      worst_closed, worst_quad, worst_shape);
}

TEST_CASE("rings of spheres without triple overlaps: inclusion-exclusion is exact",
          "[cluster_mass][verification]") {
  double worst = 0;
  for (int n : {3, 4, 6})
    for (double wiggle : {0.0, 0.3}) {
      // n spheres on a circle, neighbours overlapping, alternately raised by `wiggle`; radii
      // alternate so the caps differ. Non-neighbours do not meet (checked).
      Members m;
      const double radius = 1.0 / (2 * std::sin(pi / n)) * 1.7;
      for (int k = 0; k < n; ++k) {
        const double a = 2 * pi * k / n;
        m.push_back({Vec3(radius * std::cos(a), radius * std::sin(a), k % 2 ? wiggle : -wiggle),
                     k % 2 ? 1.0 : 0.9});
      }
      for (int i = 0; i < n; ++i)
        for (int j = i + 2; j < n; ++j)
          if (!(i == 0 && j == n - 1))
            REQUIRE((m[i].centre - m[j].centre).norm() > m[i].radius + m[j].radius);
      // No point in three balls: each sphere's two caps do not meet (n >= 4), and for n = 3 the
      // three lenses are disjoint (checked by the circles' separation below).
      for (int i = 0; i < n; ++i) {
        const auto& a = m[(i + n - 1) % n];
        const auto& b = m[(i + 1) % n];
        const auto& s = m[i];
        auto cap_angle = [&](const SphereMember& o) {
          const double d = (o.centre - s.centre).norm();
          return std::acos((d * d + s.radius * s.radius - o.radius * o.radius) /
                           (2 * d * s.radius));
        };
        const double between =
            std::acos((a.centre - s.centre).normalized().dot((b.centre - s.centre).normalized()));
        REQUIRE(between > cap_angle(a) + cap_angle(b));
      }
      const UnionMoments exact = union_without_triples(m);
      const double e = difference(union_moments(m), exact);
      worst = std::max(worst, e);
      CHECK(e < quadrature_tol);
    }
  std::printf("rings of 3-6 spheres vs inclusion-exclusion: %.1e\n", worst);
}

TEST_CASE("a 20-sphere cylinder: exact chain, converged quadrature, the solid cylinder",
          "[cluster_mass][verification]") {
  const double length = 9e-3, diameter = 3e-3, r = 0.5 * diameter;
  const int n = 20;
  const Members m = cylinder_members(length, diameter, n);
  std::vector<double> c;
  for (const auto& s : m) c.push_back(s.centre.z());
  const UnionMoments exact = collinear_chain(r, c);
  const UnionMoments quad = union_moments(m);
  MassQuadrature fine;
  fine.n_azimuth = 40;
  fine.n_polar = 24;
  const UnionMoments quad_fine = union_moments(m, fine);
  const double e_exact = difference(quad, exact), e_fine = difference(quad, quad_fine);
  CHECK(e_exact < quadrature_tol);
  CHECK(e_fine < quadrature_tol);
  // Against the solid cylinder: the union lies inside it; the missing volume is two end rims
  // (each: cylinder of height r minus hemisphere) and n - 1 grooves between neighbours
  // (half-spacing h = s/2). Per unit density, with x along the axis from the centre:
  //   rim:    V = π r³/3, ∫ρ² dV = 7 π r⁵/30, ∫x² dV = π (x_n² r³/3 + x_n r⁴/2 + r⁵/5),
  //           x_n = L/2 - r the last centre;
  //   groove: V = 2 π h³/3, ∫ρ² dV = π (2 r² h³/3 - h⁵/5) (the missing annulus between
  //           ρ² = r² - x̃² and r², x̃ the distance to the nearer centre, area π x̃²),
  //           ∫x² dV = π (2 m² h³/3 + h⁵/15), m the groove's mid-point;
  // J_axis = ∫ρ² dV, J_transverse = ∫x² dV + ½ ∫ρ² dV.
  const double s = (length - diameter) / (n - 1), h = 0.5 * s, xn = 0.5 * length - r;
  const double v_cyl = pi * r * r * length;
  const double ja_cyl = 0.5 * v_cyl * r * r, jt_cyl = v_cyl * (3 * r * r + length * length) / 12;
  double dv = 2 * pi * std::pow(r, 3) / 3, drho2 = 2 * 7 * pi * std::pow(r, 5) / 30;
  double dx2 =
      2 * pi * (xn * xn * std::pow(r, 3) / 3 + xn * std::pow(r, 4) / 2 + std::pow(r, 5) / 5);
  for (int k = 0; k + 1 < n; ++k) {
    const double mid = 0.5 * (c[k] + c[k + 1]);
    dv += 2 * pi * std::pow(h, 3) / 3;
    drho2 += pi * (2 * r * r * std::pow(h, 3) / 3 - std::pow(h, 5) / 5);
    dx2 += pi * (2 * mid * mid * std::pow(h, 3) / 3 + std::pow(h, 5) / 15);
  }
  const double dja = drho2, djt = dx2 + 0.5 * drho2;
  const ClusterShape shape = make_cluster_shape("cylinder", m);
  const double v_def = 1 - shape.volume / v_cyl;
  const double ja_def = 1 - shape.inertia[0] / ja_cyl, jt_def = 1 - shape.inertia[2] / jt_cyl;
  CHECK(v_def == Approx(dv / v_cyl).margin(1e-9));
  CHECK(ja_def == Approx(dja / ja_cyl).margin(1e-9));
  CHECK(jt_def == Approx(djt / jt_cyl).margin(1e-9));
  // The numbers stated before running (header comment) and the crude bounds.
  CHECK(v_def == Approx(0.1136).margin(1e-4));
  CHECK(ja_def == Approx(0.1605).margin(1e-4));
  CHECK(jt_def == Approx(0.2732).margin(1e-4));
  CHECK(ja_def <= dv * r * r / ja_cyl);
  CHECK(jt_def <= dv * (0.25 * length * length + r * r) / jt_cyl);
  CHECK(shape.area == Approx(2 * pi * r * length).epsilon(quadrature_tol));
  std::printf(
      "20-sphere cylinder: vs exact chain %.1e, vs fine quadrature %.1e; deficit from "
      "the solid cylinder: V %.2f %%, J_axis %.2f %%, J_transverse %.2f %% (expected "
      "%.2f, %.2f, %.2f)\n",
      e_exact, e_fine, 100 * v_def, 100 * ja_def, 100 * jt_def, 100 * dv / v_cyl,
      100 * dja / ja_cyl, 100 * djt / jt_cyl);
}

TEST_CASE("fragments and a plate: converged and frame-invariant quadrature",
          "[cluster_mass][verification]") {
  MassQuadrature fine;
  fine.n_azimuth = 40;
  fine.n_polar = 24;
  const Mat3 rot = Eigen::AngleAxisd(1.1, Vec3(0.3, 1, -0.4).normalized()).toRotationMatrix();
  double worst_fine = 0, worst_rot = 0, slowest = 0;
  std::vector<Members> shapes;
  for (std::uint64_t seed = 1; seed <= 6; ++seed)
    shapes.push_back(fragment_members(seed, 5 + 3 * static_cast<int>(seed), Vec3(3, 2, 1.5), 0));
  shapes.push_back(plate_members(6, 5, 2));
  for (const auto& m : shapes) {
    const auto t0 = std::chrono::steady_clock::now();
    const UnionMoments u = union_moments(m);
    slowest = std::max(
        slowest, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    const double e_fine = difference(u, union_moments(m, fine));
    Members turned;
    for (const auto& s : m) turned.push_back({rot * s.centre + Vec3(5, -1, 2), s.radius});
    const UnionMoments t = union_moments(turned);
    const Vec3 ja = principal(u.inertia), jb = principal(t.inertia);
    double e_rot = std::max(std::abs(t.volume / u.volume - 1), std::abs(t.area / u.area - 1));
    for (int k = 0; k < 3; ++k) e_rot = std::max(e_rot, std::abs(jb[k] / ja[k] - 1));
    worst_fine = std::max(worst_fine, e_fine);
    worst_rot = std::max(worst_rot, e_rot);
    CHECK(e_fine < quadrature_tol);
    CHECK(e_rot < quadrature_tol);
  }
  std::printf(
      "fragments (8-23 members) and plate: vs fine quadrature %.1e, vs rotated input "
      "%.1e; slowest %.3f s\n",
      worst_fine, worst_rot, slowest);
}

TEST_CASE("the sphericity of a sphere is 1 within the area accuracy",
          "[cluster_mass][verification]") {
  const double r = 2e-3;
  CHECK(make_cluster_shape("ball", {{Vec3(1, 2, 3), r}}).sphericity == Approx(1).epsilon(1e-14));
  // The N-member path: a ball with members inside it (one internally tangent) and a duplicate.
  const Members m{{Vec3(0, 0, 0), r},
                  {Vec3(0.5 * r, 0, 0), 0.5 * r},
                  {Vec3(0, -0.2 * r, 0.3 * r), 0.4 * r},
                  {Vec3(0, 0, 0), r}};
  const ClusterShape s = make_cluster_shape("ball", m);
  CHECK(s.sphericity == Approx(1).epsilon(quadrature_tol));
  CHECK(s.volume == Approx(4.0 / 3.0 * pi * r * r * r).epsilon(quadrature_tol));
  std::printf("sphericity of a sphere: %.16f (N-member path)\n", s.sphericity);
}

TEST_CASE("projected-area table against the exact projected area", "[cluster_mass][verification]") {
  const std::vector<std::pair<const char*, Members>> shapes = {
      {"cylinder 20", cylinder_members(9, 3, 20)},
      {"cylinder 4", cylinder_members(9, 3, 4)},
      {"plate", plate_members(6, 5, 2)},
      {"fragment 1", fragment_members(1, 20, Vec3(3, 2, 1.5), 0)},
      {"fragment 2", fragment_members(2, 8, Vec3(2, 2, 1), 0)},
      {"pair", {{Vec3(0, 0, 0), 1.0}, {Vec3(1.5, 0, 0), 0.7}}}};
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  for (const auto& [name, m] : shapes) {
    const ClusterShape s = make_cluster_shape(name, m);
    Members body;
    for (Index i = 0; i < s.size(); ++i) body.push_back({s.offsets[i], s.radii[i]});
    double worst = 0, mean = 0;
    const int n_dir = 2000;
    for (int k = 0; k < n_dir; ++k) {
      const Vec3 d(normal(rng), normal(rng), normal(rng));
      const double e = std::abs(s.projected_area(d) / projected_area(body, d) - 1);
      worst = std::max(worst, e);
      mean += e / n_dir;
    }
    CHECK(worst < 1e-2);
    CHECK(mean < 1e-3);
    std::printf("projected-area table, %-11s: worst %.1e, mean %.1e\n", name, worst, mean);
  }
}
