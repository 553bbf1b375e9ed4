// A pile of polydisperse spheres deposited in a box under gravity: once settled, no
// interpenetration beyond the tolerance and the floor's normal forces carry the pile's
// weight within 0.1 % (side walls frictionless, so they carry none of it). The queue solver
// and plain Gauss–Seidel, started from the same state, converge to the same impulses.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>

#include "contact_nscd/grain_fill.h"
#include "contact_nscd/grain_system.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

const Vec3 gravity(0, -9.81, 0);

struct Pile {
  std::unique_ptr<GrainSystem> sys;
  int floor_group = 0;
};

Pile make_pile(int dim, double mu, const std::string& solver, long n_max, double tol = 1e-6) {
  NscdSettings s;
  s.tol = tol;
  s.solver = solver;
  Pile p{std::make_unique<GrainSystem>(dim, s)};
  GrainSystem& sys = *p.sys;
  int glass = sys.laws().add_material({"glass", 2500});
  int floor = sys.laws().add_material({"floor", 0});
  int wall = sys.laws().add_material({"wall", 0});
  sys.laws().set(glass, glass, PairLaw{0, mu, 0});
  sys.laws().set(glass, floor, PairLaw{0, mu, 0});
  sys.laws().set(glass, wall, PairLaw{0, 0.0, 0});
  const double L = 0.06;
  Vec3 lo(0, 0, 0), hi(L, 1.0, dim == 3 ? L : 0.0);
  p.floor_group = sys.obstacles().add_group("floor", floor);
  sys.obstacles().add_box_container(lo, hi, {"-y"}, p.floor_group);
  int walls = sys.obstacles().add_group("walls", wall);
  if (dim == 3)
    sys.obstacles().add_box_container(lo, hi, {"-x", "+x", "-z", "+z"}, walls);
  else
    sys.obstacles().add_box_container(lo, hi, {"-x", "+x"}, walls);
  FillSpec f;
  f.dim = dim;
  f.lo = lo;
  f.hi = hi;
  f.r_min = 0.0045;
  f.r_max = 0.0055;
  f.spacing = 1.05 * 0.011 + 0.001;
  f.jitter = 0.0005;
  f.n_max = n_max;
  f.seed = 3;
  FilledGrains fg = lattice_fill(f);
  for (std::size_t i = 0; i < fg.x.size(); ++i)
    sys.grains().add(fg.x[i], fg.radius[i], 2500, glass);
  return p;
}

void apply_gravity(Grains& g) {
  for (Index i = 0; i < g.size(); ++i) g.force[i] = g.mass[i] * gravity;
}

/// Replace the grains of `to` by copies of those of `from` (positions, sizes, masses,
/// inertias, materials, velocities): a pile's state restarted in another system.
void copy_grains(const Grains& from, Grains& to) {
  to.remove_if([](Index) { return true; });
  for (Index i = 0; i < from.size(); ++i)
    to.add_with_mass(from.x[i], from.radius[i], from.mass[i], 1.0 / from.inv_inertia[i],
                     from.material[i], from.v[i], from.w[i]);
}

}  // namespace

