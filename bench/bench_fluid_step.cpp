// bench_fluid_step: time steps of the stabilised P1–P1 VANS solver (issue 3) on the jig tank.
// Box 0.33 x 0.35 x 0.33 m (y vertical, meshes/jig_tank.geo), tetrahedra of size `--size`
// (0.015 m), water (ρ = 1000, μ = 1e-3, g = −9.81 e_y), bottom inflow 0.28 m/s, side walls
// Nitsche C = 1000, pressure top, Δt = 1e-3 s, backward Euler, 2 warm-up steps then 20 timed.
// Prints the mesh size, a per-step table, medians, and the line
//   RESULT fluid_step nodes=… tets=… dofs=… assembly_ns_per_tet=… assembly_cpu_ns_per_tet=…
//          solve_s_per_step=… step_s=… bytes_per_dof=…
// assembly_ns_per_tet: one Jacobian + residual assembly including the insertion into the
// PETSc matrix, per tetrahedron (wall clock, median over the timed steps);
// assembly_cpu_ns_per_tet: the same in process CPU time, median of --assembly-repeats
// assemblies after the steps (less sensitive to other load on the machine); bytes_per_dof:
// resident size after the run minus after meshing (both after malloc_trim), over the dofs (matrix,
// ILU factors, Krylov basis, the solver's arrays). Options: --size h,
// --steps n, --warmup n, --assembly-repeats n (CPU-timed assemblies at the end, 10),
// --newton one_step|converged (default one_step: one linearised
// solve per step, MigFlow's default), --penalty-form paper|isotropic (the walls' Nitsche form,
// docs/MODEL.md §1.1; default paper, isotropic = the form before issue 22), --export-mesh PREFIX (write the mesh as PREFIX.xml in
// dolfin's XML format and its boundary facets as PREFIX_facets.txt, "group n0 n1 n2" a line,
// for bench/compare_fenics_step.py), and any -fluid_* PETSc option.
#include <malloc.h>
#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "core/parallel.h"
#include "fluid_fem/fluid_solver.h"
#include "fluid_fem/petsc_system.h"

using namespace sortflow;
using namespace sortflow::fluid;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// CPU time of this process (less sensitive than wall time to other load on the machine).
double cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/// Current resident set size in bytes (/proc/self/statm).
double rss_bytes() {
  long pages = 0, resident = 0;
  if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return static_cast<double>(resident) * 4096.0;
}

/// The mesh in dolfin's XML format (PREFIX.xml) and its boundary facets by group.
void export_mesh(const Mesh& mesh, const std::string& prefix) {
  const int d = mesh.dim();
  std::FILE* f = std::fopen((prefix + ".xml").c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + prefix + ".xml");
  std::fprintf(f, "<?xml version=\"1.0\"?>\n<dolfin xmlns:dolfin=\"http://fenicsproject.org\">\n");
  std::fprintf(f, "  <mesh celltype=\"%s\" dim=\"%d\">\n", d == 3 ? "tetrahedron" : "triangle", d);
  std::fprintf(f, "    <vertices size=\"%zu\">\n", mesh.n_nodes());
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    const Vec3& x = mesh.node(static_cast<Index>(i));
    std::fprintf(f, "      <vertex index=\"%zu\" x=\"%.17g\" y=\"%.17g\" z=\"%.17g\"/>\n", i, x[0],
                 x[1], x[2]);
  }
  std::fprintf(f, "    </vertices>\n    <cells size=\"%zu\">\n", mesh.n_cells());
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    const Index* cn = mesh.cell(static_cast<Index>(c));
    std::fprintf(f, "      <%s index=\"%zu\"", d == 3 ? "tetrahedron" : "triangle", c);
    for (int a = 0; a <= d; ++a) std::fprintf(f, " v%d=\"%ld\"", a, static_cast<long>(cn[a]));
    std::fprintf(f, "/>\n");
  }
  std::fprintf(f, "    </cells>\n  </mesh>\n</dolfin>\n");
  std::fclose(f);
  f = std::fopen((prefix + "_facets.txt").c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + prefix + "_facets.txt");
  for (const auto& g : mesh.boundaries())
    for (std::size_t k = 0; k < g.n_facets(); ++k) {
      std::fprintf(f, "%s", g.name.c_str());
      for (int j = 0; j < d; ++j)
        std::fprintf(f, " %ld", static_cast<long>(g.facet_nodes[k * d + j]));
      std::fprintf(f, "\n");
    }
  std::fclose(f);
}

