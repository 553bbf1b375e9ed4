// bench_contact_pile: deposition and settled pile of rigid spheres with the queue NSCD solver
// (issue 4). 22,000 spheres d = 10 mm, 2500 kg/m^3, closed-bottom box 0.33 x 0.33 m base,
// μ = 0.5 everywhere, inelastic, dt = 1e-3 s; loose lattice (spacing 1.05 d, jitter, seed 1),
// settle `--settle` s, then time `--time` s of the settled pile.
// Prints a table per phase and the line
//   RESULT contact_pile grains=… contacts=… steps=… ns_per_contact_update=…
//          wall_s_per_sim_s=… pops_per_contact=…
// (the figures of the timed, settled phase; ns_per_contact_update = solver wall time per local
// solve, the pops; ns/pop_all in the table = all the step's work per pop), with
//   local_solve_ns=… update_over_local_solve=…
// the in-run baseline: a plain sweep of the solver's local solve (the kernel of a pop, no queue,
// check or warm start) over copies of the same rows and bodies, in row order, 20 sweeps spread
// over the timed phase (median), and ns_per_contact_update over it. The VM this was written on
// runs in speed phases ~1.2-1.4x apart that move both, so the ratio compares across runs and
// machines; the 40 ns target assumes a local solve of 15-20 ns. Options: --grains N
// --settle T --time T --base L (box side, m, 0.33; a narrower box gives a deep pile of fewer
// grains) --slop s (0.5) --requeue r (0.2) (NscdSettings; 0 and 1 give the solver before
// 2026-12-16) --tol m (1e-5) --threads n --solver queue|gauss_seidel --relax omega (1)
// --order rows|bottom_up|top_down (rows) --regions (the region-parallel queue solve; by
// default the solve is serial and detection, rows, free velocity and integration run on the
// n threads) --n-regions k (with --regions: k regions whatever the threads, the same answer
// on 1 and 2 threads; 0, the default: one per thread) --no-check-friction (the check pass on the
// normal law only, as before 2026-12-17) --seed n (1: the lattice jitter) --overlap
// velocity|position (NscdSettings::overlap_correction; velocity, the figures of docs/PERFORMANCE.md
// before 2026-12-16's sixth session; the grains runner uses position). cpu/sim and cpu_ns/pop:
// process CPU time per simulated second and the solving thread's CPU time per pop (less sensitive
// than wall time to other jobs on a shared machine).
// --shape cylinder (issue 17): the pile of rigid clusters instead, cylinders of d = 10 mm spheres
// (lengths 2, 2.5, 3 d of 3, 4, 5 spheres, cycled; random orientations, seeded) on a lattice of
// spacing 1.05 x 3 d, through GrainSystem's general path; then the sphere pile of the same grain
// count in the same box in the same run, the two settled piles side by side (ns per contact
// update, its CPU time, settled wall time per simulated second, their ratios) and one line
//   RESULT contact_pile_cylinders grains=… ns_per_contact_update=… sphere_ns_per_contact_update=…
//          ratio=… cpu_ns_per_contact_update=… sphere_cpu_ns_per_contact_update=… cpu_ratio=…
//          wall_s_per_sim_s=… sphere_wall_s_per_sim_s=… pops_per_contact=… sphere_pops_per_contact=…
// (10,000 cylinders: --grains 10000 --base 1.05, a pile ~10 lattice layers deep as 1,000 in the
// 0.33-m box).
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "bench/contact_bench.h"
#include "contact_nscd/cluster_shape.h"
#include "contact_nscd/grain_fill.h"
#include "contact_nscd/grain_system.h"

using namespace sortflow;
using namespace sortflow::nscd;

