// Unit tests of contact_nscd building blocks: contact-law registry and symmetric table,
// grain insertion/removal/permutation, obstacle feature culling (flat, convex, concave edges),
// cell-grid detection against an O(n^2) brute force, and the orientation update of a free
// spinning grain against the closed-form rotation.
#include <catch2/catch.hpp>

#include <algorithm>
#include <random>
#include <set>

#include "contact_nscd/contact_detection.h"
#include "contact_nscd/contact_law.h"
#include "contact_nscd/grain_fill.h"
#include "contact_nscd/grain_system.h"
#include "contact_nscd/grains.h"
#include "contact_nscd/kinematic_driver.h"
#include "contact_nscd/obstacles.h"

using namespace sortflow;
using namespace sortflow::nscd;

TEST_CASE("contact laws by name, symmetric table per material pair", "[unit][nscd]") {
  ContactLawTable t;
  t.add_material({"glass", 2500});
  t.add_material({"ceramic", 3670});
  t.add_material({"wall", 0});
  t.set_default(PairLaw{0.0, 0.5, 0.0});
  t.set("glass", "wall", "restitution_coulomb", {{"e", 0.3}, {"mu", 0.2}});
  t.set("ceramic", "glass", "rolling_coulomb", {{"mu", 0.7}, {"mu_r", 0.01}});
  CHECK(t.law(0, 2).e == 0.3);
  CHECK(t.law(2, 0).mu == 0.2);
  CHECK(t.law(0, 1).mu_r == 0.01);
  CHECK(t.law(1, 0).mu == 0.7);
  CHECK(t.law(1, 1).mu == 0.5);  // default
  CHECK_THROWS_WITH(t.set("glass", "glass", "stiction", {}),
                    Catch::Contains("unknown contact law"));
  CHECK_THROWS_WITH(t.set("glass", "glass", "inelastic_coulomb", {{"mu", 3.0}}),
                    Catch::Contains("mu must be in"));
  CHECK_THROWS_WITH(t.set("glass", "glass", "inelastic_coulomb", {{"e", 0.5}}),
                    Catch::Contains("no parameter 'e'"));
  CHECK_THROWS_WITH(t.index("steel"), Catch::Contains("unknown material 'steel'"));
  CHECK(contact_laws().names().size() == 4);
}

TEST_CASE("grains: mass, inertia, insertion, removal, permutation keep ids", "[unit][nscd]") {
  Grains g(3);
  Index a = g.add(Vec3(0, 0, 0), 0.005, 2500, 0);
  Index b = g.add(Vec3(1, 0, 0), 0.004, 2500, 0);
  Index c = g.add(Vec3(2, 0, 0), 0.003, 2500, 0);
  CHECK(g.mass[0] == Approx(2500 * 4.0 / 3.0 * M_PI * 1.25e-7).epsilon(1e-14));
  CHECK(1.0 / g.inv_inertia[0] == Approx(0.4 * g.mass[0] * 25e-6).epsilon(1e-14));
  auto rev = g.revision();
  g.remove(g.index_of(a));
  CHECK(g.revision() != rev);
  CHECK(g.index_of(a) == -1);
  CHECK(g.x[g.index_of(c)].x() == 2.0);
  g.permute({1, 0});
  CHECK(g.x[g.index_of(b)].x() == 1.0);
  CHECK(g.x[g.index_of(c)].x() == 2.0);
  Index d = g.add(Vec3(3, 0, 0), 0.005, 2500, 0);
  CHECK(d == 3);  // ids are never reused
  Grains g2(2);
  g2.add(Vec3::Zero(), 0.01, 1000, 0);
  CHECK(g2.mass[0] == Approx(1000 * M_PI * 1e-4).epsilon(1e-14));
  CHECK(1.0 / g2.inv_inertia[0] == Approx(0.5 * g2.mass[0] * 1e-4).epsilon(1e-14));
}

