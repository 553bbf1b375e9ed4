// Unit tests of the shape library (contact_nscd/cluster_shape.h): one sphere exact; two
// disjoint spheres = the sum with the parallel-axis theorem (closed form and quadrature); the
// principal frame of a rotated and translated input gives the same shape; the generators'
// member counts, extents and errors; CSV and inline tables (errors name the file and line / the
// row); the projected area of disks; the crosswise sphericity of a sphere (1) and of a long
// cylinder along and across its axis; the fragment generator's target volume, containment,
// connectivity and determinism; the banner line.
#include <unistd.h>
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <stdexcept>
#include <string>

#include "contact_nscd/cluster_shape.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

constexpr double pi = std::numbers::pi;

/// The message of the std::invalid_argument f throws ("" if none).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

/// A CSV file in the temporary directory, removed at the end of the test.
struct TempFile {
  std::string path;
  explicit TempFile(const std::string& text, const std::string& tag) {
    path = (std::filesystem::temp_directory_path() /
            ("sortflow_shape_" + tag + "_" + std::to_string(::getpid()) + ".csv"))
               .string();
    std::ofstream(path) << text;
  }
  ~TempFile() { std::filesystem::remove(path); }
};

double ball_volume(double r) {
  return 4.0 / 3.0 * pi * r * r * r;
}

Members body_members(const ClusterShape& s) {
  Members m;
  for (Index i = 0; i < s.size(); ++i) m.push_back({s.offsets[i], s.radii[i]});
  return m;
}

}  // namespace

TEST_CASE("one sphere is exact", "[cluster_shape]") {
  const double r = 0.002;
  const Vec3 c(0.1, -0.2, 0.3);
  const ClusterShape s = make_cluster_shape("ball", {{c, r}});
  const double v = ball_volume(r);
  CHECK(s.size() == 1);
  CHECK(s.volume == Approx(v).epsilon(1e-15));
  for (int k = 0; k < 3; ++k) CHECK(s.inertia[k] == Approx(0.4 * v * r * r).epsilon(1e-15));
  CHECK(s.area == Approx(4 * pi * r * r).epsilon(1e-15));
  CHECK(s.equivalent_diameter == Approx(2 * r).epsilon(1e-15));
  CHECK(s.sphericity == Approx(1.0).epsilon(1e-14));
  CHECK(s.bounding_radius == Approx(r).epsilon(1e-15));
  CHECK(s.offsets[0].norm() < 1e-18);
  CHECK((s.input_centroid - c).norm() < 1e-15);
  for (const Vec3& d : {Vec3(1, 0, 0), Vec3(0.3, -2, 0.7), Vec3(0, 0, -1), Vec3(-1, 1, 1e-9)})
    CHECK(s.crosswise_sphericity(d) == Approx(1.0).epsilon(1e-14));
}

TEST_CASE("two disjoint spheres: the sum with the parallel-axis theorem", "[cluster_shape]") {
  const double r1 = 1.0, r2 = 0.5, d = 3.0;
  const Vec3 e = Vec3(1, 1, 0).normalized(), c1(0.5, 0, -1), c2 = c1 + d * e;
  const double v1 = ball_volume(r1), v2 = ball_volume(r2), v = v1 + v2;
  const double x1 = d * v2 / v, x2 = d * v1 / v;  // distances of the centres from the centroid
  const double j_axis = 0.4 * (v1 * r1 * r1 + v2 * r2 * r2);
  const double j_trans = j_axis + v1 * x1 * x1 + v2 * x2 * x2;
  const Members pair{{c1, r1}, {c2, r2}};
  // The closed form (two members) and the quadrature (a third member buried in the first).
  const Members triple{{c1, r1}, {c2, r2}, {c1 + Vec3(0.1, 0.2, 0), 0.3}};
  for (const auto* m : {&pair, &triple}) {
    const ClusterShape s = make_cluster_shape("pair", *m);
    CHECK(s.volume == Approx(v).epsilon(1e-14));
    CHECK(s.area == Approx(4 * pi * (r1 * r1 + r2 * r2)).epsilon(1e-13));
    CHECK(s.inertia[0] == Approx(j_axis).epsilon(1e-13));
    CHECK(s.inertia[1] == Approx(j_trans).epsilon(1e-13));
    CHECK(s.inertia[2] == Approx(j_trans).epsilon(1e-13));
    CHECK((s.input_centroid - (v1 * c1 + v2 * c2) / v).norm() < 1e-13);
    // The line of centres is the axis of least inertia, body x.
    CHECK(std::abs(s.offsets[0].x()) == Approx(x1).epsilon(1e-13));
    CHECK(s.offsets[0].tail<2>().norm() < 1e-12);
    CHECK(s.bounding_radius == Approx(x2 + r2).epsilon(1e-13));
  }
}

