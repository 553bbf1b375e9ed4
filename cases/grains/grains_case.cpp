#include "cases/grains/grains_case.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include <omp.h>

#include "cases/common/obstacle_writer.h"
#include "cases/common/run_output.h"
#include "contact_nscd/grain_scene.h"
#include "contact_nscd/grain_system.h"
#include "contact_nscd/nscd_keys.h"
#include "core/case_mesh.h"
#include "core/input_error.h"
#include "core/mesh.h"
#include "core/output.h"
#include "core/progress.h"
#include "core/runner.h"
#include "coupling/coupling_keys.h"

namespace sortflow::cases {

using namespace nscd;

namespace {

/// The whole grain scene, clusters included.
SceneOptions scene_options() {
  SceneOptions o;
  o.clusters = true;
  return o;
}

void declare_grains(CaseSchema& s) {
  s.add("grains.dim").integer().range(2, 3).def_int(3).doc("dimension (2: disks, 3: spheres)");
  s.add("grains.gravity").reals().lengths({2, 3}).def("[0.0, -9.81, 0.0]").unit("m/s^2").doc("gravity");
  declare_mesh_keys(s, false);
  declare_grain_scene(s, scene_options());
  s.add("time.dt").real().positive().def(1e-3).unit("s").doc("time step (grain sub-steps inside)");
  s.add("time.end").real().positive().def(1.0).unit("s").doc("end time");
  declare_nscd_keys(s, "nscd.", NscdKeyDefaults::dry());
  s.add("output.grains").boolean().def_bool(true).doc("write grains.xdmf");
  s.add("output.obstacles").boolean().def_bool(true).doc(
      "write obstacles.xdmf (mesh triangles, plates, walls, cylinders where their drivers moved them)");
  s.add("output.contacts").boolean().def_bool(false).doc("write contacts.csv (the contact network)");
  coupling::declare_one_way_keys(s);  // grains in a given air field (the sorter's jets)
}

void check_grains(const Case& c) {
  const int dim = static_cast<int>(c.integer("grains.dim"));
  const std::optional<Mesh> mesh = optional_case_mesh(c, false);
  if (mesh && mesh->dim() != dim)
    c.fail("grains.dim", "is " + std::to_string(dim) + " but the mesh is " + std::to_string(mesh->dim()) + "D");
  if (c.children("obstacles").empty() && c.children("fill").empty())
    c.fail("fill", "a grains case needs [fill.<name>] tables (and usually [obstacles.<name>])");
  check_grain_scene(c, mesh ? &*mesh : nullptr, dim, scene_options());
  coupling::one_way_field_from_case(c, dim);
}

NscdSettings nscd_settings(const Case& c) { return read_nscd_keys(c, "nscd.", true); }

/// Per-step scalars of the grains (heights along -gravity).
struct GrainStats {
  Vec3 v_mean = Vec3::Zero();
  double v_max = 0, kinetic = 0, low = 0, high = 0;
};

/// The lowest and highest points along `up` of the member spheres (clusters' real extent,
/// not their bounding spheres).
void member_extent(const GrainSystem& sys, const Vec3& up, GrainStats& s) {
  std::vector<Vec3> x;
  std::vector<double> r;
  std::vector<Index> body;
  sys.member_spheres(x, r, body);
  s.low = 1e300;
  s.high = -1e300;
  for (std::size_t k = 0; k < x.size(); ++k) {
    s.low = std::min(s.low, x[k].dot(up) - r[k]);
    s.high = std::max(s.high, x[k].dot(up) + r[k]);
  }
}

GrainStats grain_stats(const GrainSystem& sys, const Vec3& gravity) {
  const Grains& g = sys.grains();
  GrainStats s;
  const Vec3 up = gravity.norm() > 0 ? Vec3(-gravity.normalized()) : Vec3(0, 1, 0);
  const Index n = g.size();
  if (n == 0) return s;
  s.low = 1e300;
  s.high = -1e300;
  for (Index i = 0; i < n; ++i) {
    s.v_mean += g.v[i] / n;
    s.v_max = std::max(s.v_max, g.v[i].norm());
    s.low = std::min(s.low, g.x[i].dot(up) - g.radius[i]);
    s.high = std::max(s.high, g.x[i].dot(up) + g.radius[i]);
  }
  if (sys.has_clusters()) member_extent(sys, up, s);
  s.kinetic = g.kinetic_energy();
  return s;
}

class GrainOutputs {
 public:
  /// ck: a restart's checkpoint (the files continued), or null.
  GrainOutputs(const Case& c, const RunContext& ctx, const GrainSystem& sys, const CheckpointReader* ck)
      : dim_(sys.dim()) {
    if (c.boolean("output.grains")) grains_ = std::make_unique<GrainFieldWriter>(ctx.out_dir, ck, "out/grains/");
    // obstacles.xdmf, continued by a restart (a checkpoint written before the writer had a state
    // leaves the first run's file as it was)
    if (c.boolean("output.obstacles") && !obstacle_surface(sys.obstacles(), 0.0).triangles.empty()) {
      if (!ck)
        obstacles_ = std::make_unique<ObstacleSurfaceWriter>(ctx.out_dir);
      else if (ObstacleSurfaceWriter::saved_in(*ck, "out/obstacles/"))
        obstacles_ = std::make_unique<ObstacleSurfaceWriter>(ctx.out_dir, *ck, "out/obstacles/");
    }
    if (c.boolean("output.contacts"))
      contacts_ = csv_writer(
          ctx.out_dir / "contacts.csv",
          std::vector<std::string>{"t", "id_a", "id_b", "group", "x", "y", "z", "nx", "ny", "nz", "normal_force", "fx",
                                   "fy", "fz"}, ck, "out/contacts/");
    std::vector<std::string> cols{"step", "t", "n_grains", "rows", "contacts", "substeps", "pops", "pops_per_contact",
                                  "max_interpenetration", "splits", "warnings", "rebuilds", "kinetic_energy", "v_max",
                                  "v_mean_x", "v_mean_y", "v_mean_z", "lowest", "highest"};
    for (const auto& f : obstacle_force_columns(sys)) cols.push_back(f);
    csv_ = csv_writer(ctx.out_dir / "grains.csv", cols, ck, "out/csv/");
  }