namespace {

/// A phase's step totals, wall and CPU time (s) and simulated time (s).
struct Phase : bench::StepTotals {
  double wall = 0, cpu = 0, sim = 0;
};

/// CPU time of the process, all threads (s): less sensitive than wall time to other jobs on a
/// shared machine (with 1 thread, cpu ≈ wall on an idle machine).
double cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/// The in-run baseline of ns_per_contact_update: one plain sweep of the solver's local solve
/// (solve_contact_packed, the kernel of a pop) over the system's last rows in row order, on
/// copies of its rows and bodies (the system is not changed), with no queue, no check and no
/// warm start, on the calling thread (also with --threads 2). Returns the sweep's wall time per
/// row (ns); 0 without rows.
struct LocalSolveBaseline {
  std::vector<ContactRow> rows;
  std::vector<BodyState> bodies;
  double sweep_ns_per_row(const GrainSystem& sys) {
    const Grains& g = sys.grains();
    rows = sys.rows();
    if (rows.empty()) return 0.0;
    bodies.resize(g.size());
    for (Index i = 0; i < g.size(); ++i)
      bodies[i] = BodyState{g.v[i], g.w[i], g.inv_mass[i], g.inv_inertia[i]};
    double sink = 0.0;
    const auto t0 = std::chrono::steady_clock::now();
    for (ContactRow& c : rows) {
      double dpn, dpt2;
      solve_contact_packed<false>(c, nullptr, bodies.data(), dpn, dpt2, 1.0);
      sink += dpn;
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    asm volatile("" : : "r"(&sink) : "memory");  // keep the sweep's results alive
    return 1e9 * s / static_cast<double>(rows.size());
  }
};

/// Median of v; 0 when empty.
double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

/// Run `duration` of simulated time. With `baseline_every` > 0, after every that many steps a
/// LocalSolveBaseline sweep (its time is not counted in the phase) appends its ns per row to
/// `baseline_ns`: the kernel's cost in the same minutes as the solver's (the VM's speed varies).
Phase run(GrainSystem& sys, double dt, double duration, bool verbose, long baseline_every = 0,
          std::vector<double>* baseline_ns = nullptr) {
  Phase ph;
  LocalSolveBaseline baseline;
  double excluded_wall = 0.0, excluded_cpu = 0.0;
  const Vec3 g(0, -9.81, 0);
  const long n_steps = std::lround(duration / dt);
  auto t0 = std::chrono::steady_clock::now();
  const double c0 = cpu_seconds();
  for (long k = 0; k < n_steps; ++k) {
    Grains& gr = sys.grains();
    for (Index i = 0; i < gr.size(); ++i) gr.force[i] = gr.mass[i] * g;
    sys.step(dt);
    const auto& d = sys.diagnostics();
    ph.add(d);
    if (verbose && (k + 1) % 100 == 0)
      std::printf(
          "  t %6.3f  contacts %7d  rows %7d  sub %d  pops/contact %7.2f  pen %.2e  KE %.3e\n",
          sys.time(), d.n_contacts, d.n_candidates, d.n_substeps, d.pops_per_contact,
          d.max_interpenetration, sys.grains().kinetic_energy());
    if (baseline_every > 0 && (k + 1) % baseline_every == 0) {
      const auto b0 = std::chrono::steady_clock::now();
      const double bc0 = cpu_seconds();
      if (const double ns = baseline.sweep_ns_per_row(sys); ns > 0) baseline_ns->push_back(ns);
      excluded_wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count();
      excluded_cpu += cpu_seconds() - bc0;
    }
  }
  ph.wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() - excluded_wall;
  ph.cpu = cpu_seconds() - c0 - excluded_cpu;
  ph.sim = duration;
  return ph;
}

void print(const char* name, const Phase& p) {
  std::printf(
      "%-10s %7ld %9.3f %10.3f %9.3f %9ld %9ld %10.2f %10.1f %10.1f %10.1f %6ld %8ld %10.2e\n",
      name, p.steps, p.wall, p.wall / p.sim, p.cpu / p.sim, p.contacts, p.rows, p.pops_per_row(),
      1e9 * p.t_solve / std::max(1L, p.pops), 1e9 * p.cpu_solve / std::max(1L, p.pops),
      1e9 * p.wall / std::max(1L, p.pops), p.warnings, p.rebuilds, p.max_pen);
}

void print_phases(const char* name, const Phase& p) {
  std::printf(
      "%-10s detection %6.1f %%  rows+free velocity %6.1f %%  solve %6.1f %%  "
      "integrate+diagnostics %6.1f %%  (of %.3f s)  sub-steps %ld  sweeps/sub-step %.1f  "
      "rows checked/sub-step %.0f  position correction: %.2f rows queued and %.2f pops per "
      "sub-step\n",
      name, 100 * p.t_detect / p.wall, 100 * p.t_rows / p.wall, 100 * p.t_solve / p.wall,
      100 * p.t_integrate / p.wall, p.wall, p.substeps,
      static_cast<double>(p.sweeps) / std::max(1L, p.substeps),
      static_cast<double>(p.checked) / std::max(1L, p.substeps),
      static_cast<double>(p.position_rows) / std::max(1L, p.substeps),
      static_cast<double>(p.position_pops) / std::max(1L, p.substeps));
}

/// The bench's options: the solver's settings (NscdSettings; the bench's defaults tol 1e-5 m
/// = 1e-3 d, slop 0.5 and requeue 0.2 bring the pile to rest: docs/PERFORMANCE.md) and the
/// pile's.
struct PileOptions {
  NscdSettings s;
  long n_grains = 22000;
  double settle = 1.0, timed = 0.5;
  double L = 0.33;  ///< box side (m)
  int seed = 1;
  bool verbose = false, regions = false;
  std::string shape = "sphere";
  PileOptions() {
    s.tol = 1e-5;
    s.requeue = 0.2;
    s.slop = 0.5;
  }
};

bool parse_options(int argc, char** argv, PileOptions& o) {
  bench::Options opt("bench_contact_pile");
  opt.add("--grains", "N", o.n_grains)
      .add("--settle", "s", o.settle)
      .add("--time", "s", o.timed)
      .add("--base", "m", o.L)
      .add("--tol", "m", o.s.tol)
      .add("--threads", "n", o.s.n_threads)
      .add("--solver", "queue|gauss_seidel", o.s.solver)
      .add("--relax", "omega", o.s.relax)
      .add("--order", "rows|bottom_up|top_down", o.s.queue_order)
      .add("--slop", "s", o.s.slop)
      .add("--requeue", "r", o.s.requeue)
      .flag("--regions", o.regions)
      .add("--n-regions", "k", o.s.n_regions)
      .flag("--no-check-friction", o.s.check_friction, false)
      .add("--seed", "n", o.seed)
      .add("--overlap", "velocity|position", o.s.overlap_correction)
      .add("--shape", "sphere|cylinder", o.shape)
      .flag("--verbose", o.verbose);
  if (!opt.parse(argc, argv)) return false;
  if (o.regions) o.s.min_rows_parallel = 1;
  return true;
}

/// The closed-bottom box L x L and the loose lattice of spheres d = 10 mm, 2500 kg/m^3 (μ = 0.5
/// everywhere, inelastic).
void fill_pile(GrainSystem& sys, const PileOptions& o) {
  int glass = sys.laws().add_material({"glass", 2500});
  int wall = sys.laws().add_material({"wall", 0});
  sys.laws().set_default(PairLaw{0.0, 0.5, 0.0});
  const double d = 0.01;
  Vec3 lo(0, 0, 0), hi(o.L, 10.0, o.L);
  bench::add_open_box(sys, lo, hi, "box", wall);
  FillSpec f;
  f.lo = lo;
  f.hi = hi;
  f.r_min = f.r_max = 0.5 * d;
  f.spacing = 1.05 * d;
  f.jitter = 0.2 * (f.spacing - d);
  f.n_max = o.n_grains;
  f.seed = o.seed;
  FilledGrains fg = lattice_fill(f);
  for (std::size_t i = 0; i < fg.x.size(); ++i)
    sys.grains().add(fg.x[i], fg.radius[i], 2500, glass);
}

/// The same box with cylinders (see --shape): returns the lattice spacing used.
void fill_cylinders(GrainSystem& sys, const PileOptions& o) {
  int wood = sys.laws().add_material({"cylinder", 2500});
  int wall = sys.laws().add_material({"wall", 0});
  sys.laws().set_default(PairLaw{0.0, 0.5, 0.0});
  const double d = 0.01;
  Vec3 lo(0, 0, 0), hi(o.L, 100.0, o.L);
  bench::add_open_box(sys, lo, hi, "box", wall);
  const int k3 = sys.add_shape(make_cluster_shape("cyl3", cylinder_members(2 * d, d, 3)));
  const int k4 = sys.add_shape(make_cluster_shape("cyl4", cylinder_members(2.5 * d, d, 4)));
  const int k5 = sys.add_shape(make_cluster_shape("cyl5", cylinder_members(3 * d, d, 5)));
  const int kinds[3] = {k3, k4, k5};
  FillSpec f;
  f.lo = lo;
  f.hi = hi;
  f.r_min = f.r_max = 1.5 * d;
  f.spacing = 1.05 * 3 * d;
  f.jitter = 0.2 * (f.spacing - 3 * d);
  f.n_max = o.n_grains;
  f.seed = o.seed;
  FilledGrains fg = lattice_fill(f);
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> normal;
  for (std::size_t i = 0; i < fg.x.size(); ++i) {
    Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
    sys.add_cluster(fg.x[i], q.normalized(), kinds[i % 3], 2500, wood);
  }
}

void print_banner(const GrainSystem& sys, const PileOptions& o, double dt) {
  const NscdSettings& s = o.s;
  std::printf(
      "bench_contact_pile: %d grains, box %.2f x %.2f m, dt %.0e s, tol %.1e m, solver %s, "
      "relax %.2f, requeue %.2f, slop %.2f, order %s, overlaps corrected in the %s, %d "
      "threads%s%s\n",
      sys.grains().size(), o.L, o.L, dt, s.tol, s.solver.c_str(), s.relax, s.requeue, s.slop,
      s.queue_order.c_str(), s.overlap_correction == "position" ? "positions" : "velocities",
      omp_get_max_threads(),
      !o.regions ? ""
      : s.n_regions > 0
          ? (", region-parallel queue, " + std::to_string(s.n_regions) + " regions").c_str()
          : ", region-parallel queue, one region per thread",
      s.check_friction ? "" : ", friction not checked");
}

/// The tables of the two phases, the in-run baseline and (with `result`) the RESULT line.
void print_results(const GrainSystem& sys, const Phase& a, const Phase& b,
                   const std::vector<double>& local_ns, bool result) {
  std::printf("\n%-10s %7s %9s %10s %9s %9s %9s %10s %10s %10s %10s %6s %8s %10s\n", "phase",
              "steps", "wall_s", "wall/sim", "cpu/sim", "contacts", "rows", "pops/row", "ns/pop",
              "cpu_ns/pop", "ns/pop_all", "warn", "rebuild", "max_pen");
  print("settling", a);
  print("settled", b);
  std::printf("\n");
  print_phases("settling", a);
  print_phases("settled", b);
  const double ns_update = 1e9 * b.t_solve / std::max(1L, b.pops);
  const double ns_local = median(local_ns);
  const double ratio = ns_local > 0 ? ns_update / ns_local : 0.0;
  std::printf(
      "settled    in-run baseline: one plain sweep of the local solve over the rows, median of "
      "%zu sweeps spread over the phase: %.1f ns per row; a contact update (the solve per pop) "
      "costs %.2fx that\n",
      local_ns.size(), ns_local, ratio);
  if (!result) return;
  std::printf(
      "\nRESULT contact_pile grains=%d contacts=%ld steps=%ld ns_per_contact_update=%.1f "
      "cpu_ns_per_contact_update=%.1f wall_s_per_sim_s=%.3f cpu_s_per_sim_s=%.3f "
      "pops_per_contact=%.2f local_solve_ns=%.1f update_over_local_solve=%.2f\n",
      sys.grains().size(), b.contacts, b.steps, ns_update, 1e9 * b.cpu_solve / std::max(1L, b.pops),
      b.wall / b.sim, b.cpu / b.sim, b.pops_per_row(), ns_local, ratio);
}

/// Settle and time one pile; prints its tables (and with `result` its RESULT line) and returns
/// the timed phase.
Phase run_pile(GrainSystem& sys, const PileOptions& o, double dt, bool result = true) {
  print_banner(sys, o, dt);
  Phase a = run(sys, dt, o.settle, o.verbose);
  std::vector<double> local_ns;  // the in-run baseline, 20 sweeps spread over the timed phase
  const long n_timed = std::lround(o.timed / dt);
  Phase b = run(sys, dt, o.timed, o.verbose, std::max(1L, n_timed / 20), &local_ns);
  print_results(sys, a, b, local_ns, result);
  return b;
}

/// --shape cylinder: the two settled piles side by side and the RESULT line (ns per contact
/// update: the solve's wall time per pop; its CPU time per pop beside it, less sensitive to
/// other jobs; settled wall time per simulated second).
void print_comparison(const Phase& c, const Phase& s, long n_cyl, long n_sph) {
  auto ns = [](const Phase& p) { return 1e9 * p.t_solve / std::max(1L, p.pops); };
  auto cpu_ns = [](const Phase& p) { return 1e9 * p.cpu_solve / std::max(1L, p.pops); };
  const double ratio = ns(s) > 0 ? ns(c) / ns(s) : 0.0;
  const double cpu_ratio = cpu_ns(s) > 0 ? cpu_ns(c) / cpu_ns(s) : 0.0;
  std::printf("\n%-10s %7s %9s %9s %10s %10s %10s %10s\n", "settled", "grains", "contacts",
              "rows", "pops/row", "ns/update", "cpu_ns/upd", "wall/sim");
  std::printf("%-10s %7ld %9ld %9ld %10.2f %10.1f %10.1f %10.3f\n", "cylinders", n_cyl,
              c.contacts, c.rows, c.pops_per_row(), ns(c), cpu_ns(c), c.wall / c.sim);
  std::printf("%-10s %7ld %9ld %9ld %10.2f %10.1f %10.1f %10.3f\n", "spheres", n_sph,
              s.contacts, s.rows, s.pops_per_row(), ns(s), cpu_ns(s), s.wall / s.sim);
  std::printf("%-10s %7s %9s %9s %10s %10.2f %10.2f %10.2f\n", "ratio", "", "", "", "", ratio,
              cpu_ratio, s.wall > 0 ? c.wall / s.wall : 0.0);
  std::printf(
      "\nRESULT contact_pile_cylinders grains=%ld ns_per_contact_update=%.1f "
      "sphere_ns_per_contact_update=%.1f ratio=%.2f cpu_ns_per_contact_update=%.1f "
      "sphere_cpu_ns_per_contact_update=%.1f cpu_ratio=%.2f wall_s_per_sim_s=%.3f "
      "sphere_wall_s_per_sim_s=%.3f pops_per_contact=%.2f sphere_pops_per_contact=%.2f\n",
      n_cyl, ns(c), ns(s), ratio, cpu_ns(c), cpu_ns(s), cpu_ratio, c.wall / c.sim, s.wall / s.sim,
      c.pops_per_row(), s.pops_per_row());
}

}  // namespace

int main(int argc, char** argv) {
  PileOptions o;
  if (!parse_options(argc, argv, o)) return 2;
  if (o.s.n_threads > 0) omp_set_num_threads(o.s.n_threads);
  const double dt = 1e-3;
  if (o.shape == "cylinder") {
    Phase c, s;
    long n_cyl = 0, n_sph = 0;
    {
      GrainSystem sys(3, o.s);
      fill_cylinders(sys, o);
      n_cyl = sys.grains().size();
      std::printf("cylinders (general path, overlap mode %s):\n", sys.overlap_mode_used().c_str());
      c = run_pile(sys, o, dt, false);
    }
    {
      GrainSystem sys(3, o.s);
      fill_pile(sys, o);
      n_sph = sys.grains().size();
      std::printf("\nspheres, the same grain count in the same box:\n");
      s = run_pile(sys, o, dt, false);
    }
    print_comparison(c, s, n_cyl, n_sph);
    return 0;
  }
  if (o.shape != "sphere") {
    std::fprintf(stderr, "bench_contact_pile: --shape must be sphere or cylinder\n");
    return 2;
  }
  GrainSystem sys(3, o.s);
  fill_pile(sys, o);
  run_pile(sys, o, dt);
  return 0;
}
