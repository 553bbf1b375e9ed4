#include "cases/fluid/fluid_case.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>

#include "cases/common/run_output.h"
#include "cases/fluid/jet_export.h"
#include "core/case_mesh.h"
#include "core/input_error.h"
#include "core/output.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "core/runner.h"
#include "fluid_fem/fluid_keys.h"
#include "fluid_fem/fluid_solver.h"
#include "fluid_fem/jet_keys.h"
#include "fluid_fem/petsc_system.h"
#include "fluid_fem/turbulence_keys.h"

namespace sortflow::cases {

using namespace fluid;

namespace {

void declare_fluid_case(CaseSchema& s) {
  declare_fluid_keys(s);
  declare_jet_keys(s);
  declare_k_epsilon_keys(s);
  s.add("time.dt").real().positive().def(1e-3).unit("s").doc("time step");
  s.add("time.end").real().positive().def(1.0).unit("s").doc("end time");
  s.add("time.scheme")
      .string()
      .choices({"backward_euler", "bdf2", "steady"})
      .def_str("backward_euler")
      .doc("time scheme; steady: pseudo-time steps to a steady state");
  s.add("time.steady_tolerance")
      .real()
      .positive()
      .def(1e-6)
      .doc("steady: stop when max|u^{n+1} - u^n| <= tol max|u|");
  s.add("time.pseudo_growth")
      .real()
      .min(1.0)
      .def(1.0)
      .doc(
          "steady: the pseudo-time step grows by this factor after each step that converged "
          "in at most 4 Newton iterations without reduction, and halves per reduction (1: fixed)");
  s.add("time.dt_max").real().positive().unit("s").doc("steady: the largest pseudo-time step (default: none)");
  declare_probe_keys(s);
  declare_jet_export_keys(s);
}

/// The case's mesh source, with the jet's equivalent exit diameter when it has a [jet].
MeshSource fluid_mesh_source(const Case& c, const std::optional<JetSettings>& jet, bool smoke) {
  MeshSource src = mesh_source_from_case(c, smoke);
  if (jet) apply_jet(*jet, src);
  return src;
}

void check_fluid_case(const Case& c) {
  const std::optional<JetSettings> jet = jet_from_case(c);
  const Mesh mesh = load_mesh(fluid_mesh_source(c, jet, false));
  check_fluid_boundaries(c, mesh);
  if (c.string("fluid.turbulence") == "k_epsilon")
    read_k_epsilon_options(c, c.string("fluid.geometry") == "axisymmetric");
}

/// The outputs of a fluid run (written on rank 0 only).
class FluidOutputs {
 public:
  /// ck: a restart's checkpoint (the files continued), or null.
  FluidOutputs(const Case& c, const std::filesystem::path& dir, const Mesh& mesh, const FluidSolver& fluid, bool root,
               const CheckpointReader* ck = nullptr)
      : root_(root) {
    if (!root_) return;
    xdmf_ = std::make_unique<FluidFieldWriter>(dir, mesh, ck, "out/fluid/");
    probes_ = std::make_unique<ProbeWriter>(dir, mesh, probes_from_case(c), true, ck, "out/probes/");
    std::vector<std::string> bcols{"t"};
    for (const auto& b : boundary_columns(fluid.problem(), mesh.dim())) bcols.push_back(b);
    boundary_csv_ = csv_writer(dir / "boundary.csv", bcols, ck, "out/boundary/");
    solver_csv_ = csv_writer(
        dir / "solver.csv",
        std::vector<std::string>{"step", "t", "dt", "newton", "ksp", "residual0", "residual", "step_reductions",
                                 "mass_balance", "divergence_l2", "assembly_s", "solve_s"}, ck, "out/solver/");
  }

  void save_state(CheckpointWriter& ck) const {
    if (!root_) return;
    xdmf_->save_state(ck, "out/fluid/");
    probes_->save_state(ck, "out/probes/");
    boundary_csv_->save_state(ck, "out/boundary/");
    solver_csv_->save_state(ck, "out/solver/");
  }