  void save_state(CheckpointWriter& ck) const {
    if (grains_) grains_->save_state(ck, "out/grains/");
    if (obstacles_) obstacles_->save_state(ck, "out/obstacles/");
    if (contacts_) contacts_->save_state(ck, "out/contacts/");
    csv_->save_state(ck, "out/csv/");
  }

  void fields(const GrainSystem& sys, double t) {
    if (grains_) grains_->write(sys, t);
    if (obstacles_) obstacles_->write(sys.obstacles(), t);
    if (contacts_)
      for (const ContactRecord& rec : sys.contact_network())
        contacts_->row({t, double(rec.id_a), double(rec.id_b), double(rec.group), rec.point.x(), rec.point.y(),
                        rec.point.z(), rec.normal.x(), rec.normal.y(), rec.normal.z(), rec.normal_force, rec.force.x(),
                        rec.force.y(), rec.force.z()});
  }

  void step(long step, double t, const StepDiagnostics& d, const GrainStats& s) {
    std::vector<double> row{double(step),       t,
                            double(d.n_grains), double(d.n_candidates),
                            double(d.n_contacts), double(d.n_substeps),
                            double(d.pops),     d.pops_per_contact,
                            d.max_interpenetration, double(d.n_splits),
                            double(d.n_warnings), double(d.n_rebuilds),
                            s.kinetic,          s.v_max,
                            s.v_mean.x(),       s.v_mean.y(),
                            s.v_mean.z(),       s.low,
                            s.high};
    append_obstacle_forces(row, d, dim_);
    csv_->row(row);
  }