TEST_CASE("union_moments: containment and quadrature of isolated members", "[cluster_shape]") {
  // One ball inside another: the larger ball, by the closed form and by the quadrature.
  const Members nested{{Vec3(0, 0, 0), 1.0}, {Vec3(0.2, 0.1, 0), 0.5}};
  for (const auto& u : {union_moments(nested), union_moments_quadrature(nested)}) {
    CHECK(u.volume == Approx(ball_volume(1.0)).epsilon(1e-14));
    CHECK(u.area == Approx(4 * pi).epsilon(1e-14));
    CHECK(u.centroid.norm() < 1e-14);
  }
  // A duplicated member counts once.
  const Members dup{{Vec3(0, 0, 0), 1.0}, {Vec3(1, 0, 0), 0.8}, {Vec3(0, 0, 0), 1.0}};
  const Members once{{Vec3(0, 0, 0), 1.0}, {Vec3(1, 0, 0), 0.8}};
  CHECK(union_moments(dup).volume == Approx(union_moments(once).volume).epsilon(1e-12));
  CHECK(union_moments(dup).area == Approx(union_moments(once).area).epsilon(1e-12));
}

TEST_CASE("the principal frame does not depend on the input frame", "[cluster_shape]") {
  const Members m{{Vec3(0, 0, 0), 1.0},
                  {Vec3(1.2, 0.3, 0), 0.8},
                  {Vec3(0.5, 1.0, 0.4), 0.7},
                  {Vec3(-0.3, 0.4, 0.9), 0.6}};
  const Mat3 rot = Eigen::AngleAxisd(0.7, Vec3(1, -2, 0.5).normalized()).toRotationMatrix();
  const Vec3 shift(10, -3, 2);
  Members moved;
  for (const auto& s : m) moved.push_back({rot * s.centre + shift, s.radius});
  const ClusterShape a = make_cluster_shape("a", m), b = make_cluster_shape("b", moved);
  CHECK(b.volume == Approx(a.volume).epsilon(1e-12));
  CHECK(b.area == Approx(a.area).epsilon(1e-12));
  for (int k = 0; k < 3; ++k) CHECK(b.inertia[k] == Approx(a.inertia[k]).epsilon(1e-12));
  CHECK(a.inertia[0] <= a.inertia[1]);
  CHECK(a.inertia[1] <= a.inertia[2]);
  for (Index i = 0; i < a.size(); ++i) {
    CHECK((b.offsets[i] - a.offsets[i]).norm() < 1e-11);
    // The body frame maps back onto the input members.
    CHECK((a.input_centroid + a.body_to_input * a.offsets[i] - m[i].centre).norm() < 1e-13);
    CHECK((b.input_centroid + b.body_to_input * b.offsets[i] - moved[i].centre).norm() < 1e-12);
  }
  CHECK((a.body_to_input.transpose() * a.body_to_input - Mat3::Identity()).norm() < 1e-14);
  CHECK(a.body_to_input.determinant() == Approx(1.0).epsilon(1e-14));
  // The body frame is the principal frame: the inertia tensor is diagonal there.
  const UnionMoments um = union_moments(body_members(a));
  CHECK(um.centroid.norm() < 1e-12);
  CHECK((um.inertia - Mat3(a.inertia.asDiagonal())).norm() < 1e-11 * a.inertia.norm());
}

TEST_CASE("cylinder generator: count, extent, flush ends and errors", "[cluster_shape]") {
  const double length = 9e-3, diameter = 3e-3;
  const Members m = cylinder_members(length, diameter, 20);
  REQUIRE(m.size() == 20);
  for (const auto& s : m) {
    CHECK(s.radius == 0.5 * diameter);
    CHECK(s.centre.head<2>().norm() == 0.0);
  }
  CHECK(m.front().centre.z() - m.front().radius == Approx(-0.5 * length).epsilon(1e-14));
  CHECK(m.back().centre.z() + m.back().radius == Approx(0.5 * length).epsilon(1e-14));
  for (std::size_t k = 1; k < m.size(); ++k)
    CHECK(m[k].centre.z() - m[k - 1].centre.z() == Approx((length - diameter) / 19).epsilon(1e-12));
  const ClusterShape s = make_cluster_shape("cylinder", m);
  CHECK(s.bounding_radius == Approx(0.5 * length).epsilon(1e-12));
  CHECK(std::abs(s.offsets.front().x()) == Approx(0.5 * (length - diameter)).epsilon(1e-12));
  CHECK(s.inertia[1] == Approx(s.inertia[2]).epsilon(1e-12));  // axisymmetric
  CHECK(cylinder_members(diameter, diameter, 1).size() == 1);
  CHECK(error_of([&] { cylinder_members(length, diameter, 1); }).find("one sphere") !=
        std::string::npos);
  CHECK(error_of([&] { cylinder_members(length, diameter, 2); }).find("at least 3 spheres") !=
        std::string::npos);
  CHECK(error_of([&] { cylinder_members(1e-3, diameter, 4); }).find("length must be >=") !=
        std::string::npos);
  CHECK(error_of([&] { cylinder_members(length, -1, 4); }).find("diameter must be > 0") !=
        std::string::npos);
}