TEST_CASE("a settled pile carries its weight on the floor within 0.1 %", "[verification][pile]") {
  // default, with held overlaps (slop) and a tighter requeue threshold, and with the overlaps
  // corrected in the positions (serially and by regions: the region-parallel velocity solve
  // and position correction on 2 threads): the end-of-step interpenetration must stay within
  // tol, and the impulses carry the weight, in every variant
  struct Variant {
    double slop, requeue;
    const char* overlaps;
    bool regions;
  };
  for (auto [slop, requeue, overlaps, regions] :
       {Variant{0.0, 1.0, "velocity", false}, Variant{0.5, 0.6, "velocity", false},
        Variant{0.5, 0.2, "position", false}, Variant{0.5, 0.2, "position", true}}) {
    INFO("slop " << slop << " requeue " << requeue << " overlaps corrected in the " << overlaps
                 << (regions ? ", by regions" : ""));
    const int dim = 3;
    const double tol = 1e-7;
    Pile p = make_pile(dim, 0.5, "queue", 150, tol);
    GrainSystem& sys = *p.sys;
    sys.settings().slop = slop;
    sys.settings().requeue = requeue;
    sys.settings().overlap_correction = overlaps;
    if (regions) {
      sys.settings().n_threads = 2;
      sys.settings().min_rows_parallel = 1;
    }
    const double dt = 1e-3;
    const double weight = sys.grains().total_mass() * 9.81;
    int warnings = 0;
    Vec3 floor_force = Vec3::Zero(), wall_force = Vec3::Zero();
    double pen = 0, ppc = 0;
    const int n_settle = 700, n_avg = 200;
    for (int k = 0; k < n_settle + n_avg; ++k) {
      apply_gravity(sys.grains());
      sys.step(dt);
      if (k < n_settle) continue;
      // settled phase: the floor force averaged over n_avg steps (impulse balance)
      const auto& d = sys.diagnostics();
      warnings += d.n_warnings;
      floor_force += d.group_force[p.floor_group] / n_avg;
      wall_force += d.group_force[1] / n_avg;
      pen = std::max(pen, d.max_interpenetration);
      ppc += d.pops_per_contact / n_avg;
    }
    double ke_trans = 0;
    const Grains& g = sys.grains();
    for (Index i = 0; i < g.size(); ++i) ke_trans += 0.5 * g.mass[i] * g.v[i].squaredNorm();
    // the force on the floor is -P: the pile pushes the floor down with its weight
    CHECK(-floor_force.y() == Approx(weight).epsilon(1e-3));
    CHECK(std::abs(wall_force.y()) < 1e-9 * weight);  // frictionless walls
    CHECK(pen <= tol);
    CHECK(ke_trans < 1e-6 * weight * 0.01);  // mean speed < ~1e-3 m/s
    CHECK(warnings == 0);
    CHECK(sys.diagnostics().n_contacts > sys.grains().size());
    WARN("slop " << slop << " requeue " << requeue << ", " << overlaps << (regions ? " by regions" : "")
                 << ", dim " << dim
                 << ": mean floor force / weight - 1 = " << (-floor_force.y() / weight - 1)
                 << ", max interpenetration " << pen << " m, pops/contact " << ppc << ", contacts "
                 << sys.diagnostics().n_contacts << ", KE " << ke_trans);
  }
}

TEST_CASE("queue solver and plain Gauss–Seidel converge to the same impulses",
          "[verification][pile]") {
  for (double mu : {0.0, 0.5}) {
    INFO("mu " << mu);
    // Deposit part-way (grains landing on a forming pile), then solve one step from the same
    // state with both solvers, without warm start.
    Pile a = make_pile(3, mu, "queue", 100);
    for (int k = 0; k < 200; ++k) {
      apply_gravity(a.sys->grains());
      a.sys->step(1e-3);
    }
    auto clone = [&](const std::string& solver) {
      Pile b = make_pile(3, mu, solver, 0, 1e-13);
      Grains& gb = b.sys->grains();
      copy_grains(a.sys->grains(), gb);
      b.sys->settings().max_pops_per_contact = 1e5;
      b.sys->settings().max_splits = 0;
      b.sys->settings().n_min = 1;
      apply_gravity(gb);
      b.sys->step(1e-3);
      return b;
    };
    Pile q = clone("queue"), gs = clone("gauss_seidel");
    const auto& rq = q.sys->rows();
    const auto& rg = gs.sys->rows();
    REQUIRE(rq.size() == rg.size());
    REQUIRE(q.sys->diagnostics().n_warnings == 0);
    REQUIRE(gs.sys->diagnostics().n_warnings == 0);
    double pmax = 0, dmax = 0, vmax = 0, dv = 0;
    for (std::size_t r = 0; r < rq.size(); ++r) {
      REQUIRE(rq[r].a == rg[r].a);
      REQUIRE(rq[r].b == rg[r].b);
      pmax = std::max(pmax, rq[r].P.norm());
      dmax = std::max(dmax, (rq[r].P - rg[r].P).norm());
    }
    const Grains& g1 = q.sys->grains();
    const Grains& g2 = gs.sys->grains();
    for (Index i = 0; i < g1.size(); ++i) {
      vmax = std::max(vmax, g1.v[i].norm());
      dv = std::max(dv, (g1.v[i] - g2.v[i]).norm());
    }
    WARN("mu " << mu << ": rows " << rq.size() << " max |P| " << pmax << " max |dP| " << dmax
               << " max |v| " << vmax << " max |dv| " << dv << " pops queue "
               << q.sys->diagnostics().pops << " GS " << gs.sys->diagnostics().pops);
    CHECK(dmax <= 1e-6 * pmax);
    CHECK(dv <= 1e-6 * vmax);
    CHECK(q.sys->diagnostics().pops < gs.sys->diagnostics().pops);
  }
}

