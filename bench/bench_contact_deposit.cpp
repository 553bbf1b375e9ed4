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

#include "contact_nscd/grain_fill.h"
#include "contact_nscd/grain_system.h"

using namespace sortflow;
using namespace sortflow::nscd;

int main(int argc, char** argv) {
  double max_time = 4.0, width = 0.1, mass_light = 0.25, mass_heavy = 0.45;
  int threads = 1;
  bool verbose = false;
  std::string solver = "queue";
  double tol = 1e-6, budget = 100;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? argv[++i] : (std::exit(2), argv[0]); };
    if (a == "--time")
      max_time = std::atof(next());
    else if (a == "--threads")
      threads = std::atoi(next());
    else if (a == "--width")
      width = std::atof(next());
    else if (a == "--mass-light")
      mass_light = std::atof(next());
    else if (a == "--mass-heavy")
      mass_heavy = std::atof(next());
    else if (a == "--solver")
      solver = next();
    else if (a == "--tol")
      tol = std::atof(next());
    else if (a == "--budget")
      budget = std::atof(next());
    else if (a == "--verbose")
      verbose = true;
    else {
      std::fprintf(stderr,
                   "usage: bench_contact_deposit [--time s] [--threads n] [--width m] "
                   "[--mass-light kg] [--mass-heavy kg] [--solver queue|gauss_seidel] [--tol m] "
                   "[--budget pops] [--verbose]\n");
      return 2;
    }
  }
  const double d_min = 0.009, d_max = 0.011, rho[2] = {1410.0, 2500.0};
  const double target[2] = {mass_light, mass_heavy};
  const std::uint64_t seed = 1;
  // radii drawn as cases/jig/jig_pile.cpp draw_radii does
  std::vector<double> radius;
  std::vector<int> species;
  {
    std::mt19937_64 rng(seed * 7919 + 17);
    std::uniform_real_distribution<double> d(d_min, d_max);
    for (int s = 0; s < 2; ++s) {
      double m = 0;
      while (true) {
        const double r = 0.5 * d(rng);
        const double mi = rho[s] * 4.0 / 3.0 * M_PI * r * r * r;
        if (m + mi > target[s] && (m + mi - target[s]) > (target[s] - m)) break;
        radius.push_back(r);
        species.push_back(s);
        m += mi;
      }
    }
  }
  FillSpec fill;
  fill.lo = Vec3(0, 0, 0);
  fill.hi = Vec3(width, 1e3, width);
  fill.r_min = fill.r_max = 0.5 * d_max;
  fill.spacing = 1.06 * d_max;
  fill.jitter = 0.02 * d_max;
  fill.n_max = static_cast<long>(radius.size());
  fill.seed = seed;
  FilledGrains sites = lattice_fill(fill);

  NscdSettings settings;
  settings.tol = tol;
  settings.solver = solver;
  settings.max_pops_per_contact = budget;
  settings.n_threads = threads;
  if (threads > 0) omp_set_num_threads(threads);
  GrainSystem sys(3, settings);
  sys.laws().add_material({"light", rho[0]});
  sys.laws().add_material({"heavy", rho[1]});
  const int wall = sys.laws().add_material({"wall", 1.0});
  sys.laws().set_default(PairLaw{0.0, 0.5, 0.0});
  sys.obstacles().add_box_container(Vec3(0, 0, 0), Vec3(width, 1e3, width),
                                    {"-x", "+x", "-y", "-z", "+z"},
                                    sys.obstacles().add_group("tank", wall));
  for (std::size_t k = 0; k < radius.size(); ++k)
    sys.grains().add(sites.x[k], radius[k], rho[species[k]], species[k]);

  const Vec3 gravity(0, -9.81, 0);
  const double dt = 2e-3;
  double t = 0, vmax = 1e9;
  long step = 0, pops = 0, row_solves = 0, splits = 0, warnings = 0, substeps = 0, rebuilds = 0;
  double max_pen = 0, t_det = 0, t_rows = 0, t_solve = 0, t_int = 0;
  std::printf("bench_contact_deposit: %zu grains, box %.2f x %.2f m, dt %.0e s, %d threads\n",
              radius.size(), width, width, dt, omp_get_max_threads());
  auto t0 = std::chrono::steady_clock::now();
  while (t < max_time) {
    Grains& gr = sys.grains();
    for (Index i = 0; i < gr.size(); ++i) {
      gr.force[i] = gr.mass[i] * gravity;
      gr.torque[i] = Vec3::Zero();
    }
    sys.step(dt);
    t += dt;
    ++step;
    const auto& dg = sys.diagnostics();
    pops += dg.pops;
    row_solves += static_cast<long>(dg.n_candidates) * dg.n_substeps;
    splits += dg.n_splits;
    warnings += dg.n_warnings;
    substeps += dg.n_substeps;
    rebuilds += dg.n_rebuilds;
    max_pen = std::max(max_pen, dg.max_interpenetration);
    t_det += dg.time_detection;
    t_rows += dg.time_rows;
    t_solve += dg.time_solve;
    t_int += dg.time_integrate;
    vmax = 0;
    for (Index i = 0; i < gr.size(); ++i) vmax = std::max(vmax, gr.v[i].norm());
    if (verbose && step % 25 == 0)
      std::printf("  t %6.3f  v_max %.3e  rows %6d  contacts %6d  sub %3d  pops/row %7.2f  "
                  "splits %d  warn %d  pen %.2e\n",
                  t, vmax, dg.n_candidates, dg.n_contacts, dg.n_substeps, dg.pops_per_contact,
                  dg.n_splits, dg.n_warnings, dg.max_interpenetration);
    if (t > 0.2 && vmax < 0.005) break;
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("steps %ld  sim %.3f s  wall %.3f s  sub-steps %ld  pops/row %.2f  splits %ld  "
              "warnings %ld  rebuilds %ld  max_pen %.2e  v_max %.2e\n",
              step, t, wall_s, substeps, double(pops) / std::max(1L, row_solves), splits, warnings,
              rebuilds, max_pen, vmax);
  std::printf("phases: detection %.1f %%  rows %.1f %%  solve %.1f %%  integrate %.1f %%\n",
              100 * t_det / wall_s, 100 * t_rows / wall_s, 100 * t_solve / wall_s,
              100 * t_int / wall_s);
  std::printf("RESULT contact_deposit grains=%zu steps=%ld sim_s=%.3f wall_s=%.3f "
              "wall_s_per_step=%.4f pops_per_contact=%.2f ns_per_pop=%.1f\n",
              radius.size(), step, t, wall_s, wall_s / step,
              double(pops) / std::max(1L, row_solves), 1e9 * t_solve / std::max(1L, pops));
  return 0;
}
