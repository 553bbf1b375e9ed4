#include "coupling/coupled_case.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "contact_nscd/grain_fill.h"
#include "contact_nscd/grain_system.h"
#include "contact_nscd/nscd_keys.h"
#include "core/input_error.h"
#include "core/output.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "core/runner.h"
#include "coupling/coupled_solver.h"
#include "fluid_fem/fluid_case.h"
#include "fluid_fem/fluid_solver.h"
#include "fluid_fem/petsc_system.h"

namespace sortflow::coupling {

namespace {

void declare_coupled(CaseSchema& s) {
  fluid::declare_fluid_keys(s);
  s.add("time.dt").real().positive().def(1e-3).unit("s").doc("fluid time step (grains sub-step inside)");
  s.add("time.end").real().positive().def(1.0).unit("s").doc("end time");
  s.add("time.scheme").string().choices({"backward_euler", "bdf2"}).def_str("backward_euler").doc("fluid time scheme");
  s.add("materials.*.density").real().positive().required().unit("kg/m^3").doc("grain material density");
  s.add("grains.material").string().required().doc("material of the grains ([materials.<name>])");
  s.add("grains.diameter").reals().lengths({2}).positive().required().unit("m").doc(
      "grain diameters, uniform in [min, max]");
  s.add("grains.fill").string().choices({"lattice", "random"}).def_str("lattice").doc(
      "initial placement: jittered lattice, or random sequential addition");
  s.add("grains.region_lo").reals().lengths({2, 3}).required().unit("m").doc("lower corner of the fill box");
  s.add("grains.region_hi").reals().lengths({2, 3}).required().unit("m").doc("upper corner of the fill box");
  s.add("grains.spacing").real().non_negative().def(0.0).unit("m").doc(
      "lattice spacing (0: 1.1 x the largest diameter + 2 jitter)");
  s.add("grains.jitter").real().non_negative().def(0.0).unit("m").doc("lattice jitter amplitude");
  s.add("grains.count").integer().non_negative().def_int(0).doc("number of grains (0: fill the box)");
  s.add("grains.friction").real().range(0, 2).def(0.3).doc("Coulomb friction, grain-grain and grain-wall");
  s.add("grains.restitution").real().range(0, 1).def(0.0).doc("Newton restitution");
  s.add("grains.fixed").boolean().def_bool(false).doc("hold the grains in place (a fixed packed bed)");
  s.add("grains.obstacle_groups").strings().def("[]").doc(
      "mesh boundary groups the grains collide with (empty: all)");
  nscd::NscdKeyDefaults nd;
  nscd::declare_nscd_keys(s, "grains.", nd);
  s.add("coupling.drag_law").string().choices(drag_laws().names()).def_str("dallavalle").doc("drag law");
  s.add("coupling.drag_multiplier").real().positive().def(1.0).doc("C_d");
  s.add("coupling.beta").real().range(0, 10).def(1.8).doc("dallavalle porosity exponent");
  s.add("coupling.porosity_floor").real().range(0.05, 0.95).def(0.3).doc("lowest porosity");
  s.add("coupling.sphere_equivalent").boolean().def_bool(false).doc(
      "2D: convert the disk solid fraction to the sphere one");
  s.add("output.fluid").boolean().def_bool(true).doc("write fluid.xdmf");
  s.add("output.grains").boolean().def_bool(true).doc("write grains.xdmf");
}

Vec3 vec(const std::vector<double>& v) { return Vec3(v[0], v[1], v.size() > 2 ? v[2] : 0.0); }

nscd::FillSpec fill_spec(const Case& c, int dim) {
  nscd::FillSpec f;
  f.dim = dim;
  f.lo = vec(c.reals("grains.region_lo"));
  f.hi = vec(c.reals("grains.region_hi"));
  const auto d = c.reals("grains.diameter");
  f.r_min = d[0] / 2;
  f.r_max = d[1] / 2;
  f.jitter = c.real("grains.jitter");
  f.spacing = c.real("grains.spacing") > 0 ? c.real("grains.spacing") : 1.1 * d[1] + 2 * f.jitter;
  f.n_max = c.integer("grains.count");
  f.seed = static_cast<std::uint64_t>(c.integer("case.seed"));
  return f;
}

std::vector<std::string> obstacle_groups(const Case& c, const Mesh& mesh) {
  auto g = c.strings("grains.obstacle_groups");
  return g.empty() ? mesh.boundary_names() : g;
}

void check_coupled(const Case& c) {
  const Mesh mesh = load_mesh(fluid::mesh_source_from_case(c, false));
  fluid::check_fluid_boundaries(c, mesh);
  if (!c.has("materials." + c.string("grains.material") + ".density"))
    c.fail("grains.material", "names no [materials.<name>] table");
  const auto d = c.reals("grains.diameter");
  if (d[0] > d[1]) c.fail("grains.diameter", "must be [min, max] with min <= max");
  const nscd::FillSpec f = fill_spec(c, mesh.dim());
  for (int k = 0; k < mesh.dim(); ++k) {
    if (f.hi[k] - f.lo[k] < 2 * f.r_max) c.fail("grains.region_hi", "must exceed region_lo by a diameter in every direction");
    if (f.lo[k] < mesh.lower()[k] - 1e-12 || f.hi[k] > mesh.upper()[k] + 1e-12)
      c.fail("grains.region_lo", "the fill box must lie inside the mesh bounding box");
  }
  if (c.string("grains.fill") == "lattice" && f.spacing - 2 * f.jitter < 2 * f.r_max * (1 - 1e-12))
    c.fail("grains.spacing", "minus twice grains.jitter must be at least the largest diameter");
  for (const auto& o : c.strings("grains.obstacle_groups"))
    if (!mesh.boundary(o)) c.fail("grains.obstacle_groups", "names '" + o + "', not a physical group of the mesh");
}

/// The grains of the case, obstacles from the mesh boundary groups.
void build_grains(const Case& c, const Mesh& mesh, nscd::GrainSystem& sys) {
  auto& laws = sys.laws();
  const std::string name = c.string("grains.material");
  const double rho = c.real("materials." + name + ".density");
  const int mat = laws.add_material({name, rho});
  const int wall = laws.add_material({"wall", 1.0});
  const nscd::PairLaw law{c.real("grains.restitution"), c.real("grains.friction"), 0.0};
  laws.set(mat, mat, law);
  laws.set(mat, wall, law);
  for (const auto& g : obstacle_groups(c, mesh)) {
    const int k = sys.obstacles().add_group(g, wall);
    sys.obstacles().add_boundary(mesh, *mesh.boundary(g), k);
  }
  const nscd::FillSpec spec = fill_spec(c, mesh.dim());
  const nscd::FilledGrains f = c.string("grains.fill") == "lattice" ? nscd::lattice_fill(spec) : nscd::random_fill(spec);
  for (std::size_t i = 0; i < f.x.size(); ++i) sys.grains().add(f.x[i], f.radius[i], rho, mat);
}

/// Per-step scalars of the grains.
struct GrainStats {
  Vec3 v_mean = Vec3::Zero();
  double v_max = 0, kinetic = 0, height_mean = 0, height_max = 0;
};

GrainStats grain_stats(const nscd::Grains& g, const Mesh& mesh, const Vec3& gravity) {
  GrainStats s;
  const Vec3 up = gravity.norm() > 0 ? Vec3(-gravity.normalized()) : Vec3(0, 1, 0);
  double base = 1e300;
  for (const auto& x : mesh.nodes()) base = std::min(base, x.dot(up));
  const Index n = g.size();
  if (n == 0) return s;
  s.height_max = -1e300;
  for (Index i = 0; i < n; ++i) {
    s.v_mean += g.v[i] / n;
    s.v_max = std::max(s.v_max, g.v[i].norm());
    s.height_mean += 2.0 * (g.x[i].dot(up) - base) / n;
    s.height_max = std::max(s.height_max, g.x[i].dot(up) - base + g.radius[i]);
  }
  s.kinetic = g.kinetic_energy();
  return s;
}

class CoupledOutputs {
 public:
  CoupledOutputs(const Case& c, const RunContext& ctx, const Mesh& mesh, const fluid::FluidSolver& fluid, bool root)
      : root_(root), dim_(mesh.dim()) {
    if (!root_) return;
    if (c.boolean("output.fluid")) fluid_ = std::make_unique<XdmfFieldWriter>(ctx.out_dir, "fluid", mesh);
    if (c.boolean("output.grains")) grains_ = std::make_unique<XdmfPointWriter>(ctx.out_dir, "grains");
    std::vector<std::string> cols{"step", "t", "dt", "n_grains", "contacts", "substeps", "warnings", "newton", "ksp",
                                  "step_reductions", "mass_balance", "phi_min", "n_clamped", "n_outside", "max_slip",
                                  "v_mean_x", "v_mean_y", "v_mean_z", "v_max", "kinetic_energy", "height_mean",
                                  "height_max"};
    const char* fc[] = {"_Fx", "_Fy", "_Fz"};
    for (const auto& b : fluid.problem().boundaries) {
      cols.push_back(b.group + "_flux");
      for (int k = 0; k < dim_; ++k) cols.push_back(b.group + fc[k]);
    }
    csv_ = std::make_unique<CsvWriter>(ctx.out_dir / "coupled.csv", cols);
  }

