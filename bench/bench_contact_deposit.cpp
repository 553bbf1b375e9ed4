// bench_contact_deposit: the dry deposition of the demo jig pile (cases/jig/demo.toml through
// cases/jig/jig_pile.cpp deposit_pile, reproduced here so contact_nscd can be timed alone):
// plastic (1410 kg/m^3, 0.25 kg) below glass (2500 kg/m^3, 0.45 kg) spheres of d uniform in
// [9, 11] mm (≈ 673 grains), a 0.1 x 0.1 m box, μ = 0.5, inelastic, dt = 2e-3 s, tol = 1e-6 m,
// from a lattice of spacing 1.06 d_max (jitter 0.02 d_max, seed 1) until v_max < 5 mm/s or
// `--time` s. Prints the step count, wall time, sub-steps, pops per row, splits and warnings,
// then
//   RESULT contact_deposit grains=… steps=… sim_s=… wall_s=… wall_s_per_step=… pops_per_contact=…
// Options: --time s (default 4) --threads n (default 1) --width m --mass-light kg
// --mass-heavy kg --solver queue|gauss_seidel --tol m (1e-6) --budget pops (100) --verbose.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "bench/contact_bench.h"
#include "contact_nscd/grain_fill.h"
#include "contact_nscd/grain_system.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

/// The bench's options: the solver's settings (NscdSettings; the bench's defaults: a budget of
/// 100 pops per contact, 1 thread) and the deposit's.
struct DepositOptions {
  NscdSettings s;
  double max_time = 4.0, width = 0.1, mass_light = 0.25, mass_heavy = 0.45;
  bool verbose = false;
  DepositOptions() {
    s.max_pops_per_contact = 100;
    s.n_threads = 1;
  }
};

bool parse_options(int argc, char** argv, DepositOptions& o) {
  bench::Options opt("bench_contact_deposit");
  opt.add("--time", "s", o.max_time)
      .add("--threads", "n", o.s.n_threads)
      .add("--width", "m", o.width)
      .add("--mass-light", "kg", o.mass_light)
      .add("--mass-heavy", "kg", o.mass_heavy)
      .add("--solver", "queue|gauss_seidel", o.s.solver)
      .add("--tol", "m", o.s.tol)
      .add("--budget", "pops", o.s.max_pops_per_contact)
      .flag("--verbose", o.verbose);
  return opt.parse(argc, argv);
}

constexpr double kRho[2] = {1410.0, 2500.0};  ///< light, heavy (kg/m^3)
constexpr double kDMin = 0.009, kDMax = 0.011;
constexpr std::uint64_t kSeed = 1;

/// The grains' radii and species (0 light, 1 heavy), drawn as cases/jig/jig_pile.cpp
/// draw_radii does: d uniform in [d_min, d_max] until each species has its target mass.
struct Radii {
  std::vector<double> radius;
  std::vector<int> species;
};
Radii draw_radii(const DepositOptions& o) {
  const double target[2] = {o.mass_light, o.mass_heavy};
  Radii out;
  std::mt19937_64 rng(kSeed * 7919 + 17);
  std::uniform_real_distribution<double> d(kDMin, kDMax);
  for (int s = 0; s < 2; ++s) {
    double m = 0;
    while (true) {
      const double r = 0.5 * d(rng);
      const double mi = kRho[s] * 4.0 / 3.0 * M_PI * r * r * r;
      if (m + mi > target[s] && (m + mi - target[s]) > (target[s] - m)) break;
      out.radius.push_back(r);
      out.species.push_back(s);
      m += mi;
    }
  }
  return out;
}