 private:
  int dim_;
  std::unique_ptr<GrainFieldWriter> grains_;
  std::unique_ptr<ObstacleSurfaceWriter> obstacles_;
  std::unique_ptr<CsvWriter> contacts_;
  std::unique_ptr<CsvWriter> csv_;
};

/// The banner: the scene's size and how the contact solve runs.
void announce(GrainSystem& sys, double dt, long n_steps) {
  const NscdSettings& ns = sys.settings();
  const int threads = ns.n_threads > 0 ? ns.n_threads : omp_get_max_threads();
  const int regions = region_count(ns, threads);
  std::string solve = "serial";
  if (ns.min_rows_parallel != std::numeric_limits<Index>::max() && regions >= 2)
    solve = std::to_string(regions) + " regions from " + std::to_string(ns.min_rows_parallel) + " rows";
  std::printf("grains: %dD, %d grains, %d materials, %d obstacle groups, dt %.2e s, %ld steps, solver %s (%s), "
              "%d thread(s)\n",
              sys.dim(), sys.grains().size(), sys.laws().n_materials(), sys.obstacles().n_groups(), dt, n_steps,
              ns.solver.c_str(), solve.c_str(), threads);
  for (const auto& shape : sys.shapes()) std::printf("  %s\n", describe(shape).c_str());
  if (sys.has_clusters() && ns.overlap_correction == "position")
    std::printf("  clusters: the overlap correction acts at the velocity level (position mode is for spheres)\n");
}

/// Gravity as the only external force of the step.
void apply_gravity(Grains& g, const Vec3& gravity) {
  for (Index i = 0; i < g.size(); ++i) {
    g.force[i] = g.mass[i] * gravity;
    g.torque[i].setZero();
  }
}

int run_grains(const Case& c, const RunContext& ctx) {
  PhaseTimers timers;
  std::optional<Mesh> mesh;
  {
    auto _ = timers.scope("mesh");
    mesh = optional_case_mesh(c, ctx.smoke);
  }
  GrainSystem sys(static_cast<int>(c.integer("grains.dim")), nscd_settings(c));
  {
    auto _ = timers.scope("initial grains");
    build_grain_scene(c, mesh ? &*mesh : nullptr, scene_options(), sys);
  }
  // ---- restart (docs/RESTART.md): the state of the checkpoint over the scene built again
  const std::unique_ptr<CheckpointReader> ck = restart_checkpoint(ctx);
  if (ck) sys.restore_state(*ck, "sys/");
  // ----
  if (!ck) warn_start_placement(sys);
  const Vec3 gravity = vec3(c.reals("grains.gravity"));
  const std::unique_ptr<coupling::OneWayRun> one_way = coupling::one_way_from_case(c, sys, gravity);
  const double dt = c.real("time.dt");
  long n_steps = static_cast<long>(std::llround(c.real("time.end") / dt));
  if (ctx.smoke) n_steps = std::min(n_steps, 250L);
  announce(sys, dt, n_steps);
  if (one_way) std::printf("  %s\n", describe(*one_way, c).c_str());
  GrainOutputs out(c, ctx, sys, ck.get());
  OutputClock clock = output_clock(c, ck.get());
  CheckpointSchedule checkpoints(c, ctx.out_dir);
  Progress progress(n_steps * dt, log_every(c, ctx), ctx.quiet);
  if (!ck) {
    auto _ = timers.scope("output");
    clock.due(0.0);
    out.fields(sys, 0.0);
  }
  long warnings = ck ? ck->get<long>("run/warnings") : 0;
  GrainStats stats = ck ? grain_stats(sys, gravity) : GrainStats{};
  for (long step = first_step(ck.get()); step <= n_steps; ++step) {
    if (!one_way) apply_gravity(sys.grains(), gravity);
    {
      auto _ = timers.scope("nscd step");
      if (one_way) one_way->coupling.step(dt);  // drag, gravity and buoyancy, then the NSCD step
      else sys.step(dt);
    }
    const double t = step * dt;
    const StepDiagnostics& d = sys.diagnostics();
    warnings += report_contact_warnings(d, step, t);
    {
      auto _ = timers.scope("diagnostics");
      stats = grain_stats(sys, gravity);
      out.step(step, t, d, stats);
    }
    if (clock.due(t)) {
      auto _ = timers.scope("output");
      out.fields(sys, t);
    }
    progress.update(step, t, dt,
                    {{"contacts", double(d.n_contacts)}, {"sub", double(d.n_substeps)},
                     {"pops/c", d.pops_per_contact}, {"v_max", stats.v_max}});
    if (checkpoints.due(step, step == n_steps)) {  // checkpoint (docs/RESTART.md)
      auto _ = timers.scope("checkpoint");
      CheckpointWriter w = begin_checkpoint(c, ctx, step, clock);
      sys.save_state(w, "sys/");
      out.save_state(w);
      w.put("run/warnings", warnings);
      checkpoints.write(w, step);
    }
  }
  progress.finish(n_steps, n_steps * dt);
  std::printf("%s", timers.table(progress.elapsed()).c_str());
  std::printf(
      "grains: %d grains, t = %.4g s, mean velocity (%.4g, %.4g, %.4g) m/s, v_max %.3g m/s, "
      "kinetic energy %.3e J, lowest / highest point %.4g / %.4g m, %ld contact warnings\n",
      sys.grains().size(), n_steps * dt, stats.v_mean.x(), stats.v_mean.y(), stats.v_mean.z(), stats.v_max,
      stats.kinetic, stats.low, stats.high, warnings);
  return 0;
}

}  // namespace

void register_grains_case() {
  add_case_runner("grains", {"dry grains and obstacles (NSCD, no fluid): piles, belts, vibrating plates (docs/MODEL.md 2)",
                            declare_grains, check_grains, run_grains, "plot_run.py", {}, {}});
}

}  // namespace sortflow::cases