TEST_CASE("obstacle features: flat edges culled, convex edges owned once", "[unit][nscd]") {
  Obstacles o(3);
  int gr = o.add_group("floor", 0);
  // A flat square of two triangles (shared diagonal) and a roof ridge (convex edge).
  o.add_triangle(Vec3(0, 0, 0), Vec3(0, 0, 1), Vec3(1, 0, 1), gr);
  o.add_triangle(Vec3(0, 0, 0), Vec3(1, 0, 1), Vec3(1, 0, 0), gr);
  o.finalize();
  REQUIRE(o.triangles()[0].n_in.y() == Approx(1.0));
  // above the shared diagonal, slightly off the face of triangle 1: triangle 0's closest
  // point is on the flat diagonal (culled), triangle 1 gives the face contact
  Vec3 x(0.5 + 1e-3, 0.01, 0.5);
  ClosestPoint c0 = o.closest_on_triangle(0, x), c1 = o.closest_on_triangle(1, x);
  CHECK_FALSE(c0.valid);
  CHECK(c1.valid);
  CHECK(c1.q.y() == Approx(0.0).margin(1e-15));
  // behind the face: one-sided
  CHECK_FALSE(o.closest_on_triangle(1, Vec3(0.7, -0.01, 0.2)).valid);
  // boundary edge of the square (z = 0, outer): sharp, reported once
  Vec3 y(0.5, 0.01, -0.01);
  int reported = o.closest_on_triangle(0, y).valid + o.closest_on_triangle(1, y).valid;
  CHECK(reported == 1);

  Obstacles ridge(3);
  int r = ridge.add_group("roof", 0);
  ridge.add_triangle(Vec3(0, 0, 0), Vec3(0, 0, 1), Vec3(1, 1, 1), r);
  ridge.add_triangle(Vec3(0, 0, 0), Vec3(1, 1, 1), Vec3(1, 1, 0), r);  // coplanar: flat
  ridge.add_triangle(Vec3(1, 1, 0), Vec3(1, 1, 1), Vec3(2, 0, 1), r);
  ridge.add_triangle(Vec3(1, 1, 0), Vec3(2, 0, 1), Vec3(2, 0, 0), r);
  ridge.finalize();
  // just above the ridge line x = 1, y = 1: exactly one triangle reports the convex edge
  Vec3 top(1.0, 1.01, 0.5);
  int n_valid = 0;
  for (Index k = 0; k < 4; ++k) n_valid += ridge.closest_on_triangle(k, top).valid;
  CHECK(n_valid == 1);
}

TEST_CASE("cell-grid detection finds exactly the brute-force candidates", "[unit][nscd]") {
  for (int dim : {2, 3}) {
    FillSpec f;
    f.dim = dim;
    f.lo = Vec3(0, 0, 0);
    f.hi = dim == 3 ? Vec3(0.08, 0.08, 0.08) : Vec3(0.2, 0.2, 0);
    f.r_min = 0.002;
    f.r_max = 0.005;
    f.n_max = 400;
    f.seed = 11;
    FilledGrains fg = random_fill(f);
    Grains g(dim);
    for (std::size_t i = 0; i < fg.x.size(); ++i) g.add(fg.x[i], fg.radius[i], 2500, 0);
    Obstacles o(dim);
    o.add_box_container(
        f.lo, f.hi,
        dim == 3 ? std::vector<std::string>{"-y", "-x"} : std::vector<std::string>{"-y"},
        o.add_group("box", 1));
    const double alert = 0.001;
    std::set<std::pair<Index, Index>> brute;
    for (Index i = 0; i < g.size(); ++i)
      for (Index j = i + 1; j < g.size(); ++j)
        if ((g.x[i] - g.x[j]).norm() - g.radius[i] - g.radius[j] < alert)
          brute.insert({std::min(g.id[i], g.id[j]), std::max(g.id[i], g.id[j])});
    ContactDetection det;
    std::vector<Candidate> out;
    det.build(g, o, alert, true, out);
    std::set<std::pair<Index, Index>> found;
    long n_plane = 0;
    for (const auto& c : out) {
      if (c.kind != ContactKind::grain) {
        ++n_plane;
        continue;
      }
      CHECK(g.id[c.a] < g.id[c.b]);
      found.insert({g.id[c.a], g.id[c.b]});
    }
    CHECK(found == brute);
    long n_plane_brute = 0;
    for (Index i = 0; i < g.size(); ++i)
      for (const auto& p : o.planes())
        n_plane_brute += (g.x[i] - p.p).dot(p.n) - g.radius[i] < alert;
    CHECK(n_plane == n_plane_brute);
    CHECK(brute.size() > 10);
    // grains are sorted by cell: consecutive grains are close on average
    double mean_step = 0;
    for (Index i = 1; i < g.size(); ++i) mean_step += (g.x[i] - g.x[i - 1]).norm() / g.size();
    CHECK(mean_step < 0.5 * (f.hi - f.lo).norm());
  }
}