TEST_CASE("plate generator: count, extents and errors", "[cluster_shape]") {
  const double a = 6e-3, b = 5e-3, c = 2e-3;
  const Members m = plate_members(a, b, c);
  CHECK(m.size() == 20);  // (6 - 2) / 1 + 1 = 5 by (5 - 2) / 1 + 1 = 4
  Vec3 lo = Vec3::Constant(1e9), hi = -lo;
  for (const auto& s : m) {
    CHECK(s.radius == 0.5 * c);
    lo = lo.cwiseMin(s.centre - Vec3::Constant(s.radius));
    hi = hi.cwiseMax(s.centre + Vec3::Constant(s.radius));
  }
  CHECK((hi - lo - Vec3(a, b, c)).norm() < 1e-15);
  CHECK((hi + lo).norm() < 1e-15);
  CHECK(plate_members(a, b, c, 0.2).size() == 11 * 9);
  CHECK(plate_members(c, c, c).size() == 1);
  // In the body frame the plate's normal (largest inertia) is z, its long side x.
  const ClusterShape s = make_cluster_shape("plate", m);
  double z_extent = 0, x_extent = 0;
  for (Index i = 0; i < s.size(); ++i) {
    z_extent = std::max(z_extent, std::abs(s.offsets[i].z()) + s.radii[i]);
    x_extent = std::max(x_extent, std::abs(s.offsets[i].x()) + s.radii[i]);
  }
  CHECK(z_extent == Approx(0.5 * c).epsilon(1e-12));
  CHECK(x_extent == Approx(0.5 * a).epsilon(1e-12));
  CHECK(error_of([&] { plate_members(a, b, 0); }).find("thickness c must be > 0") !=
        std::string::npos);
  CHECK(error_of([&] { plate_members(1e-3, b, c); }).find("a must be >= c") != std::string::npos);
  CHECK(error_of([&] { plate_members(a, b, c, 1.5); }).find("max_spacing") != std::string::npos);
}

TEST_CASE("fragment generator: target volume, inside the ellipsoid, connected, seeded",
          "[cluster_shape]") {
  const Vec3 axes(3e-3, 2e-3, 1.5e-3);
  const double target = 20e-9;
  const Members raw = fragment_members(7, 15, axes, 0.0);
  const Members m = fragment_members(7, 15, axes, target);
  REQUIRE(raw.size() == 15);
  REQUIRE(m.size() == 15);
  // The target volume is met (to the quadrature's accuracy).
  CHECK(union_moments(m).volume == Approx(target).epsilon(1e-10));
  // Scaling is uniform about the origin.
  const double scale = m[0].radius / raw[0].radius;
  for (std::size_t i = 0; i < m.size(); ++i) {
    CHECK(m[i].radius == Approx(scale * raw[i].radius).epsilon(1e-14));
    CHECK((m[i].centre - scale * raw[i].centre).norm() < 1e-14 * scale * axes.norm());
  }
  // Every unscaled member ball lies inside the ellipsoid: points on its surface are inside.
  for (const auto& s : raw)
    for (int k = 0; k < 200; ++k) {
      const double z = 1 - (2 * k + 1) / 200.0, ph = k * pi * (3 - std::sqrt(5.0));
      const Vec3 w(std::sqrt(1 - z * z) * std::cos(ph), std::sqrt(1 - z * z) * std::sin(ph), z);
      CHECK((s.centre + s.radius * w).cwiseQuotient(axes).squaredNorm() <= 1 + 1e-12);
    }
  // Each member overlaps an earlier one (the union is connected).
  for (std::size_t i = 1; i < raw.size(); ++i) {
    bool attached = false;
    for (std::size_t j = 0; j < i; ++j)
      attached = attached || (raw[i].centre - raw[j].centre).norm() < raw[i].radius + raw[j].radius;
    CHECK(attached);
  }
  // Deterministic for a seed; another seed gives another shape.
  const Members again = fragment_members(7, 15, axes, target);
  for (std::size_t i = 0; i < m.size(); ++i) {
    CHECK(again[i].centre == m[i].centre);
    CHECK(again[i].radius == m[i].radius);
  }
  CHECK(fragment_members(8, 15, axes, target)[0].centre != m[0].centre);
  CHECK(error_of([&] { fragment_members(1, 0, axes, target); }).find("spheres must be >= 1") !=
        std::string::npos);
  CHECK(error_of([&] { fragment_members(1, 5, Vec3(1, 0, 1), target); }).find("semi-axes") !=
        std::string::npos);
  CHECK(error_of([&] { fragment_members(1, 5, axes, -1); }).find("target volume") !=
        std::string::npos);
}