/// The materials, the tank (μ = 0.5 everywhere, inelastic) and the grains on a lattice of
/// spacing 1.06 d_max (jitter 0.02 d_max).
void fill_tank(GrainSystem& sys, const DepositOptions& o, const Radii& radii) {
  FillSpec fill;
  fill.lo = Vec3(0, 0, 0);
  fill.hi = Vec3(o.width, 1e3, o.width);
  fill.r_min = fill.r_max = 0.5 * kDMax;
  fill.spacing = 1.06 * kDMax;
  fill.jitter = 0.02 * kDMax;
  fill.n_max = static_cast<long>(radii.radius.size());
  fill.seed = kSeed;
  FilledGrains sites = lattice_fill(fill);
  sys.laws().add_material({"light", kRho[0]});
  sys.laws().add_material({"heavy", kRho[1]});
  const int wall = sys.laws().add_material({"wall", 1.0});
  sys.laws().set_default(PairLaw{0.0, 0.5, 0.0});
  bench::add_open_box(sys, Vec3(0, 0, 0), Vec3(o.width, 1e3, o.width), "tank", wall);
  for (std::size_t k = 0; k < radii.radius.size(); ++k)
    sys.grains().add(sites.x[k], radii.radius[k], kRho[radii.species[k]], radii.species[k]);
}

/// The deposition: steps of dt under gravity until v_max < 5 mm/s (after 0.2 s) or max_time.
struct Deposit {
  bench::StepTotals tot;
  double t = 0, wall_s = 0, vmax = 1e9;
};
Deposit deposit(GrainSystem& sys, const DepositOptions& o, double dt) {
  const Vec3 gravity(0, -9.81, 0);
  Deposit dep;
  auto t0 = std::chrono::steady_clock::now();
  while (dep.t < o.max_time) {
    Grains& gr = sys.grains();
    for (Index i = 0; i < gr.size(); ++i) {
      gr.force[i] = gr.mass[i] * gravity;
      gr.torque[i] = Vec3::Zero();
    }
    sys.step(dt);
    dep.t += dt;
    const auto& dg = sys.diagnostics();
    dep.tot.add(dg);
    dep.vmax = 0;
    for (Index i = 0; i < gr.size(); ++i) dep.vmax = std::max(dep.vmax, gr.v[i].norm());
    if (o.verbose && dep.tot.steps % 25 == 0)
      std::printf(
          "  t %6.3f  v_max %.3e  rows %6d  contacts %6d  sub %3d  pops/row %7.2f  "
          "splits %d  warn %d  pen %.2e\n",
          dep.t, dep.vmax, dg.n_candidates, dg.n_contacts, dg.n_substeps, dg.pops_per_contact,
          dg.n_splits, dg.n_warnings, dg.max_interpenetration);
    if (dep.t > 0.2 && dep.vmax < 0.005) break;
  }
  dep.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return dep;
}

void print_results(const Deposit& dep, std::size_t n_grains) {
  const bench::StepTotals& s = dep.tot;
  const double wall_s = dep.wall_s;
  std::printf(
      "steps %ld  sim %.3f s  wall %.3f s  sub-steps %ld  pops/row %.2f  splits %ld  "
      "warnings %ld  rebuilds %ld  max_pen %.2e  v_max %.2e\n",
      s.steps, dep.t, wall_s, s.substeps, s.pops_per_row(), s.splits, s.warnings, s.rebuilds,
      s.max_pen, dep.vmax);
  std::printf("phases: detection %.1f %%  rows %.1f %%  solve %.1f %%  integrate %.1f %%\n",
              100 * s.t_detect / wall_s, 100 * s.t_rows / wall_s, 100 * s.t_solve / wall_s,
              100 * s.t_integrate / wall_s);
  std::printf(
      "RESULT contact_deposit grains=%zu steps=%ld sim_s=%.3f wall_s=%.3f "
      "wall_s_per_step=%.4f pops_per_contact=%.2f ns_per_pop=%.1f\n",
      n_grains, s.steps, dep.t, wall_s, wall_s / s.steps, s.pops_per_row(),
      1e9 * s.t_solve / std::max(1L, s.pops));
}

}  // namespace

int main(int argc, char** argv) {
  DepositOptions o;
  if (!parse_options(argc, argv, o)) return 2;
  const Radii radii = draw_radii(o);
  if (o.s.n_threads > 0) omp_set_num_threads(o.s.n_threads);
  GrainSystem sys(3, o.s);
  fill_tank(sys, o, radii);
  const double dt = 2e-3;
  std::printf("bench_contact_deposit: %zu grains, box %.2f x %.2f m, dt %.0e s, %d threads\n",
              radii.radius.size(), o.width, o.width, dt, omp_get_max_threads());
  print_results(deposit(sys, o, dt), radii.radius.size());
  return 0;
}