TEST_CASE("the sorted sweep of a small system gives the grid's candidates in the grid's order",
          "[unit][nscd]") {
  // Up to ContactDetection's sweep limit the grain pairs and the fixed finite primitives'
  // candidates are found without the grid's cells; the list must be the grid's, element by
  // element (the solve's row order and so its answers depend on it). Exact comparison: the
  // same pairs tested with the same arithmetic. A dense fill, and a sparse stream over a long
  // machine (the belt sorter's case: few, large cells) with plates, a wall and a cylinder,
  // fixed and moving; with and without the permutation by cell.
  for (int dim : {2, 3})
    for (bool sparse : {false, true})
      for (bool permute : {true, false}) {
        FillSpec f;
        f.dim = dim;
        f.lo = Vec3(0, 0, 0);
        f.hi = sparse ? (dim == 3 ? Vec3(0.6, 0.16, 0.3) : Vec3(0.6, 0.3, 0))
                      : (dim == 3 ? Vec3(0.08, 0.08, 0.08) : Vec3(0.2, 0.2, 0));
        f.r_min = 0.002;
        f.r_max = 0.004;
        f.n_max = sparse ? 60 : 400;
        f.seed = 7;
        FilledGrains fg = random_fill(f);
        Grains g(dim);
        for (std::size_t i = 0; i < fg.x.size(); ++i) g.add(fg.x[i], fg.radius[i], 2500, 0);
        if (sparse)  // pairs 0.1 mm apart on the plate below, as on a belt
          for (int k = 0; k < 6; ++k)
            for (double dx : {0.0, 0.0071})
              g.add(Vec3(0.1 + 0.05 * k + dx, 0.05, dim == 3 ? 0.0085 : 0.0), 0.0035, 2500, 0);
        Obstacles o(dim);
        o.add_box_container(f.lo, f.hi, {"-y"}, o.add_group("box", 1));
        if (dim == 3) {
          const int fixed = o.add_group("fixed", 1);
          o.add_plate(Vec3(0, 0, 0.004), Vec3(0.6, 0, 0), Vec3(0, 0.16, 0), 0.001, fixed);
          o.add_wall(Vec3(0, 0.08, 0), Vec3(0.6, 0, 0), Vec3(0, 0, 0.03), fixed);
          o.add_cylinder(Vec3(0.3, 0.08, 0.1), Vec3(0, 1, 0), 0.16, 0.02, true, fixed);
          const int lifted =
              o.add_group("lifted", 1, std::make_unique<TranslationDriver>(Vec3(0, 0, 0.5), 0, 1));
          o.add_plate(Vec3(0.2, 0, 0.05), Vec3(0.1, 0, 0), Vec3(0, 0.16, 0), 0.001, lifted);
          o.update(0.01);
        }
        const double alert = 0.001;
        Grains g_grid = g, g_sweep = g;
        ContactDetection grid, sweep;
        grid.set_sweep_limit(-1);  // always the grid's cells
        std::vector<Candidate> c_grid, c_sweep;
        grid.build(g_grid, o, alert, permute, c_grid);
        sweep.build(g_sweep, o, alert, permute, c_sweep);
        INFO("dim " << dim << (sparse ? " sparse" : " dense") << " permute " << permute);
        REQUIRE(g.size() <= 2048);
        REQUIRE(c_grid.size() == c_sweep.size());
        long n_finite = 0, n_grain = 0;
        for (std::size_t k = 0; k < c_grid.size(); ++k) {
          const Candidate &a = c_grid[k], &b = c_sweep[k];
          CHECK((a.a == b.a && a.b == b.b && a.prim == b.prim && a.kind == b.kind));
          n_finite += a.kind == ContactKind::finite;
          n_grain += a.kind == ContactKind::grain;
        }
        CHECK(g_grid.id == g_sweep.id);
        CHECK(n_grain > 5);
        if (dim == 3 && sparse) CHECK(n_finite > 5);
      }
}

TEST_CASE("a free spinning sphere turns by w t about w (small and large angles per step)",
          "[unit][nscd]") {
  // Grain at rest in space, no contacts, no force: the orientation after n steps of dt is the
  // rotation by |w| n dt about w. Angles per step from 1e-9 (the series branch of integrate)
  // to 0.6 rad (sin/cos), on both sides of the branch point x = |w| h / 2 = 1e-2.
  for (double angle : {1e-9, 1e-4, 1.9e-2, 2.1e-2, 0.6}) {
    GrainSystem sys(3);
    sys.laws().add_material({"glass", 2500});
    sys.laws().set_default(PairLaw{0.0, 0.5, 0.0});
    sys.grains().add(Vec3(0, 0, 0), 0.005, 2500, 0);
    const double dt = 1e-3;
    const Vec3 axis = Vec3(1, -2, 3).normalized();
    sys.grains().w[0] = (angle / dt) * axis;
    const int n = 50;
    for (int k = 0; k < n; ++k) sys.step(dt);
    const Eigen::Quaterniond exact(Eigen::AngleAxisd(n * angle, axis));
    const Eigen::Quaterniond& q = sys.grains().q[0];
    INFO("angle per step " << angle);
    CHECK(std::abs(std::abs(q.dot(exact)) - 1.0) < 1e-13);  // same rotation up to sign
    CHECK((q.toRotationMatrix() - exact.toRotationMatrix()).norm() < 1e-12);
  }
}