TEST_CASE("members from a CSV file and from a table", "[cluster_shape]") {
  {
    TempFile f(
        "# a test shape (m)\nx, y, z, r\n0,0,0,0.001\n\n0.001, 0, 0, 0.0008  # second\n"
        "-1e-3,5e-4,0,1e-3\n",
        "ok");
    const Members m = members_from_csv(f.path);
    REQUIRE(m.size() == 3);
    CHECK(m[1].centre == Vec3(0.001, 0, 0));
    CHECK(m[1].radius == 0.0008);
    CHECK(m[2].centre == Vec3(-1e-3, 5e-4, 0));
  }
  auto csv_error = [](const std::string& text, const std::string& tag) {
    TempFile f(text, tag);
    return std::make_pair(error_of([&] { members_from_csv(f.path); }), f.path);
  };
  {
    auto [msg, path] = csv_error("x,y,r\n0,0,0\n", "header");
    CHECK(msg.find(path + ":1: expected the header x,y,z,r") != std::string::npos);
  }
  {
    auto [msg, path] = csv_error("x,y,z,r\n0,0,0,1\n\n0,0,1\n", "count");
    CHECK(msg.find(path + ":4: expected 4 values x,y,z,r, got 3") != std::string::npos);
  }
  {
    auto [msg, path] = csv_error("x,y,z,r\n# c\n0,abc,0,1\n", "number");
    CHECK(msg.find(path + ":3: value 2 ('abc') is not a finite number") != std::string::npos);
  }
  {
    auto [msg, path] = csv_error("x,y,z,r\n0,0,0,1\n1,0,0,-0.5\n", "radius");
    CHECK(msg.find(path + ":3: radius must be > 0, got -0.5") != std::string::npos);
  }
  {
    auto [msg, path] = csv_error("x,y,z,r\n", "empty");
    CHECK(msg.find(path + ": no member rows") != std::string::npos);
  }
  CHECK(error_of([] {
          members_from_csv("/nonexistent/shape.csv");
        }).find("cannot open shape file '/nonexistent/shape.csv'") != std::string::npos);
  const Members t = members_from_table({{0, 0, 0, 1e-3}, {1e-3, 0, 0, 5e-4}});
  REQUIRE(t.size() == 2);
  CHECK(t[1].centre == Vec3(1e-3, 0, 0));
  CHECK(error_of([] {
          members_from_table({{0, 0, 0, 1}, {1, 0, 0, 0}});
        }).find("shape table row 2: radius must be > 0") != std::string::npos);
  CHECK(error_of([] {
          members_from_table({{0, NAN, 0, 1}});
        }).find("row 1: value 2 must be finite") != std::string::npos);
  CHECK(error_of([] { members_from_table({}); }).find("at least one row") != std::string::npos);
}

TEST_CASE("invalid members are rejected with the member named", "[cluster_shape]") {
  CHECK(error_of([] {
          make_cluster_shape("s", {});
        }).find("shape 's': needs at least one member") != std::string::npos);
  CHECK(error_of([] {
          make_cluster_shape("s", {{Vec3(0, 0, 0), 1}, {Vec3(NAN, 0, 0), 1}});
        }).find("shape 's': member 2: centre must be finite") != std::string::npos);
  CHECK(error_of([] {
          make_cluster_shape("s", {{Vec3(0, 0, 0), -1}});
        }).find("member 1: radius must be finite and > 0, got -1") != std::string::npos);
  CHECK(error_of([] {
          make_cluster_shape("s", {{Vec3(0, 0, 0), INFINITY}});
        }).find("member 1: radius") != std::string::npos);
  MassQuadrature q;
  q.n_projection = 10;
  CHECK(error_of([&] {
          make_cluster_shape("s", {{Vec3(0, 0, 0), 1}}, q);
        }).find("n_projection must be odd") != std::string::npos);
}