  void fields(const fluid::FluidSolver& f, const std::vector<double>& phi, const nscd::GrainSystem& g, double t) {
    if (!root_) return;
    if (fluid_) {
      const auto u = f.velocities();
      std::vector<double> uu(3 * u.size());
      for (std::size_t i = 0; i < u.size(); ++i)
        for (int k = 0; k < 3; ++k) uu[3 * i + k] = u[i][k];
      const auto p = f.pressures();
      fluid_->write(t, {{"velocity", 3, uu.data()}, {"pressure", 1, p.data()}, {"porosity", 1, phi.data()}});
    }
    if (grains_) {
      const auto& gr = g.grains();
      std::vector<double> v(3 * gr.size()), r(gr.size()), mat(gr.size()), id(gr.size());
      for (Index i = 0; i < gr.size(); ++i) {
        for (int k = 0; k < 3; ++k) v[3 * i + k] = gr.v[i][k];
        r[i] = gr.radius[i];
        mat[i] = gr.material[i];
        id[i] = gr.id[i];
      }
      grains_->write(t, gr.x,
                     {{"velocity", 3, v.data()}, {"radius", 1, r.data()}, {"material", 1, mat.data()}, {"id", 1, id.data()}});
    }
  }

  /// One row; boundary_fluxes and mass_balance are collective.
  void step(long step, double t, double dt, const fluid::FluidSolver& f, const CoupledReport& r, const GrainStats& s) {
    const auto fluxes = f.boundary_fluxes();
    const double mass = f.mass_balance();
    if (!root_) return;
    std::vector<double> row{double(step), t, dt, double(r.grains.n_grains), double(r.grains.n_contacts),
                            double(r.grains.n_substeps), double(r.grains.n_warnings), double(r.fluid.newton_iterations),
                            double(r.fluid.ksp_iterations), double(r.fluid.step_reductions), mass, r.min_porosity,
                            double(r.n_clamped), double(r.n_outside), r.max_slip, s.v_mean.x(), s.v_mean.y(),
                            s.v_mean.z(), s.v_max, s.kinetic, s.height_mean, s.height_max};
    for (const auto& b : fluxes) {
      row.push_back(b.flux);
      for (int k = 0; k < dim_; ++k) row.push_back(b.force[k]);
    }
    csv_->row(row);
  }