Expression constant(const std::string& text) {
  return Expression(text, "bench", SourcePos{"bench", 0});
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Options {
  double size = 0.015;
  int steps = 20, warmup = 2, repeats = 10;
  bool one_step = true;
  WallPenaltyForm penalty_form = WallPenaltyForm::paper;
  std::string export_prefix;
};

Options parse_options(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--size") && i + 1 < argc)
      o.size = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--steps") && i + 1 < argc)
      o.steps = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--warmup") && i + 1 < argc)
      o.warmup = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--newton") && i + 1 < argc)
      o.one_step = std::strcmp(argv[++i], "converged") != 0;
    else if (!std::strcmp(argv[i], "--assembly-repeats") && i + 1 < argc)
      o.repeats = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--export-mesh") && i + 1 < argc)
      o.export_prefix = argv[++i];
    else if (!std::strcmp(argv[i], "--penalty-form") && i + 1 < argc)
      o.penalty_form = std::strcmp(argv[++i], "isotropic") ? WallPenaltyForm::paper
                                                            : WallPenaltyForm::isotropic;
  }
  return o;
}

/// Water in the jig tank: bottom inflow 0.28 m/s, pressure top, Nitsche walls C = 1000 of
/// the given penalty form.
FluidProblem jig_tank_problem(bool one_step, WallPenaltyForm penalty_form) {
  FluidProblem pb;
  pb.properties.density = 1000.0;
  pb.properties.viscosity = 1e-3;
  pb.properties.gravity = Vec3(0, -9.81, 0);
  pb.newton.one_step = one_step;
  BoundaryCondition bottom, top, walls;
  bottom.group = "bottom";
  bottom.kind = BoundaryKind::inflow;
  bottom.normal_velocity = constant("0.28");
  top.group = "top";
  top.kind = BoundaryKind::pressure;
  top.pressure = constant("0");
  walls.group = "walls";
  walls.kind = BoundaryKind::wall;
  walls.penalty = 1000.0;
  walls.penalty_form = penalty_form;
  pb.boundaries = {bottom, top, walls};
  return pb;
}

/// Resident sizes (bytes, after malloc_trim) after meshing, after set-up, after the first
/// step, at the end.
struct Memory {
  double mesh = 0, setup = 0, first_step = 0, end = 0;
};

/// Per timed step: wall and CPU seconds, solve seconds, assembly ns per tet.
struct StepTimes {
  std::vector<double> step_s, step_cpu, solve_s, asm_ns;
};

/// warmup + steps time steps of Δt = 1e-3 s, one table line each (root).
StepTimes run_steps(FluidSolver& fluid, const Options& o, double dt, Memory& mem, bool root) {
  const double tets = static_cast<double>(fluid.mesh().n_cells());
  StepTimes t;
  mem.first_step = mem.setup;
  for (int k = 0; k < o.warmup + o.steps; ++k) {
    if (k == 1) {
      malloc_trim(0);
      mem.first_step = rss_bytes();  // + preconditioner, Krylov basis, PETSc solver code pages
    }
    const long a0 = fluid.n_assemblies();
    const auto s0 = std::chrono::steady_clock::now();
    const double c0 = cpu_seconds();
    const StepReport r = fluid.step(dt);
    const double cpu = cpu_seconds() - c0;
    const double wall = seconds_since(s0);
    const long na = std::max(1L, fluid.n_assemblies() - a0);
    if (root)
      std::printf("  %5d %10.4f %10.4f %10.4f %8d %8d %13.6e%s\n", k + 1, wall, r.assembly_seconds,
                  r.solve_seconds, r.newton_iterations, r.ksp_iterations, r.residual0,
                  k < o.warmup ? "  (warm-up)" : "");
    if (k < o.warmup) continue;
    t.step_s.push_back(wall);
    t.step_cpu.push_back(cpu);
    t.solve_s.push_back(r.solve_seconds);
    t.asm_ns.push_back(r.assembly_seconds / na / tets * 1e9);
  }
  return t;
}

/// Assembly alone, CPU time: `repeats` Jacobian + residual assemblies at the final state,
/// ns per tet each.
std::vector<double> cpu_assembly_ns(FluidSolver& fluid, int repeats, double dt) {
  const double tets = static_cast<double>(fluid.mesh().n_cells());
  std::vector<double> asm_cpu;
  for (int k = 0; k < repeats; ++k) {
    const double c0 = cpu_seconds();
    fluid.residual(dt);
    asm_cpu.push_back((cpu_seconds() - c0) / tets * 1e9);
  }
  return asm_cpu;
}