  void fields(const FluidSolver& fluid, const KEpsilon* ke) {
    if (!root_) return;
    if (!ke) return xdmf_->write(fluid, fluid.porosity(), fluid.time());
    xdmf_->write(fluid, fluid.porosity(), fluid.time(),
                 {{"k", 1, ke->k().data()}, {"epsilon", 1, ke->epsilon().data()}});
  }

  /// Per-step diagnostics; boundary_fluxes/mass_balance/divergence are collective.
  void step(const FluidSolver& fluid, long step, double dt, const StepReport& r) {
    const auto fluxes = fluid.boundary_fluxes();
    const double mass = fluid.mass_balance();
    const double div = fluid.divergence_l2();
    if (!root_) return;
    const double t = fluid.time();
    probes_->write(fluid, t);
    std::vector<double> b{t};
    append_boundary_values(b, fluxes, fluid.dim());
    boundary_csv_->row(b);
    solver_csv_->row({static_cast<double>(step), t, dt, static_cast<double>(r.newton_iterations),
                      static_cast<double>(r.ksp_iterations), r.residual0, r.residual,
                      static_cast<double>(r.step_reductions), mass, div, r.assembly_seconds, r.solve_seconds});
  }

 private:
  bool root_;
  std::unique_ptr<FluidFieldWriter> xdmf_;
  std::unique_ptr<ProbeWriter> probes_;
  std::unique_ptr<CsvWriter> boundary_csv_, solver_csv_;
};

/// max |u^{n+1} − u^n| / max |u| over the nodes (steady-state monitor).
double relative_change(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double d = 0.0, m = 1e-300;
  for (std::size_t i = 0; i < a.size(); ++i) {
    d = std::max(d, (a[i] - b[i]).lpNorm<Eigen::Infinity>());
    m = std::max(m, b[i].lpNorm<Eigen::Infinity>());
  }
  return d / m;
}

void announce(const Case& c, const Mesh& mesh, const FluidSolver& fluid) {
  std::printf("fluid: %dD mesh %s, %zu nodes, %zu cells, %ld dofs, solver %s\n", mesh.dim(),
              c.string("mesh.file").c_str(), mesh.n_nodes(), mesh.n_cells(), fluid.n_dofs(),
              fluid.solver_description().c_str());
  const FluidProblem& pb = fluid.problem();
  if (pb.geometry == FlowGeometry::axisymmetric || pb.turbulence != Turbulence::none)
    std::printf("fluid: geometry %s, turbulence %s%s\n",
                pb.geometry == FlowGeometry::axisymmetric ? "axisymmetric (x the axis, y = r)" : "planar",
                to_string(pb.turbulence),
                pb.turbulence == Turbulence::uniform ? (", nu_T = " + pb.eddy_viscosity.text() + " m^2/s").c_str()
                                                     : "");
}

/// Steady runs with pseudo_growth > 1: the next pseudo-time step after one that took `r`.
/// An easy step (no reduction, ≤ 4 Newton iterations) lets it grow by `growth` up to `dt_max`;
/// a step that had to be split halves it per level of splitting.
double next_pseudo_step(double dt, const StepReport& r, double growth, double dt_max) {
  if (r.step_reductions > 0) return dt / std::pow(2.0, r.step_reductions);
  if (r.newton_iterations <= 4) return std::min(dt * growth, dt_max);
  return dt;
}

/// The k–ε closure of a fluid run (turbulence = "k_epsilon"): after each momentum step, k and
/// ε advance over the same step with the new velocity (segregated, docs/MODEL.md §1.3) and
/// the next momentum step sees their ν_T.
class KEpsilonClosure {
 public:
  KEpsilonClosure(const Case& c, const Mesh& mesh, FluidSolver& fluid)
      : settings_(read_k_epsilon_options(c, fluid.problem().geometry == FlowGeometry::axisymmetric)),
        ke_(mesh, settings_.options) {
    fluid.set_eddy_viscosity(ke_.nu_t());
  }
  /// Advance k, ε over the fluid's last step h; a linear solve that did not converge is a
  /// run failure naming the step and time.
  const KEpsilonReport& step(FluidSolver& fluid, double h, long step) {
    report_ = ke_.step(fluid.velocities(), h, settings_.picard_iterations);
    if (!report_.converged)
      throw RunError("step " + std::to_string(step) + ", t = " + std::to_string(fluid.time()) +
                     " s: the k-epsilon linear solves did not converge (" +
                     std::to_string(report_.ksp_iterations) + " iterations)");
    fluid.set_eddy_viscosity(ke_.nu_t());
    return report_;
  }
  /// Steady: k and ε changed by less than turbulence.steady_tolerance over the last step.
  bool steady() const {
    return std::max(report_.change_k, report_.change_epsilon) <= settings_.steady_tolerance;
  }
  const KEpsilon& model() const { return ke_; }
  const KEpsilonReport& report() const { return report_; }
  /// Checkpoints: the model's state (the report is made anew by the next step).
  void save_state(CheckpointWriter& ck, const std::string& prefix) const { ke_.save_state(ck, prefix); }
  /// The restored ν_T is also the fluid's (it is in the fluid's own checkpoint too).
  void restore_state(const CheckpointReader& ck, const std::string& prefix, FluidSolver& fluid) {
    ke_.restore_state(ck, prefix);
    fluid.set_eddy_viscosity(ke_.nu_t());
  }

