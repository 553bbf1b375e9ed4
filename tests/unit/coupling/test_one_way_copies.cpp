// One-way field copies switched at run time and located only near the point:
//  * the switch rule active = switched OR scheduled (a switched copy follows the caller only;
//    switching a scheduled copy on holds it on, off returns it to its schedule), and a grain
//    feeling a valve's jet only in the steps its copy is switched on (OneWayCoupling);
//  * the bounding-box skip: over random points (inside, outside, on the copy boxes' faces, a
//    hair outside the mesh, and in 2D at z ≠ 0) and random switch states, a bar of 60
//    overlapping copies samples bit for bit what locating the point in every active copy in
//    index order gives (the brute force written out here with its own PointLocator).
#include <catch2/catch.hpp>

#include <bit>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <random>
#include <stdexcept>

#include "coupling/one_way_field.h"

using namespace sortflow;
using namespace sortflow::coupling;

namespace {

// A jet-like field: |u| varies in space so overlapping copies compete.
Vec3 jet(const Vec3& x) {
  return Vec3(0.3 - 0.2 * x.x() + x.y() * x.y(), 2.0 - 1.5 * x.y() + 0.4 * x.x(), 0.1 * x.z());
}

OneWayField make_field(int dim) {
  Mesh m = dim == 2 ? make_box_mesh(2, {4, 6, 0}, Vec3(1.0, 1.5, 0.0))
                    : make_box_mesh(3, {3, 4, 2}, Vec3(1.0, 1.5, 0.5));
  std::vector<Vec3> u(m.n_nodes());
  for (std::size_t i = 0; i < m.n_nodes(); ++i) u[i] = jet(m.node(static_cast<Index>(i)));
  return OneWayField(std::move(m), std::move(u));
}

/// Every active copy in index order, the larger |u|² wins, a copy not containing x gives 0.
Vec3 brute_force(const OneWayField& f, const PointLocator& loc, const Vec3& x, double t) {
  Vec3 best = Vec3::Zero();
  double best_norm = -1.0;
  for (int k = 0; k < f.n_copies(); ++k) {
    if (!f.active(k, t)) continue;
    const PointLocation l = loc.locate(x - f.offset(k));
    Vec3 u = Vec3::Zero();
    if (l.found()) {
      const Index* c = f.mesh().cell(l.cell);
      for (int a = 0; a <= f.mesh().dim(); ++a) u += l.bary[a] * f.velocity()[c[a]];
    }
    const double n = u.squaredNorm();
    if (n > best_norm) {
      best = u;
      best_norm = n;
    }
  }
  return best;
}

bool same_bits(const Vec3& a, const Vec3& b) {
  for (int k = 0; k < 3; ++k)
    if (std::bit_cast<std::uint64_t>(a[k]) != std::bit_cast<std::uint64_t>(b[k])) return false;
  return true;
}

}  // namespace

TEST_CASE("copies switched by the caller: active = switched OR scheduled", "[one_way]") {
  OneWayField f = make_field(2);
  const int valve = f.add_switched_copy(Vec3(2.0, 0.0, 0.0));       // the caller's only
  const int timed = f.add_copy(Vec3(4.0, 0.0, 0.0), {{0.1, 0.2}});  // a schedule
  const int always = f.add_copy(Vec3(6.0, 0.0, 0.0));               // always on
  const int open = f.add_switched_copy(Vec3(8.0, 0.0, 0.0), true);  // starts open
  REQUIRE(f.n_copies() == 4);  // the implicit copy at 0 is replaced
  CHECK(!f.active(valve, 0.0));
  CHECK(f.active(open, 0.0));
  CHECK(!f.switched_on(valve));
  f.switch_copy(valve, true);
  CHECK(f.switched_on(valve));
  CHECK(f.active(valve, 0.0));
  CHECK(f.active(valve, 123.0));
  f.switch_copy(valve, false);
  CHECK(!f.active(valve, 0.15));
  // A scheduled copy: on in its interval whatever the switch, on outside it while switched on.
  CHECK(f.active(timed, 0.15));
  CHECK(!f.active(timed, 0.3));
  f.switch_copy(timed, true);
  CHECK(f.active(timed, 0.3));
  f.switch_copy(timed, false);
  CHECK(!f.active(timed, 0.3));
  CHECK(f.active(timed, 0.15));  // off does not cut the interval short
  f.switch_copy(always, false);
  CHECK(f.active(always, 0.3));
  CHECK_THROWS_AS(f.switch_copy(4, true), std::out_of_range);
  CHECK_THROWS_AS(f.switch_copy(-1, true), std::out_of_range);
  // Sampling follows the switch.
  const Vec3 x(2.5, 0.7, 0.0);
  CHECK(f.sample(x, 0.0).norm() == 0.0);
  f.switch_copy(valve, true);
  CHECK(f.sample(x, 0.0) == f.sample_copy(valve, x));
  CHECK((f.sample(x, 0.0) - jet(x - f.offset(valve))).norm() < 0.05);  // P1 of a quadratic
}