void print_summary(const FluidSolver& fluid, const Options& o, const StepTimes& t,
                   const std::vector<double>& asm_cpu, const Memory& mem, double peak_rss_kb) {
  const long nodes = static_cast<long>(fluid.mesh().n_nodes());
  const long tets = static_cast<long>(fluid.mesh().n_cells());
  const double nd = static_cast<double>(fluid.n_dofs());
  const double bytes_per_dof = (mem.end - mem.mesh) / nd;
  std::printf(
      "  memory (resident, B/dof over the after-meshing size): after set-up %.0f, after the "
      "first step %.0f, at the end %.0f\n",
      (mem.setup - mem.mesh) / nd, (mem.first_step - mem.mesh) / nd, bytes_per_dof);
  std::printf(
      "  medians over %d steps: step %.4f s, solve %.4f s, assembly %.0f ns/tet; "
      "peak RSS %.0f MB, solver memory %.0f B/dof (rank 0)\n",
      o.steps, median(t.step_s), median(t.solve_s), median(t.asm_ns), peak_rss_kb / 1024.0,
      bytes_per_dof);
  std::printf(
      "  CPU time: step %.4f s (median), assembly %.0f ns/tet (median of %d at the final "
      "state, min %.0f)\n",
      median(t.step_cpu), median(asm_cpu), o.repeats,
      *std::min_element(asm_cpu.begin(), asm_cpu.end()));
  std::printf(
      "RESULT fluid_step nodes=%ld tets=%ld dofs=%ld assembly_ns_per_tet=%.0f "
      "assembly_cpu_ns_per_tet=%.0f solve_s_per_step=%.4f step_s=%.4f bytes_per_dof=%.0f\n",
      nodes, tets, fluid.n_dofs(), median(t.asm_ns), median(asm_cpu), median(t.solve_s),
      median(t.step_s), bytes_per_dof);
}

}  // namespace

int main(int argc, char** argv) {
  MpiSession mpi(&argc, &argv);
  const Options o = parse_options(argc, argv);
  ensure_petsc_initialized(&argc, &argv);
  const bool root = mpi_rank() == 0;

  auto t0 = std::chrono::steady_clock::now();
  MeshSource src;
  src.file = std::string(SORTFLOW_SOURCE_DIR) + "/meshes/jig_tank.geo";
  src.parameters = {{"lc", o.size}};
  const Mesh mesh = load_mesh(src);
  const double t_mesh = seconds_since(t0);
  // return the heap gmsh freed to the system first, so that the solver's allocations show up
  // as new resident pages instead of reusing it (which would hide them)
  malloc_trim(0);
  Memory mem;
  mem.mesh = rss_bytes();
  if (!o.export_prefix.empty() && root) export_mesh(mesh, o.export_prefix);

  t0 = std::chrono::steady_clock::now();
  FluidSolver fluid(mesh, jig_tank_problem(o.one_step, o.penalty_form));
  malloc_trim(0);
  mem.setup = rss_bytes();  // + matrix (pattern, values), solver arrays
  const double t_setup = seconds_since(t0);

  if (root) {
    std::printf("bench_fluid_step: jig tank 0.33 x 0.35 x 0.33 m, size %.4g m, %d ranks\n", o.size,
                mpi_size());
    std::printf(
        "  nodes %ld  tets %ld  dofs %ld  mesh %.2f s  setup %.2f s  solver %s  newton %s\n",
        static_cast<long>(mesh.n_nodes()), static_cast<long>(mesh.n_cells()), fluid.n_dofs(),
        t_mesh, t_setup, fluid.solver_description().c_str(), o.one_step ? "one_step" : "converged");
    std::printf("  %5s %10s %10s %10s %8s %8s %13s\n", "step", "step_s", "assembly_s", "solve_s",
                "newton", "ksp", "residual");
  }
  const double dt = 1e-3;
  const StepTimes times = run_steps(fluid, o, dt, mem, root);
  const std::vector<double> asm_cpu = cpu_assembly_ns(fluid, o.repeats, dt);
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  // the solver's memory: resident size now minus the size after meshing (gmsh, the mesh)
  malloc_trim(0);
  mem.end = rss_bytes();
  if (root) print_summary(fluid, o, times, asm_cpu, mem, static_cast<double>(ru.ru_maxrss));
  return 0;
}