 private:
  bool root_;
  int dim_;
  std::unique_ptr<XdmfFieldWriter> fluid_;
  std::unique_ptr<XdmfPointWriter> grains_;
  std::unique_ptr<CsvWriter> csv_;
};

void set_hydrostatic(const Mesh& mesh, const fluid::FluidProblem& pb, fluid::FluidSolver& fluid) {
  std::vector<Vec3> u(mesh.n_nodes(), Vec3::Zero());
  std::vector<double> p(mesh.n_nodes());
  const Vec3 top = mesh.upper();
  for (std::size_t i = 0; i < p.size(); ++i)
    p[i] = pb.properties.density * pb.properties.gravity.dot(mesh.node(static_cast<Index>(i)) - top);
  fluid.set_state(u, p);
}

CouplingSettings coupling_settings(const Case& c, const fluid::FluidProblem& pb) {
  CouplingSettings cs;
  cs.drag_law = c.string("coupling.drag_law");
  cs.drag.multiplier = c.real("coupling.drag_multiplier");
  cs.drag.beta = c.real("coupling.beta");
  cs.porosity_floor = c.real("coupling.porosity_floor");
  cs.sphere_equivalent = c.boolean("coupling.sphere_equivalent");
  cs.gravity = pb.properties.gravity;
  cs.fixed_grains = c.boolean("grains.fixed");
  return cs;
}

nscd::NscdSettings nscd_settings(const Case& c) { return nscd::read_nscd_keys(c, "grains.", false); }

int run_coupled(const Case& c, const RunContext& ctx) {
  fluid::ensure_petsc_initialized();
  const bool root = mpi_rank() == 0;
  PhaseTimers timers;
  Mesh mesh;
  {
    auto _ = timers.scope("mesh");
    mesh = load_mesh(fluid::mesh_source_from_case(c, ctx.smoke));
  }
  fluid::check_fluid_boundaries(c, mesh);
  const fluid::FluidProblem problem = fluid::fluid_problem_from_case(c, mesh.dim());
  fluid::FluidSolver fluid(mesh, problem);
  set_hydrostatic(mesh, problem, fluid);
  nscd::GrainSystem grains(mesh.dim(), nscd_settings(c));
  {
    auto _ = timers.scope("initial grains");
    build_grains(c, mesh, grains);
  }
  CoupledSolver coupled(mesh, fluid, grains, coupling_settings(c, problem), {}, &timers);
  coupled.initialize();

  const double dt = c.real("time.dt");
  double t_end = c.real("time.end");
  if (ctx.smoke) t_end = std::min(t_end, 5 * dt);
  const long n_steps = static_cast<long>(std::llround(t_end / dt));
  if (root)
    std::printf("coupled: %zu grains (%s), %dD fluid %zu nodes / %zu cells / %ld dofs (%s), dt %.2e s, %ld steps%s\n",
                static_cast<std::size_t>(grains.grains().size()), c.string("grains.material").c_str(), mesh.dim(),
                mesh.n_nodes(), mesh.n_cells(), fluid.n_dofs(), fluid.solver_description().c_str(), dt, n_steps,
                c.boolean("grains.fixed") ? ", grains fixed" : "");

  CoupledOutputs out(c, ctx, mesh, fluid, root);
  OutputClock clock(c.real("output.interval"));
  const int log_every = ctx.log_every > 0 ? ctx.log_every : static_cast<int>(c.integer("output.log_every"));
  Progress progress(t_end, log_every, ctx.quiet || !root);
  {
    auto _ = timers.scope("output");
    clock.due(0.0);
    out.fields(fluid, coupled.porosity(), grains, 0.0);
  }
  long warnings = 0;
  GrainStats stats;
  double worst_mass = 0.0;
  for (long step = 1; step <= n_steps; ++step) {
    const CoupledReport r = coupled.step(dt);
    const double t = step * dt;
    warnings += r.grains.n_warnings;
    if (r.grains.n_warnings > 0 && root)
      std::fprintf(stderr, "\nwarning: step %ld, t = %.4f s: contact solve out of budget in %d sub-step(s)\n", step, t,
                   r.grains.n_warnings);
    {
      auto _ = timers.scope("diagnostics");
      stats = grain_stats(grains.grains(), mesh, problem.properties.gravity);
      out.step(step, t, dt, fluid, r, stats);
      worst_mass = std::max(worst_mass, std::abs(fluid.mass_balance()));
    }
    if (clock.due(t)) {
      auto _ = timers.scope("output");
      out.fields(fluid, coupled.porosity(), grains, t);
    }
    progress.update(step, t, dt,
                    {{"contacts", double(r.grains.n_contacts)}, {"sub", double(r.grains.n_substeps)},
                     {"newton", double(r.fluid.newton_iterations)}, {"phi_min", r.min_porosity},
                     {"v_max", stats.v_max}});
  }
  progress.finish(n_steps, n_steps * dt);
  if (root) {
    std::printf("%s", timers.table(progress.elapsed()).c_str());
    std::printf(
        "coupled: %zu grains, t = %.4g s, mean velocity (%.4g, %.4g, %.4g) m/s, bed height %.4g m "
        "(top %.4g m), max |mass balance| %.3e, %ld contact warnings\n",
        static_cast<std::size_t>(grains.grains().size()), n_steps * dt, stats.v_mean.x(),
        stats.v_mean.y(), stats.v_mean.z(), stats.height_mean, stats.height_max, worst_mass,
        warnings);
  }
  return 0;
}

}  // namespace

void register_coupled_case() {
  add_case_runner(
      "coupled",
      {"grains in a fluid: sedimentation, fixed or fluidised beds (two-way coupled, MODEL.md 3)",
       declare_coupled, check_coupled, run_coupled});
}

}  // namespace sortflow::coupling
