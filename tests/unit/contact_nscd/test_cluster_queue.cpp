// The general path's queue solve (cluster_contacts.h) on the rows of a real pile of clusters:
// its check pass skips the rows whose drift bound proves them within the tolerance, and that
// must not change what it finds. Against the same solve evaluating every row in every check
// pass (GeneralProblem::full_check), from the same rows, bodies and warm starts: the same pops
// and check passes, and the same impulses and velocities to the last bit (the check pushes the
// same violators in the same row order, so every pop sees the same numbers); with fewer rows
// evaluated (in the settled pile, fewer than half: most rows' bodies barely move). The same for
// the rows' blocks set lazily by the solve instead of beforehand. And the block itself: W in the
// contact frame against F W_world Fᵀ of general_delassus (1e-12 relative: a different order of
// the same products) and W⁻¹ W = 1 (1e-12: the blocks' condition numbers are below ~1e3).
#include <catch2/catch.hpp>

#include <random>

#include "contact_nscd/cluster_shape.h"
#include "contact_nscd/cluster_stepper.h"
#include "contact_nscd/grain_system.h"
#include "contact_nscd/rigid_rotation.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

constexpr double d = 0.01;  // member diameter (m)

/// A box 0.1 x 0.1 m of cylinders (3, 4 and 5 members) and spheres (every fourth grain) on a
/// loose lattice, random orientations (seeded), μ = 0.5 (mu_r: rolling resistance).
GrainSystem make_pile(double mu_r) {
  NscdSettings s;
  s.tol = 1e-5;
  s.slop = 0.5;
  s.requeue = 0.2;
  GrainSystem sys(3, s);
  const int mat = sys.laws().add_material({"grain", 2500});
  const int wall = sys.laws().add_material({"wall", 0});
  sys.laws().set_default(PairLaw{0.0, 0.5, mu_r});
  sys.obstacles().add_box_container(Vec3::Zero(), Vec3(0.1, 1.0, 0.1), {"-x", "+x", "-y", "-z", "+z"},
                                    sys.obstacles().add_group("box", wall));
  int shapes[3];
  for (int k = 0; k < 3; ++k)
    shapes[k] = sys.add_shape(make_cluster_shape("cyl" + std::to_string(k + 3),
                                                 cylinder_members((2 + 0.5 * k) * d, d, k + 3)));
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  int n = 0;
  for (int j = 0; j < 6; ++j)
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k, ++n) {
        const Vec3 x(0.017 + 0.033 * i, 0.02 + 0.033 * j, 0.017 + 0.033 * k);
        if (n % 4 == 3) {
          sys.grains().add(x, 0.5 * d, 2500, mat);
          continue;
        }
        Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
        sys.add_cluster(x, q.normalized(), shapes[n % 3], 2500, mat);
      }
  return sys;
}

void run(GrainSystem& sys, double t) {
  for (long k = 0; k < std::lround(t / 1e-3); ++k) {
    Grains& g = sys.grains();
    for (Index i = 0; i < g.size(); ++i) g.force[i] = g.mass[i] * Vec3(0, -9.81, 0);
    sys.step(1e-3);
  }
}

/// A solve problem from the pile's state: one step of a ClusterStepper of its own on a copy of
/// the grains gives the rows (geometry, u*, warm starts); the bodies are the copy's after that
/// step, their velocities perturbed by `noise` (m/s, seeded) so that the solve has work; every
/// row's block set from those bodies (with `lazy`, only those of the rows with an impulse).
struct Problem {
  std::vector<GeneralRow> rows;
  std::vector<GeneralBody> bodies;
  double h = 0;
};

Problem make_problem(GrainSystem& sys, double noise, bool lazy) {
  Grains g = sys.grains();
  for (Index i = 0; i < g.size(); ++i) g.force[i] = g.mass[i] * Vec3(0, -9.81, 0);
  ClusterStepper stepper;
  double t = sys.time(), h_prev = sys.last_h();
  StepDiagnostics diag;
  ClusterWorld w{g, sys.obstacles(), sys.laws(), sys.settings(), sys.shapes(), t, h_prev, diag};
  stepper.step(1e-3, w);
  Problem p;
  p.h = h_prev;
  p.rows = stepper.rows();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  p.bodies.resize(g.size());
  for (Index i = 0; i < g.size(); ++i) {
    GeneralBody& b = p.bodies[i];
    b.v = g.v[i] + p.h * Vec3(0, -9.81, 0) + noise * Vec3(normal(rng), normal(rng), normal(rng));
    b.w = g.w[i];
    b.im = g.inv_mass[i];
    b.inv_inertia = g.shape[i] < 0 ? Mat3(g.inv_inertia[i] * Mat3::Identity())
                                   : world_inverse_inertia(g.q[i], g.inv_inertia_body[i]);
  }
  for (GeneralRow& c : p.rows) {
    c.has_block = false;
    if (!lazy || !c.P.isZero(0.0) || c.rolling)
      set_block(c, p.bodies[c.a], c.b >= 0 ? &p.bodies[c.b] : nullptr);
  }
  return p;
}