TEST_CASE("warm starts survive detection rebuilds: a settled pile rebuilt every sub-step",
          "[verification][pile]") {
  // Settle a pile, then keep stepping with an alert distance so small that the Verlet rule
  // rebuilds the contact list at every sub-step (4 v_max h >= alert with v_max >= g h). The
  // impulses are re-matched by grain ids at each rebuild, so the settled pile stays as cheap
  // as without rebuilds (a lost warm start would cost tens of pops per contact and more) and
  // still carries its weight.
  const double tol = 1e-6;
  auto settled_ppc = [&](double alert, long& rebuilds, long& substeps, double& floor_ratio) {
    Pile p = make_pile(3, 0.5, "queue", 100, tol);
    GrainSystem& sys = *p.sys;
    const double weight = sys.grains().total_mass() * 9.81;
    for (int k = 0; k < 1000; ++k) {
      apply_gravity(sys.grains());
      sys.step(1e-3);
    }
    sys.settings().alert = alert;
    double ppc = 0;
    Vec3 floor_force = Vec3::Zero();
    rebuilds = substeps = 0;
    const int n_avg = 50;
    for (int k = 0; k < n_avg; ++k) {
      apply_gravity(sys.grains());
      sys.step(1e-3);
      const auto& d = sys.diagnostics();
      ppc += d.pops_per_contact / n_avg;
      rebuilds += d.n_rebuilds;
      substeps += d.n_substeps;
      floor_force += d.group_force[p.floor_group] / n_avg;
      CHECK(d.n_warnings == 0);
    }
    floor_ratio = -floor_force.y() / weight;
    return ppc;
  };
  long rb_a = 0, ss_a = 0, rb_b = 0, ss_b = 0;
  double fr_a = 0, fr_b = 0;
  const double ppc_default = settled_ppc(0.0, rb_a, ss_a, fr_a);
  const double ppc_rebuilt = settled_ppc(2e-5, rb_b, ss_b, fr_b);
  WARN("settled pile: pops/contact " << ppc_default << " (" << rb_a << " rebuilds in " << ss_a
                                     << " sub-steps), rebuilt every sub-step " << ppc_rebuilt
                                     << " (" << rb_b << " rebuilds in " << ss_b << ")");
  CHECK(rb_b >= ss_b);
  CHECK(ppc_rebuilt <= 1.5 * ppc_default + 0.5);
  CHECK(fr_b == Approx(1.0).epsilon(1e-3));
}

TEST_CASE(
    "over-relaxed queue in every initial order, serial or by regions, converges to the "
    "Gauss–Seidel impulses",
    "[verification][pile]") {
  // relax, queue_order and requeue change the order and size of the updates, not the fixed
  // point.
  Pile a = make_pile(3, 0.5, "queue", 100);
  for (int k = 0; k < 200; ++k) {
    apply_gravity(a.sys->grains());
    a.sys->step(1e-3);
  }
  auto clone = [&](const std::string& solver, double relax, const std::string& order,
                   bool regions = false, double requeue = 1.0, bool friction = false) {
    Pile b = make_pile(3, 0.5, solver, 0, 1e-13);
    Grains& gb = b.sys->grains();
    copy_grains(a.sys->grains(), gb);
    b.sys->settings().max_pops_per_contact = 1e5;
    b.sys->settings().max_splits = 0;
    b.sys->settings().relax = relax;
    b.sys->settings().queue_order = order;
    b.sys->settings().requeue = requeue;
    b.sys->settings().check_friction = friction;
    if (regions) {  // the region-parallel queue (two spatial regions and interface rows)
      b.sys->settings().n_threads = 2;
      b.sys->settings().min_rows_parallel = 1;
    }
    apply_gravity(gb);
    b.sys->step(1e-3);
    return b;
  };
  Pile gs = clone("gauss_seidel", 1.0, "rows");
  for (bool friction : {false, true})
    for (bool regions : {false, true})
      for (double relax : {1.0, 1.5})
        for (const char* order : {"rows", "bottom_up", "top_down"})
          for (double requeue : {1.0, 0.5}) {
            // (the region-parallel queue needs ~20x the serial pops at tol 1e-13 already)
            if (requeue < 1.0 && (regions || std::string(order) != "rows")) continue;
            // the friction check (check_friction): serial and by regions, in row order
            if (friction && (relax != 1.0 || std::string(order) != "rows")) continue;
            INFO("relax " << relax << " order " << order << " regions " << regions << " requeue "
                          << requeue << " friction check " << friction);
            Pile q = clone("queue", relax, order, regions, requeue, friction);
            const auto& rq = q.sys->rows();
            const auto& rg = gs.sys->rows();
            REQUIRE(rq.size() == rg.size());
            CHECK(q.sys->diagnostics().n_warnings == 0);
            double pmax = 0, dmax = 0, vmax = 0, dv = 0;
            for (std::size_t r = 0; r < rq.size(); ++r) {
              REQUIRE(rq[r].a == rg[r].a);
              pmax = std::max(pmax, rq[r].P.norm());
              dmax = std::max(dmax, (rq[r].P - rg[r].P).norm());
            }
            for (Index i = 0; i < q.sys->grains().size(); ++i) {
              vmax = std::max(vmax, q.sys->grains().v[i].norm());
              dv = std::max(dv, (q.sys->grains().v[i] - gs.sys->grains().v[i]).norm());
            }
            WARN("relax " << relax << " order " << order << " regions " << regions << " requeue "
                          << requeue << ": pops " << q.sys->diagnostics().pops << " (GS "
                          << gs.sys->diagnostics().pops << "), max |dP| / max |P| " << dmax / pmax);
            CHECK(dmax <= 1e-6 * pmax);
            CHECK(dv <= 1e-6 * vmax);
            if (!regions) CHECK(q.sys->diagnostics().pops < gs.sys->diagnostics().pops);
          }
}