 private:
  KEpsilonSettings settings_;
  KEpsilon ke_;
  KEpsilonReport report_;
};

/// A fluid run's checkpoints (docs/RESTART.md): on a restart, the checkpoint's state over the
/// solver built again; after each step, a checkpoint when one is due.
class FluidCheckpoints {
 public:
  /// ke: the k–ε closure of the run, or null.
  FluidCheckpoints(const Case& c, const RunContext& ctx, FluidSolver& fluid, KEpsilonClosure* ke)
      : c_(c), ctx_(ctx), ck_(restart_checkpoint(ctx)), schedule_(c, ctx.out_dir), ke_(ke) {
    if (!ck_) return;
    fluid.restore_state(*ck_, "fluid/");
    if (ke_) ke_->restore_state(*ck_, "k_epsilon/", fluid);
  }
  /// The checkpoint the run continues from, or null.
  const CheckpointReader* restart() const { return ck_.get(); }
  void after_step(FluidSolver& fluid, const FluidOutputs& out, const OutputClock& clock, long step, double dt_now,
                  bool last, PhaseTimers& timers) {
    if (!schedule_.due(step, last)) return;
    auto _ = timers.scope("checkpoint");
    CheckpointWriter w = begin_checkpoint(c_, ctx_, step, clock);
    fluid.save_state(w, "fluid/");
    if (ke_) ke_->save_state(w, "k_epsilon/");
    out.save_state(w);
    w.put("run/dt_now", dt_now);
    schedule_.write(w, step);
  }