TEST_CASE("a valve switched between steps drives a grain only while open", "[one_way]") {
  OneWayField field = make_field(3);
  const int valve = field.add_switched_copy(Vec3(1.0, 0.0, 0.0));
  field.add_switched_copy(Vec3(2.0, 0.0, 0.0), true);  // a neighbour, open, not reaching the grain
  nscd::NscdSettings ns;
  ns.n_threads = 1;
  nscd::GrainSystem grains(3, ns);
  grains.laws().add_material({"glass", 2500.0});
  grains.grains().add(Vec3(1.4, 0.6, 0.25), 2e-3, 2500.0, 0);
  OneWaySettings s;
  s.gravity = Vec3::Zero();
  OneWayCoupling one_way(field, grains, s);
  const double dt = 1e-4;
  one_way.step(dt);  // closed: air at rest, a grain at rest feels nothing
  CHECK(one_way.drag_force()[0].norm() == 0.0);
  CHECK(grains.grains().v[0].norm() == 0.0);
  field.switch_copy(valve, true);
  one_way.step(dt);  // open: pushed along the jet
  const Vec3 u = field.sample(grains.grains().x[0], one_way.time());
  const Vec3 f_open = one_way.drag_force()[0];
  CHECK(f_open.norm() > 0.0);
  CHECK(f_open.dot(u) > 0.999 * f_open.norm() * u.norm());
  const Vec3 v_open = grains.grains().v[0];
  CHECK(v_open.norm() > 0.0);
  field.switch_copy(valve, false);
  one_way.step(dt);  // closed again: the drag now brakes the grain (against its velocity)
  const Vec3 f_closed = one_way.drag_force()[0];
  CHECK(f_closed.dot(v_open) < -0.999 * f_closed.norm() * v_open.norm());
  CHECK(grains.grains().v[0].norm() < v_open.norm());
}

TEST_CASE("locating only in the copies whose box holds the point is exact", "[one_way]") {
  for (int dim : {2, 3}) {
    INFO("dim " << dim);
    OneWayField f = make_field(dim);
    const PointLocator loc(f.mesh());
    const Vec3 lo = f.mesh().lower(), hi = f.mesh().upper();
    std::mt19937 rng(17 + dim);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    // A bar of 60 copies along x, 0.35 apart (each overlaps its neighbours), a few staggered
    // in y; some scheduled, most switched by the caller.
    const int n = 60;
    for (int k = 0; k < n; ++k) {
      const Vec3 o(0.35 * k, k % 7 == 3 ? 0.2 : 0.0, dim == 3 && k % 5 == 1 ? 0.1 : 0.0);
      if (k % 4 == 0)
        f.add_copy(o, {{0.1 * (k % 3), 0.1 * (k % 3) + 0.15}});
      else
        f.add_switched_copy(o, u01(rng) < 0.5);
    }
    const double x_end = 0.35 * (n - 1) + hi.x();
    std::vector<Vec3> points;
    for (int i = 0; i < 4000; ++i) {
      Vec3 x(-0.2 + (x_end + 0.4) * u01(rng), lo.y() - 0.3 + (hi.y() - lo.y() + 0.6) * u01(rng),
             dim == 3 ? lo.z() - 0.1 + (hi.z() - lo.z() + 0.2) * u01(rng) : 0.7 * (u01(rng) - 0.5));
      points.push_back(x);
    }
    // On the copy faces, at the mesh's corners and a hair outside (the locator's tolerance).
    for (int k = 0; k < n; k += 3) {
      const Vec3 o = f.offset(k);
      for (double eps : {0.0, 1e-13, -1e-13, 1e-9, -1e-9}) {
        points.push_back(Vec3(o.x() + lo.x() - eps, o.y() + 0.3, dim == 3 ? o.z() + 0.2 : 0.0));
        points.push_back(Vec3(o.x() + hi.x() + eps, o.y() + hi.y() + eps,
                              dim == 3 ? o.z() + hi.z() + eps : 0.0));
        points.push_back(
            Vec3(o.x() + 0.5, o.y() + lo.y() - eps, dim == 3 ? o.z() + lo.z() - eps : 0.0));
      }
    }
    int n_mismatch = 0, n_nonzero = 0;
    double t_fast = 0.0, t_brute = 0.0;
    std::vector<Vec3> fast(points.size()), brute(points.size());
    for (int round = 0; round < 3; ++round) {
      for (int k = 0; k < n; ++k)  // the valve bar switches between steps
        if (k % 4 != 0) f.switch_copy(k, u01(rng) < 0.4);
      const double t = 0.12 * round;
      const auto t0 = std::chrono::steady_clock::now();
      for (std::size_t i = 0; i < points.size(); ++i) fast[i] = f.sample(points[i], t);
      const auto t1 = std::chrono::steady_clock::now();
      for (std::size_t i = 0; i < points.size(); ++i) brute[i] = brute_force(f, loc, points[i], t);
      const auto t2 = std::chrono::steady_clock::now();
      t_fast += std::chrono::duration<double>(t1 - t0).count();
      t_brute += std::chrono::duration<double>(t2 - t1).count();
      for (std::size_t i = 0; i < points.size(); ++i) {
        if (!same_bits(fast[i], brute[i])) ++n_mismatch;
        if (brute[i].squaredNorm() > 0.0) ++n_nonzero;
      }
      // sample_copy (no schedule, no switch) against the locator, copy by copy.
      for (int i = 0; i < 200; ++i) {
        const Vec3& x = points[i];
        for (int k = 0; k < n; ++k) {
          const PointLocation l = loc.locate(x - f.offset(k));
          Vec3 u = Vec3::Zero();
          if (l.found()) {
            const Index* c = f.mesh().cell(l.cell);
            for (int a = 0; a <= dim; ++a) u += l.bary[a] * f.velocity()[c[a]];
          }
          if (!same_bits(f.sample_copy(k, x), u)) ++n_mismatch;
        }
      }
    }
    std::printf(
        "one-way copies (%dD, %d copies): %zu points x 3 switch states, %d nonzero, %d mismatches; "
        "sample %.2f us, brute force %.2f us per point\n",
        dim, n, points.size(), n_nonzero, n_mismatch, 1e6 * t_fast / (3.0 * points.size()),
        1e6 * t_brute / (3.0 * points.size()));
    CHECK(n_mismatch == 0);
    CHECK(n_nonzero > 1000);  // the points exercise the copies, not only the space between
  }
}