TEST_CASE("with the friction check the end-of-step velocities satisfy both local laws to tol/h",
          "[verification][pile]") {
  // check_friction: the check pass accepts a solve only when no row's normal law and no row's
  // Coulomb law (the change its local solve would make to the tangential relative velocity)
  // is violated by more than tol/h; without it only the normal law is guaranteed (on this pile
  // at tol 1e-5 the largest Coulomb-law violation without the check was 1.31 tol/h, with it
  // 0.99 tol/h).
  for (bool friction : {false, true}) {
    Pile a = make_pile(3, 0.5, "queue", 100, 1e-5);
    a.sys->settings().check_friction = friction;
    for (int k = 0; k < 150; ++k) {
      apply_gravity(a.sys->grains());
      a.sys->step(1e-3);
    }
    const Grains& g = a.sys->grains();
    const double du_tol = a.sys->settings().tol / a.sys->last_h();
    double worst_n = 0, worst = 0;
    for (const ContactRow& c : a.sys->rows()) {
      const Vec3 u = relative_velocity(c, g.v.data(), g.w.data());
      worst_n = std::max(worst_n, normal_violation(c, g.v.data(), g.w.data()));
      worst = std::max(worst, local_violation(c, u));
    }
    WARN("friction check " << friction << ": max normal violation " << worst_n / du_tol
                           << " tol/h, max local violation " << worst / du_tol << " tol/h");
    CHECK(a.sys->diagnostics().n_warnings == 0);
    CHECK(worst_n <= du_tol * (1 + 1e-9));
    if (friction) CHECK(worst <= du_tol * (1 + 1e-9));
  }
}

