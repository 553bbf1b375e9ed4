// Stability of the coupled step for a dense pile under water (3D, two-way, dallavalle).
//
// 300 glass beads of 4 mm (2500 kg/m³) released from a jittered lattice (spacing 6 mm) in a
// closed 4 × 8 × 4 cm box of water (fluid cells 8 mm = 2 diameters), falling and packing into
// a pile of φ ≈ 0.4 on the floor, for 1 s with Δt = 1 ms, then again with Δt = 0.5 ms, NSCD
// tolerance 1e-7 m (see kTol: with 1e-6 m the resting pile creeps at ~tol/h and the height is
// not converged in dt).
// Checks for each run: no RunError (NaN, fluid failure) and no contact-budget warning in any
// sub-step; no blow-up: the largest grain speed over the run stays below twice the single-bead
// terminal speed (hand value, Newton on (ρ_p − ρ) V g = γ(w) w); settled at 1 s (largest speed
// below 2 % of the terminal speed); and the settled pile height — 2 × the mean centre height,
// the height of the uniform bed with the same centroid (insensitive to which bead happens to
// sit on top), averaged over three deposits (jitter seeds 3, 4, 5) — changes by less than 1 %
// when Δt is halved.
#include "coupling_test_util.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iterator>

#include "contact_nscd/grain_fill.h"
#include "coupling/coupled_solver.h"

using coupling_test::PetscListener;
CATCH_REGISTER_LISTENER(PetscListener)

using namespace sortflow;

namespace {

const double kRhoP = 2500.0, kD = 4e-3;
// NSCD tolerance: an interpenetration length, so a velocity error of tol/h per sub-step; at
// the default 1e-6 m a resting pile creeps at ~tol/h (1-4 mm/s here), faster at smaller h,
// which compacted the pile by 1.6 % more at dt = 0.5 ms than at 1 ms over 1 s. At 1e-7 m the
// residual speeds at 1 s are 2-5e-4 m/s and halving dt changes the mean height by 0.2 %.
const double kTol = 1e-7;

struct PileRun {
  double height = 0, top = 0, v_max_run = 0, v_max_end = 0, min_phi = 1, wall = 0;
  long warnings = 0, substeps = 0, clamped = 0;
};

PileRun run_pile(double dt, unsigned seed) {
  const Vec3 L(0.04, 0.08, 0.04);
  Mesh mesh = make_box_mesh(3, {5, 10, 5}, L);
  fluid::FluidSolver fluid(mesh, coupling_test::water_box(3));
  nscd::NscdSettings ns;
  ns.n_threads = 1;
  ns.tol = kTol;
  nscd::GrainSystem grains(3, ns);
  const int glass = grains.laws().add_material({"glass", kRhoP});
  const int wall = grains.laws().add_material({"wall", 1.0});
  grains.laws().set(glass, glass, nscd::PairLaw{0.0, 0.3, 0.0});
  grains.laws().set(glass, wall, nscd::PairLaw{0.0, 0.3, 0.0});
  const int box = grains.obstacles().add_group("box", wall);
  grains.obstacles().add_box_container(Vec3::Zero(), L, {"-x", "+x", "-y", "+y", "-z", "+z"}, box);
  nscd::FillSpec fs;
  fs.lo = Vec3::Zero();
  fs.hi = L;
  fs.r_min = fs.r_max = kD / 2;
  fs.spacing = 0.006;
  fs.jitter = 0.0005;
  fs.n_max = 300;
  fs.seed = seed;
  const auto filled = nscd::lattice_fill(fs);
  REQUIRE(filled.x.size() == 300);
  for (std::size_t i = 0; i < filled.x.size(); ++i) grains.grains().add(filled.x[i], filled.radius[i], kRhoP, glass);
  coupling::CouplingSettings cs;
  coupling::CoupledSolver coupled(mesh, fluid, grains, cs);
  coupled.initialize();
  PileRun r;
  const auto t0 = std::chrono::steady_clock::now();
  const long n = std::lround(1.0 / dt);
  for (long k = 0; k < n; ++k) {
    const auto rep = coupled.step(dt);
    r.warnings += rep.grains.n_warnings;
    r.substeps += rep.grains.n_substeps;
    r.clamped = std::max<long>(r.clamped, rep.n_clamped);
    r.min_phi = std::min(r.min_phi, rep.min_porosity);
    REQUIRE(rep.n_outside == 0);
    for (const auto& v : grains.grains().v) r.v_max_run = std::max(r.v_max_run, v.norm());
  }
  r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto& g = grains.grains();
  for (Index p = 0; p < g.size(); ++p) {
    r.height += 2.0 * g.x[p].y() / g.size();
    r.top = std::max(r.top, g.x[p].y() + g.radius[p]);
    r.v_max_end = std::max(r.v_max_end, g.v[p].norm());
  }
  return r;
}

double terminal_speed() {
  auto law = coupling::drag_laws().get("dallavalle")({1.0, 1.8});
  const double W = (kRhoP - 1000.0) * M_PI * kD * kD * kD / 6 * 9.81;
  coupling::DragInput in{1000.0, 1e-3, 1.0, kD, 0.1, 1, 1};
  double w = 0.1;
  for (int it = 0; it < 100; ++it) {
    in.slip = w;
    const double f = law->gamma(in) * w - W;
    in.slip = w * (1 + 1e-7);
    const double df = (law->gamma(in) * w * (1 + 1e-7) - W - f) / (w * 1e-7);
    w = std::max(w - f / df, 0.1 * w);
  }
  return w;
}

}  // namespace

TEST_CASE("a dense pile under water is stable at dt = 1 ms and converged in dt", "[coupling][pile]") {
  // The packing of a random pile is chaotic: one deposit's height moves by about 1 % with any
  // perturbation (one seed gave 1.4 % between the two dt). So the dt effect is measured on the
  // mean over three deposits (lattice jitter seeds) and compared with their spread.
  const double vt = terminal_speed();
  const unsigned seeds[] = {3, 4, 5};
  double mean[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    const double dt = k == 0 ? 1e-3 : 5e-4;
    for (unsigned seed : seeds) {
      const PileRun r = run_pile(dt, seed);
      std::printf("dt %s seed %u: pile height (2 mean y) %.5f m, top %.5f m, max speed over the run %.4f m/s "
                  "(terminal %.4f), at 1 s %.2e m/s, %ld sub-steps, %ld warnings, min phi %.3f (%ld clamped), "
                  "%.1f s wall\n",
                  k == 0 ? "1.0 ms" : "0.5 ms", seed, r.height, r.top, r.v_max_run, vt, r.v_max_end, r.substeps,
                  r.warnings, r.min_phi, r.clamped, r.wall);
      CHECK(r.warnings == 0);
      CHECK(r.v_max_run < 2 * vt);
      CHECK(r.v_max_end < 0.02 * vt);
      mean[k] += r.height / std::size(seeds);
    }
  }
  std::printf("mean pile height: dt 1 ms %.5f m, dt 0.5 ms %.5f m; halving dt changes it by %.3f %%\n", mean[0],
              mean[1], 100 * std::abs(mean[1] / mean[0] - 1));
  CHECK(std::abs(mean[1] / mean[0] - 1) < 0.01);
}