 private:
  const Case& c_;
  const RunContext& ctx_;
  std::unique_ptr<CheckpointReader> ck_;
  CheckpointSchedule schedule_;
  KEpsilonClosure* ke_;
};

int run_fluid(const Case& c, const RunContext& ctx) {
  ensure_petsc_initialized();
  const bool root = mpi_rank() == 0;
  PhaseTimers timers;
  const std::optional<JetSettings> jet = jet_from_case(c);
  const Mesh mesh = [&] {
    auto _ = timers.scope("mesh");
    return load_mesh(fluid_mesh_source(c, jet, ctx.smoke));
  }();
  check_fluid_boundaries(c, mesh);
  FluidProblem problem = fluid_problem_from_case(c, mesh.dim());
  if (jet) apply_jet(*jet, problem);
  if (jet && root) std::printf("%s%s", describe(jet->exit).c_str(), describe_exit_profile(*jet).c_str());
  FluidSolver fluid(mesh, std::move(problem));
  set_initial_state(c, mesh, fluid);
  std::unique_ptr<KEpsilonClosure> ke;
  if (fluid.problem().turbulence == Turbulence::k_epsilon) ke = std::make_unique<KEpsilonClosure>(c, mesh, fluid);
  const KEpsilon* ke_model = ke ? &ke->model() : nullptr;
  FluidCheckpoints checkpoints(c, ctx, fluid, ke.get());  // restart, checkpoints: docs/RESTART.md
  const CheckpointReader* ck = checkpoints.restart();
  FluidOutputs out(c, ctx.out_dir, mesh, fluid, root, ck);
  const bool steady = c.string("time.scheme") == "steady";
  const double dt = c.real("time.dt"), tol = c.real("time.steady_tolerance");
  const double growth = steady ? c.real("time.pseudo_growth") : 1.0;
  const double dt_max = c.has("time.dt_max") ? c.real("time.dt_max") : std::numeric_limits<double>::infinity();
  double dt_now = ck ? ck->get<double>("run/dt_now") : dt;
  double t_end = c.real("time.end");
  if (ctx.smoke) t_end = std::min(t_end, 5 * dt);
  if (root) announce(c, mesh, fluid);
  Progress progress(t_end, log_every(c, ctx), ctx.quiet || !root);
  OutputClock clock = output_clock(c, ck);
  if (!ck) {
    auto _ = timers.scope("output");
    clock.due(0.0);
    out.fields(fluid, ke_model);
  }
  long step = first_step(ck) - 1;
  while (fluid.time() < t_end - 1e-9 * dt) {
    const double h = std::min(dt_now, t_end - fluid.time());
    const std::vector<Vec3> u_prev = steady ? fluid.velocities() : std::vector<Vec3>{};
    StepReport r;
    {
      auto _ = timers.scope("fluid step");
      r = fluid.step(h);
    }
    ++step;
    if (growth > 1.0) dt_now = next_pseudo_step(dt_now, r, growth, dt_max);
    if (ke) {
      auto _ = timers.scope("k-epsilon");
      ke->step(fluid, h, step);
    }
    {
      auto _ = timers.scope("diagnostics");
      out.step(fluid, step, h, r);
    }
    const double change = steady ? relative_change(fluid.velocities(), u_prev) : 0.0;
    const bool done = steady && change <= tol && (!ke || ke->steady());
    if (clock.due(fluid.time()) || done) {
      auto _ = timers.scope("output");
      out.fields(fluid, ke_model);
    }
    std::vector<std::pair<std::string, double>> counters{{"newton", r.newton_iterations}, {"ksp", r.ksp_iterations}};
    if (steady) counters.push_back({"change", change});
    if (ke) {
      counters.push_back({"ke_ksp", ke->report().ksp_iterations});
      counters.push_back({"dk", std::max(ke->report().change_k, ke->report().change_epsilon)});
      counters.push_back({"bounded", ke->report().n_bounded_k + ke->report().n_bounded_epsilon});
    }
    progress.update(step, fluid.time(), h, counters);
    checkpoints.after_step(fluid, out, clock, step, dt_now, done || fluid.time() >= t_end - 1e-9 * dt, timers);
    if (done) break;
  }
  progress.finish(step, fluid.time());
  const double mass = fluid.mass_balance();  // collective
  if (root) {
    std::printf("%s", timers.table(progress.elapsed()).c_str());
    std::printf("fluid: %ld steps, %ld assemblies (%.3f s), mass balance %.3e\n", step, fluid.n_assemblies(),
                fluid.assembly_seconds(), mass);
  }
  if (jet && root && c.boolean("output.jet_field")) export_jet_field(ctx.out_dir, mesh, fluid, *jet, ke_model);
  return 0;
}

}  // namespace

void register_fluid_case() {
  add_case_runner("fluid", {"fluid only: stabilised P1-P1 Navier-Stokes on a gmsh mesh (no grains)",
                            declare_fluid_case, check_fluid_case, run_fluid, "plot_run.py", {}, {}});
}

}  // namespace sortflow::cases