TEST_CASE("with rolling resistance the queue by regions converges to the serial queue's impulses",
          "[verification][pile]") {
  // The rolling torque M is solved in the same pop as the contact impulse (RollingRow): the
  // region-parallel queue (drain_region<true>) must reach the serial queue's answer. (Plain
  // Gauss–Seidel sweeps end 8e-4 max |P| away from both on this pile at tol 1e-13: both
  // solvers' stop tests leave the rolling torque's change out, and with friction and rolling
  // resistance the impulses of a pile need not be unique; which is nearer is not settled.)
  auto with_rolling = [](Pile& p) {
    GrainSystem& sys = *p.sys;
    sys.laws().set(0, 0, PairLaw{0, 0.5, 0.05});  // glass-glass: mu 0.5, mu_r 0.05
    sys.laws().set(0, 1, PairLaw{0, 0.5, 0.05});  // glass-floor
  };
  Pile a = make_pile(3, 0.5, "queue", 100);
  with_rolling(a);
  for (int k = 0; k < 200; ++k) {
    apply_gravity(a.sys->grains());
    a.sys->step(1e-3);
  }
  auto clone = [&](const std::string& solver, bool regions) {
    Pile b = make_pile(3, 0.5, solver, 0, 1e-13);
    with_rolling(b);
    Grains& gb = b.sys->grains();
    copy_grains(a.sys->grains(), gb);
    b.sys->settings().max_pops_per_contact = 1e5;
    b.sys->settings().max_splits = 0;
    if (regions) {
      b.sys->settings().n_threads = 2;
      b.sys->settings().min_rows_parallel = 1;
    }
    apply_gravity(gb);
    b.sys->step(1e-3);
    return b;
  };
  Pile gs = clone("queue", false);  // the reference: the serial queue
  for (bool regions : {true}) {
    INFO("regions " << regions);
    Pile q = clone("queue", regions);
    CHECK(q.sys->diagnostics().n_warnings == 0);
    const auto& rq = q.sys->rows();
    const auto& rg = gs.sys->rows();
    REQUIRE(rq.size() == rg.size());
    double pmax = 0, dmax = 0, vmax = 0, dv = 0, wmax = 0, dw = 0;
    for (std::size_t r = 0; r < rq.size(); ++r) {
      REQUIRE(rq[r].a == rg[r].a);
      pmax = std::max(pmax, rq[r].P.norm());
      dmax = std::max(dmax, (rq[r].P - rg[r].P).norm());
    }
    const Grains& gq = q.sys->grains();
    for (Index i = 0; i < gq.size(); ++i) {
      vmax = std::max(vmax, gq.v[i].norm());
      dv = std::max(dv, (gq.v[i] - gs.sys->grains().v[i]).norm());
      wmax = std::max(wmax, gq.w[i].norm());
      dw = std::max(dw, (gq.w[i] - gs.sys->grains().w[i]).norm());
    }
    WARN("rolling, regions " << regions << ": pops " << q.sys->diagnostics().pops << " (serial "
                             << gs.sys->diagnostics().pops << "), max |dP| / max |P| "
                             << dmax / pmax << ", max |dw| / max |w| " << dw / wmax);
    CHECK(dmax <= 1e-6 * pmax);
    CHECK(dv <= 1e-6 * vmax);
    CHECK(dw <= 1e-6 * wmax);
  }
}

TEST_CASE("by regions the answer depends on the number of regions, not on the threads",
          "[verification][pile]") {
  // The region-parallel solve (velocity solve and position correction): 2 regions on one
  // thread and on two give the same grains bitwise (each region's queue is drained by one
  // thread, whichever; the interface rows serially), so a case's answer is the same on any
  // machine and in a sweep's jobs. 3 regions, and the serial solve, visit the rows in other
  // orders and give other answers (which also shows the comparison can tell them apart).
  for (const char* overlaps : {"velocity", "position"}) {
    INFO("overlaps corrected in the " << overlaps);
    auto run = [&](int threads, int regions) {
      Pile p = make_pile(3, 0.5, "queue", 150, 1e-6);
      NscdSettings& s = p.sys->settings();
      s.overlap_correction = overlaps;
      s.n_threads = threads;
      s.min_rows_parallel = 1;
      s.n_regions = regions;
      for (int k = 0; k < 250; ++k) {
        apply_gravity(p.sys->grains());
        p.sys->step(1e-3);
        REQUIRE(p.sys->diagnostics().n_warnings == 0);
      }
      return p;
    };
    auto max_dx = [](const Pile& a, const Pile& b) {
      const Grains& ga = a.sys->grains();
      const Grains& gb = b.sys->grains();
      REQUIRE(ga.size() == gb.size());
      double d = 0;
      for (Index i = 0; i < ga.size(); ++i)
        d = std::max({d, (ga.x[i] - gb.x[i]).cwiseAbs().maxCoeff(),
                      (ga.v[i] - gb.v[i]).cwiseAbs().maxCoeff(),
                      (ga.w[i] - gb.w[i]).cwiseAbs().maxCoeff()});
      return d;
    };
    Pile one = run(1, 2), two = run(2, 2);
    CHECK(max_dx(one, two) == 0.0);
    const auto& r1 = one.sys->rows();
    const auto& r2 = two.sys->rows();
    REQUIRE(r1.size() == r2.size());
    bool same_p = true;
    for (std::size_t r = 0; r < r1.size(); ++r) same_p = same_p && r1[r].P == r2[r].P;
    CHECK(same_p);
    CHECK(one.sys->diagnostics().pops == two.sys->diagnostics().pops);
    const double d3 = max_dx(one, run(2, 3)), d_serial = max_dx(one, run(2, 1));
    WARN(overlaps << ": 3 regions against 2: max |dx|, |dv|, |dw| " << d3 << ", serial: " << d_serial);
    CHECK(d3 > 0.0);
    CHECK(d_serial > 0.0);
  }
}