struct Solved {
  SolveResult res;
  Problem p;
};

Solved solve(Problem p, const NscdSettings& s, bool full_check, bool check_friction = true,
             double requeue = 0.2) {
  GeneralProblem gp;
  gp.rows = p.rows;
  gp.bodies = p.bodies;
  gp.h = p.h;
  gp.tol = (1.0 - s.slop) * s.tol;
  gp.requeue = requeue;
  gp.check_friction = check_friction;
  gp.full_check = full_check;
  const SolveResult res = solve_general_queue(gp);
  return {res, std::move(p)};
}

/// The same pops, check passes, impulses and velocities, bit for bit.
void require_same(const Solved& a, const Solved& b) {
  REQUIRE(a.res.pops == b.res.pops);
  REQUIRE(a.res.sweeps == b.res.sweeps);
  REQUIRE(a.res.status == b.res.status);
  long differ = 0;
  for (std::size_t r = 0; r < a.p.rows.size(); ++r)
    differ += a.p.rows[r].P != b.p.rows[r].P || a.p.rows[r].M != b.p.rows[r].M;
  for (std::size_t i = 0; i < a.p.bodies.size(); ++i)
    differ += a.p.bodies[i].v != b.p.bodies[i].v || a.p.bodies[i].w != b.p.bodies[i].w;
  CHECK(differ == 0);
}

}  // namespace

TEST_CASE("general queue: the drift-bounded check finds what a full check finds",
          "[cluster][queue]") {
  for (const double mu_r : {0.0, 0.05}) {
    GrainSystem sys = make_pile(mu_r);
    run(sys, 0.25);  // falling and landing
    for (int phase = 0; phase < 2; ++phase) {
      if (phase == 1) run(sys, 0.75);  // settled
      for (const double noise : {0.0, 1e-3, 3e-2, 0.1}) {
        const Problem p = make_problem(sys, noise, false);
        for (const bool friction : {true, false}) {
          for (const double requeue : {0.2, 1.0}) {
            INFO("mu_r " << mu_r << ", phase " << phase << ", noise " << noise
                         << " m/s, check_friction " << friction << ", requeue " << requeue
                         << ", rows " << p.rows.size());
            REQUIRE(p.rows.size() > 100);
            const Solved full = solve(p, sys.settings(), true, friction, requeue);
            const Solved bounded = solve(p, sys.settings(), false, friction, requeue);
            require_same(full, bounded);
            CHECK(bounded.res.checked <= full.res.checked);
            if (phase == 1 && noise == 0.0) CHECK(2 * bounded.res.checked < full.res.checked);
          }
        }
      }
    }
  }
}

TEST_CASE("general queue: blocks set lazily by the solve give the same solve", "[cluster][queue]") {
  GrainSystem sys = make_pile(0.0);
  run(sys, 0.3);
  for (const double noise : {0.0, 3e-2}) {
    const Problem eager = make_problem(sys, noise, false);
    const Problem lazy = make_problem(sys, noise, true);
    long deferred = 0;
    for (const GeneralRow& c : lazy.rows) deferred += !c.has_block;
    INFO("noise " << noise << " m/s, rows " << lazy.rows.size() << ", deferred " << deferred);
    CHECK(deferred > 0);
    require_same(solve(eager, sys.settings(), false), solve(lazy, sys.settings(), false));
  }
}

TEST_CASE("general queue: the block in the contact frame and its inverse", "[cluster][queue]") {
  GrainSystem sys = make_pile(0.0);
  run(sys, 0.3);
  const Problem p = make_problem(sys, 0.0, false);
  double worst_w = 0, worst_inv = 0;
  for (const GeneralRow& c : p.rows) {
    const GeneralBody* b = c.b >= 0 ? &p.bodies[c.b] : nullptr;
    const Mat3 ref = c.frame * general_delassus(p.bodies[c.a], b, c.ra, c.rb) * c.frame.transpose();
    worst_w = std::max(worst_w, (c.W - ref).norm() / ref.norm());
    worst_inv = std::max(worst_inv, (c.W_inv * c.W - Mat3::Identity()).norm());
    CHECK(c.frame.row(0).transpose().isApprox(c.n, 1e-15));
  }
  CHECK(worst_w < 1e-12);
  CHECK(worst_inv < 1e-12);
}
