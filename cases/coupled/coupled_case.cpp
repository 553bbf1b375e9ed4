#include "cases/coupled/coupled_case.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "cases/common/run_output.h"
#include "contact_nscd/grain_fill.h"
#include "contact_nscd/grain_scene.h"
#include "contact_nscd/shape_keys.h"
#include "contact_nscd/grain_system.h"
#include "contact_nscd/nscd_keys.h"
#include "core/case_mesh.h"
#include "core/input_error.h"
#include "core/output.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "core/runner.h"
#include "coupling/coupled_solver.h"
#include "coupling/coupling_keys.h"
#include "fluid_fem/fluid_keys.h"
#include "fluid_fem/fluid_solver.h"
#include "fluid_fem/petsc_system.h"

namespace sortflow::cases {

using namespace coupling;

namespace {

const std::vector<std::string> kLawShorthand{"grains.friction", "grains.restitution"};

/// The grain scene: the grains' material (spheres, or rigid clusters when it has shapes) and
/// the walls' ("wall"); obstacles beyond the mesh groups may be given as [obstacles.*]; the
/// grains come from the grains.* fill keys.
nscd::SceneOptions scene_options(const Case* c = nullptr) {
  nscd::SceneOptions o;
  o.fills = false;
  o.clusters = true;
  if (c) o.materials = {c->string("grains.material")};
  o.implicit_materials = {"wall"};
  return o;
}

void declare_coupled(CaseSchema& s) {
  fluid::declare_fluid_keys(s);
  s.add("time.dt").real().positive().def(1e-3).unit("s").doc("fluid time step (grains sub-step inside)");
  s.add("time.end").real().positive().def(1.0).unit("s").doc("end time");
  s.add("time.scheme").string().choices({"backward_euler", "bdf2"}).def_str("backward_euler").doc("fluid time scheme");
  nscd::declare_grain_scene(s, scene_options());
  fluid::declare_probe_keys(s);
  s.add("grains.material").string().required().doc("material of the grains ([materials.<name>])");
  s.add("grains.diameter").reals().lengths({2}).positive().unit("m").doc(
      "grain diameters, uniform in [min, max]");
  s.add("grains.fill").string().choices({"lattice", "random"}).def_str("lattice").doc(
      "initial placement: jittered lattice, or random sequential addition");
  s.add("grains.region_lo").reals().lengths({2, 3}).required().unit("m").doc("lower corner of the fill box");
  s.add("grains.region_hi").reals().lengths({2, 3}).required().unit("m").doc("upper corner of the fill box");
  s.add("grains.spacing").real().non_negative().def(0.0).unit("m").doc(
      "lattice spacing (0: 1.1 x the largest diameter + 2 jitter)");
  s.add("grains.jitter").real().non_negative().def(0.0).unit("m").doc("lattice jitter amplitude");
  s.add("grains.count").integer().non_negative().def_int(0).doc("number of grains (0: fill the box)");
  s.add("grains.friction").real().range(0, 2).def(0.3).doc(
      "Coulomb friction, grain-grain and grain-wall (shorthand: without [contact.*] tables)");
  s.add("grains.restitution").real().range(0, 1).def(0.0).doc(
      "Newton restitution (shorthand: without [contact.*] tables)");
  s.add("grains.fixed").boolean().def_bool(false).doc("hold the grains in place (a fixed packed bed)");
  s.add("grains.obstacle_groups").strings().def("[]").doc(
      "mesh boundary groups the grains collide with (empty: all)");
  nscd::declare_nscd_keys(s, "grains.", nscd::NscdKeyDefaults::immersed());
  declare_coupling_keys(s, true);
  s.add("output.fluid").boolean().def_bool(true).doc("write fluid.xdmf");
  s.add("output.grains").boolean().def_bool(true).doc("write grains.xdmf");
}

/// The fill; `cluster_r` > 0: clusters of that largest bounding radius (no diameters).
nscd::FillSpec fill_spec(const Case& c, int dim, double cluster_r) {
  nscd::FillSpec f;
  f.dim = dim;
  f.lo = nscd::vec3(c.reals("grains.region_lo"));
  f.hi = nscd::vec3(c.reals("grains.region_hi"));
  const auto d = cluster_r > 0 ? std::vector<double>{2 * cluster_r, 2 * cluster_r} : c.reals("grains.diameter");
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
  const Mesh mesh = load_mesh(mesh_source_from_case(c, false));
  fluid::check_fluid_boundaries(c, mesh);
  fluid::refuse_fluid_options(c, "coupled", false, false);
  if (!c.has("materials." + c.string("grains.material") + ".density"))
    c.fail("grains.material", "names no [materials.<name>] table");
  nscd::check_grain_scene(c, &mesh, mesh.dim(), scene_options(&c));
  nscd::check_law_shorthand(c, kLawShorthand);
  const double rc = nscd::cluster_radius(c, c.string("grains.material"), nscd::read_shapes(c));
  if (rc > 0 && mesh.dim() != 3) c.fail("grains.material", "has a shape: clusters exist in 3D only");
  if (rc == 0) {
    if (!c.has("grains.diameter")) c.fail("grains.diameter", "is required for grains of spheres");
    const auto d = c.reals("grains.diameter");
    if (d[0] > d[1]) c.fail("grains.diameter", "must be [min, max] with min <= max");
  }
  const nscd::FillSpec f = fill_spec(c, mesh.dim(), rc);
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
  for (auto& shape : nscd::read_shapes(c)) sys.add_shape(std::move(shape));
  auto& laws = sys.laws();
  nscd::add_scene_materials(c, scene_options(&c), laws);
  const int mat = laws.index(c.string("grains.material")), wall = laws.index("wall");
  if (nscd::has_contact_tables(c)) {
    nscd::add_contact_laws(c, laws);
  } else {  // the shorthand: one law for grain-grain and grain-wall
    const nscd::PairLaw law{c.real("grains.restitution"), c.real("grains.friction"), 0.0};
    laws.set(mat, mat, law);
    laws.set(mat, wall, law);
  }
  for (const auto& g : obstacle_groups(c, mesh)) {
    const int k = sys.obstacles().add_group(g, wall);
    sys.obstacles().add_boundary(mesh, *mesh.boundary(g), k);
  }
  nscd::add_obstacles(c, &mesh, sys);
  const std::string material = c.string("grains.material");
  const nscd::FillSpec spec = fill_spec(c, mesh.dim(), nscd::cluster_radius(c, material, sys.shapes()));
  const nscd::FilledGrains f = c.string("grains.fill") == "lattice" ? nscd::lattice_fill(spec) : nscd::random_fill(spec);
  nscd::add_fill_grains(c, sys, f, spec.seed, material, Vec3::Zero());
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
  /// ck: a restart's checkpoint (the files continued), or null.
  CoupledOutputs(const Case& c, const RunContext& ctx, const Mesh& mesh, const fluid::FluidSolver& fluid, bool root,
                 const CheckpointReader* ck)
      : root_(root), dim_(mesh.dim()) {
    if (!root_) return;
    if (c.boolean("output.fluid")) fluid_ = std::make_unique<FluidFieldWriter>(ctx.out_dir, mesh, ck, "out/fluid/");
    if (c.boolean("output.grains")) grains_ = std::make_unique<GrainFieldWriter>(ctx.out_dir, ck, "out/grains/");
    probes_ = std::make_unique<ProbeWriter>(ctx.out_dir, mesh, fluid::probes_from_case(c), false, ck, "out/probes/");
    std::vector<std::string> cols{"step", "t", "dt", "n_grains", "contacts", "substeps", "warnings", "newton", "ksp",
                                  "step_reductions", "mass_balance", "phi_min", "n_clamped", "n_outside", "max_slip",
                                  "v_mean_x", "v_mean_y", "v_mean_z", "v_max", "kinetic_energy", "height_mean",
                                  "height_max"};
    for (const auto& b : boundary_columns(fluid.problem(), dim_)) cols.push_back(b);
    csv_ = csv_writer(ctx.out_dir / "coupled.csv", cols, ck, "out/csv/");
  }

  void save_state(CheckpointWriter& ck) const {
    if (!root_) return;
    if (fluid_) fluid_->save_state(ck, "out/fluid/");
    if (grains_) grains_->save_state(ck, "out/grains/");
    probes_->save_state(ck, "out/probes/");
    csv_->save_state(ck, "out/csv/");
  }

  void fields(const fluid::FluidSolver& f, const std::vector<double>& phi, const nscd::GrainSystem& g, double t) {
    if (!root_) return;
    if (fluid_) fluid_->write(f, phi, t);
    if (grains_) grains_->write(g, t);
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
    append_boundary_values(row, fluxes, dim_);
    csv_->row(row);
    probes_->write(f, t);
  }

 private:
  bool root_;
  int dim_;
  std::unique_ptr<FluidFieldWriter> fluid_;
  std::unique_ptr<GrainFieldWriter> grains_;
  std::unique_ptr<ProbeWriter> probes_;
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

CouplingSettings settings(const Case& c, const fluid::FluidProblem& pb) {
  CouplingSettings cs = coupling_settings(c, pb.properties.gravity, true);
  cs.fixed_grains = c.boolean("grains.fixed");
  return cs;
}

nscd::NscdSettings nscd_settings(const Case& c) { return nscd::read_nscd_keys(c, "grains.", false); }

/// Everything of one coupled run, set up from the case; run() is the time loop.
class CoupledRun {
 public:
  CoupledRun(const Case& c, const RunContext& ctx)
      : c_(c), ctx_(ctx), root_(mpi_rank() == 0), mesh_(timed_case_mesh(c, ctx.smoke, timers_)),
        problem_(fluid::fluid_problem_from_case(c, mesh_.dim())), fluid_(mesh_, problem_),
        grains_(mesh_.dim(), nscd_settings(c)) {
    fluid::check_fluid_boundaries(c, mesh_);
    set_hydrostatic(mesh_, problem_, fluid_);
    {
      auto _ = timers_.scope("initial grains");
      build_grains(c, mesh_, grains_);
    }
    if (root_ && ctx.restart.empty()) warn_start_placement(grains_);
    coupled_ = std::make_unique<CoupledSolver>(mesh_, fluid_, grains_, settings(c, problem_),
                                               std::vector<GrainShape>{}, &timers_);
    coupled_->initialize();
    // ---- restart (docs/RESTART.md): the checkpoint's state over the run built again
    ck_ = restart_checkpoint(ctx);
    if (ck_) {
      grains_.restore_state(*ck_, "grains/");
      fluid_.restore_state(*ck_, "fluid/");
      coupled_->restore_state(*ck_, "coupling/");
      warnings_ = ck_->get<long>("run/warnings");
      worst_mass_ = ck_->get<double>("run/worst_mass");
      stats_ = grain_stats(grains_.grains(), mesh_, problem_.properties.gravity);
    }
  }

  int run() {
    const double dt = c_.real("time.dt");
    double t_end = c_.real("time.end");
    if (ctx_.smoke) t_end = std::min(t_end, 5 * dt);
    const long n_steps = static_cast<long>(std::llround(t_end / dt));
    announce(dt, n_steps);
    CoupledOutputs out(c_, ctx_, mesh_, fluid_, root_, ck_.get());
    OutputClock clock = output_clock(c_, ck_.get());
    CheckpointSchedule checkpoints(c_, ctx_.out_dir);
    Progress progress(t_end, log_every(c_, ctx_), ctx_.quiet || !root_);
    if (!ck_) {
      auto _ = timers_.scope("output");
      clock.due(0.0);
      out.fields(fluid_, coupled_->porosity(), grains_, 0.0);
    }
    for (long step = first_step(ck_.get()); step <= n_steps; ++step) {
      const CoupledReport r = coupled_->step(dt);
      const double t = step * dt;
      if (root_) warnings_ += report_contact_warnings(r.grains, step, t);
      {
        auto _ = timers_.scope("diagnostics");
        stats_ = grain_stats(grains_.grains(), mesh_, problem_.properties.gravity);
        out.step(step, t, dt, fluid_, r, stats_);
        worst_mass_ = std::max(worst_mass_, std::abs(fluid_.mass_balance()));
      }
      if (clock.due(t)) {
        auto _ = timers_.scope("output");
        out.fields(fluid_, coupled_->porosity(), grains_, t);
      }
      progress.update(step, t, dt,
                      {{"contacts", double(r.grains.n_contacts)}, {"sub", double(r.grains.n_substeps)},
                       {"newton", double(r.fluid.newton_iterations)}, {"phi_min", r.min_porosity},
                       {"v_max", stats_.v_max}});
      if (checkpoints.due(step, step == n_steps)) {
        auto _ = timers_.scope("checkpoint");
        CheckpointWriter w = begin_checkpoint(c_, ctx_, step, clock);
        save_state(w, out);
        checkpoints.write(w, step);
      }
    }
    progress.finish(n_steps, n_steps * dt);
    summary(progress.elapsed(), n_steps * dt);
    return 0;
  }

 private:
  void announce(double dt, long n_steps) const {
    if (!root_) return;
    std::printf("coupled: %zu grains (%s), %dD fluid %zu nodes / %zu cells / %ld dofs (%s), dt %.2e s, %ld steps%s\n",
                static_cast<std::size_t>(grains_.grains().size()), c_.string("grains.material").c_str(), mesh_.dim(),
                mesh_.n_nodes(), mesh_.n_cells(), fluid_.n_dofs(), fluid_.solver_description().c_str(), dt, n_steps,
                c_.boolean("grains.fixed") ? ", grains fixed" : "");
    for (const auto& shape : grains_.shapes()) std::printf("  %s\n", nscd::describe(shape).c_str());
  }
  /// A checkpoint's grains, fluid, coupling, outputs and the loop's own sums.
  void save_state(CheckpointWriter& w, const CoupledOutputs& out) {
    grains_.save_state(w, "grains/");
    fluid_.save_state(w, "fluid/");
    coupled_->save_state(w, "coupling/");
    out.save_state(w);
    w.put("run/warnings", warnings_);
    w.put("run/worst_mass", worst_mass_);
  }
  void summary(double wall, double t) const {
    if (!root_) return;
    std::printf("%s", timers_.table(wall).c_str());
    std::printf(
        "coupled: %zu grains, t = %.4g s, mean velocity (%.4g, %.4g, %.4g) m/s, bed height %.4g m "
        "(top %.4g m), max |mass balance| %.3e, %ld contact warnings\n",
        static_cast<std::size_t>(grains_.grains().size()), t, stats_.v_mean.x(), stats_.v_mean.y(),
        stats_.v_mean.z(), stats_.height_mean, stats_.height_max, worst_mass_, warnings_);
  }

  const Case& c_;
  const RunContext& ctx_;
  bool root_;
  PhaseTimers timers_;
  Mesh mesh_;
  fluid::FluidProblem problem_;
  fluid::FluidSolver fluid_;
  nscd::GrainSystem grains_;
  std::unique_ptr<CoupledSolver> coupled_;
  GrainStats stats_;
  long warnings_ = 0;
  double worst_mass_ = 0.0;
  std::unique_ptr<CheckpointReader> ck_;  ///< a restart's checkpoint, else null
};

int run_coupled(const Case& c, const RunContext& ctx) {
  fluid::ensure_petsc_initialized();
  CoupledRun run(c, ctx);
  return run.run();
}

}  // namespace

void register_coupled_case() {
  add_case_runner("coupled", {"grains in a fluid: sedimentation, fixed or fluidised beds (two-way coupled, docs/MODEL.md 3)",
                            declare_coupled, check_coupled, run_coupled, "plot_run.py", {}, {}});
}

}  // namespace sortflow::cases