TEST_CASE("projected area of unions of disks", "[cluster_shape]") {
  const double r1 = 1.0, r2 = 0.6;
  const Vec3 n = Vec3::UnitZ();
  CHECK(projected_area({{Vec3(1, 2, 3), r1}}, n) == Approx(pi).epsilon(1e-15));
  // Disjoint in the projection (though they overlap in 3D along n): the sum.
  CHECK(projected_area({{Vec3(0, 0, 0), r1}, {Vec3(2, 0, 0.1), r2}}, n) ==
        Approx(pi * (r1 * r1 + r2 * r2)).epsilon(1e-14));
  // Overlapping disks at distance d: the sum minus the 2D lens,
  // lens = r1² acos(c1) + r2² acos(c2) - ½ sqrt((-d+r1+r2)(d+r1-r2)(d-r1+r2)(d+r1+r2)).
  const double d = 1.1;
  const double c1 = (d * d + r1 * r1 - r2 * r2) / (2 * d * r1);
  const double c2 = (d * d + r2 * r2 - r1 * r1) / (2 * d * r2);
  const double lens =
      r1 * r1 * std::acos(c1) + r2 * r2 * std::acos(c2) -
      0.5 * std::sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2));
  const Members pair{{Vec3(0, 0, 0), r1}, {Vec3(d, 0, 5), r2}};
  CHECK(projected_area(pair, n) == Approx(pi * (r1 * r1 + r2 * r2) - lens).epsilon(1e-14));
  CHECK(projected_area(pair, -2 * n) == Approx(projected_area(pair, n)).epsilon(1e-15));
  // Seen along the line of centres: the larger disk.
  CHECK(projected_area({{Vec3(0, 0, 0), r1}, {Vec3(0, 0, 5), r2}}, n) == Approx(pi).epsilon(1e-15));
}

TEST_CASE("crosswise sphericity of a long cylinder: along its axis > 1 > across",
          "[cluster_shape]") {
  // From the formula first: φ⊥ = (π d_eq² / 4) / A⊥. Seen along the axis the shadow is one
  // disk of the cylinder's diameter D, so φ⊥(along) = (d_eq / D)², and d_eq > D for any
  // cylinder longer than 2/3 D (solid: d_eq³ = 3/2 D² L), so φ⊥(along) > 1; across, the shadow
  // is about L D (a stadium of the spheres: (L - D) D + π D²/4 minus the grooves), so for
  // L = 3 D: φ⊥(across) ~ (π/4) (4.5)^(2/3) / 3 ~ 0.71 < 1 (the union's slightly smaller volume
  // lowers both a little).
  const double length = 9e-3, diameter = 3e-3;
  const ClusterShape s = make_cluster_shape("cylinder", cylinder_members(length, diameter, 20));
  const double along = s.crosswise_sphericity(Vec3::UnitX());
  const double across_y = s.crosswise_sphericity(Vec3::UnitY());
  const double across_z = s.crosswise_sphericity(Vec3(0, 0, -1));
  CHECK(along == Approx(std::pow(s.equivalent_diameter / diameter, 2)).epsilon(1e-12));
  CHECK(along > 1.0);
  CHECK(across_y < 1.0);
  CHECK(across_y == Approx(across_z).epsilon(1e-9));
  const double exact_across = 0.25 * pi * std::pow(s.equivalent_diameter, 2) /
                              projected_area(body_members(s), Vec3::UnitY());
  CHECK(across_y == Approx(exact_across).epsilon(1e-12));  // a table node
  CHECK(across_y == Approx(0.71).margin(0.01));
  // Sign of the direction does not matter; a tilted direction lies in between.
  CHECK(s.crosswise_sphericity(-Vec3::UnitX()) == along);
  const double tilted = s.crosswise_sphericity(Vec3(1, 0.5, 0.2));
  CHECK(tilted < along);
  CHECK(tilted > across_y);
}

TEST_CASE("describe: the banner line", "[cluster_shape]") {
  const ClusterShape s = make_cluster_shape("peppercorn", {{Vec3(0, 0, 0), 1e-3}});
  const std::string line = describe(s);
  CHECK(line.find("shape peppercorn: 1 spheres") != std::string::npos);
  CHECK(line.find("V = 4.189e-09 m3") != std::string::npos);
  CHECK(line.find("d_eq = 0.002 m") != std::string::npos);
  CHECK(line.find("sphericity = 1.0000") != std::string::npos);
  CHECK(line.find("I/rho = (1.676e-15, 1.676e-15, 1.676e-15) m5") != std::string::npos);
}
