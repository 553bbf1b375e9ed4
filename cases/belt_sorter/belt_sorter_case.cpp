#include "cases/belt_sorter/belt_sorter_case.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include "cases/belt_sorter/belt_machine.h"
#include "cases/belt_sorter/mass_flow_feed.h"
#include "cases/belt_sorter/sorter_sinks.h"
#include "cases/belt_sorter/sorting.h"
#include "cases/belt_sorter/transport_metrics.h"
#include "cases/belt_sorter/vibrating_feed.h"
#include "cases/common/obstacle_writer.h"
#include "cases/common/run_output.h"
#include "contact_nscd/grain_scene.h"
#include "contact_nscd/nscd_keys.h"
#include "contact_nscd/shape_keys.h"
#include "core/input_error.h"
#include "core/output.h"
#include "core/progress.h"
#include "core/runner.h"

namespace sortflow::belt_sorter {

using nscd::GrainSystem;

namespace {

/// The scene the sorter reads: materials, laws, shapes and extra obstacles; no fills (the feed
/// makes the grains).
nscd::SceneOptions scene_options() {
  nscd::SceneOptions o;
  o.fills = false;
  o.clusters = true;
  return o;
}

void declare_sorter(CaseSchema& s) {
  s.add("grains.gravity")
      .reals()
      .lengths({3})
      .def("[0.0, 0.0, -9.81]")
      .unit("m/s^2")
      .doc("gravity (x along the belt, y across, z up)");
  nscd::declare_grain_scene(s, scene_options());
  declare_machine_keys(s);
  declare_feed_keys(s);
  declare_vibrating_feed_keys(s);
  declare_metrics_keys(s);
  declare_sorting_keys(s);  // the camera, the valve bar, the ejection (sorting.h)
  s.add("time.dt").real().positive().def(1e-3).unit("s").doc("time step (grain sub-steps inside)");
  s.add("time.end").real().positive().def(4.0).unit("s").doc("end time");
  nscd::declare_nscd_keys(s, "nscd.", nscd::NscdKeyDefaults::dry());
  s.add("output.grains")
      .boolean()
      .def_bool(true)
      .doc("write grains.xdmf (members.xdmf for clusters)");
  s.add("output.tracks")
      .boolean()
      .def_bool(true)
      .doc("write tracks.csv (every grain every output.interval)");
}

bool vibrating(const Case& c) {
  return c.string("feed.kind") == "vibrating";
}

/// The machine, its region reaching the feed's top (and the feeder's back end).
BeltMachine sorter_machine(const Case& c) {
  if (!vibrating(c)) return read_machine(c, read_inlet(c).hi.z());
  BeltMachine m = read_machine(c, feeder_top(c));
  m.back_x = feeder_back(c);
  return m;
}

/// The inlet box lies above the slide and the belt and between the side walls (the feed places
/// whole grains inside it, so their lowest points are at least inlet_lo.z).
void check_inlet(const Case& c, const BeltMachine& m) {
  const Vec3 lo = nscd::vec3(c.reals("feed.inlet_lo")), hi = nscd::vec3(c.reals("feed.inlet_hi"));
  for (int d = 0; d < 3; ++d)
    if (!(hi[d] > lo[d])) c.fail("feed.inlet_hi", "must exceed feed.inlet_lo in every component");
  if (lo.y() < -0.5 * m.width || hi.y() > 0.5 * m.width)
    c.fail("feed.inlet_lo", "puts the inlet outside the belt's width (|y| <= belt.width / 2)");
  if (lo.x() < m.slide_top_x() || hi.x() > m.length)
    c.fail(
        "feed.inlet_lo",
        "puts the inlet outside the machine along x (from the slide's upper end to the head end)");
  // The slide rises towards -x: its highest point under the inlet is at the inlet's smallest x on
  // it.
  const double x = std::max(lo.x(), m.slide_top_x());
  const double floor = std::max(0.0, m.slide_surface(x));
  if (lo.z() <= floor)
    c.fail("feed.inlet_lo", "puts the inlet below the slide's surface (" + std::to_string(floor) +
                                " m at x = " + std::to_string(x) + " m)");
}

void check_sorter(const Case& c) {
  const nscd::SceneOptions opt = scene_options();
  nscd::check_grain_scene(c, nullptr, 3, opt);
  check_feed(c, nscd::read_shapes(c));
  const BeltMachine m = sorter_machine(c);
  if (vibrating(c))
    read_feeder(c, m);
  else
    check_inlet(c, m);
  read_metrics(c, m);
  read_sorting(c, m);  // the camera, the valve bar, the ejection
}

/// Gravity as the only external force of the step.
void apply_gravity(nscd::Grains& g, const Vec3& gravity) {
  for (Index i = 0; i < g.size(); ++i) {
    g.force[i] = g.mass[i] * gravity;
    g.torque[i].setZero();
  }
}

/// A run of the sorter: the system, the machine, the feed, the sinks, the metrics and outputs.
///
/// Checkpoints (docs/RESTART.md) keep the state of the transport apart from that of the output
/// files: "sys/" (the GrainSystem), "feed/", "sinks/", "metrics/", "run/" (step, output clock,
/// warnings, wall time) and, with a valve bar, "sorting/" (the camera's detections, the live
/// valve timeline) are the simulation; "out/..." are the sizes of the files written so far,
/// which a restart cuts back to and appends to. (The obstacle drivers are functions of time,
/// built again from the case: the system's time, in "sys/", places them.)
class SorterRun {
 public:
  /// restart: the checkpoint a restart continues (null: a new run).
  SorterRun(const Case& c, const RunContext& ctx, std::unique_ptr<CheckpointReader> restart)
      : c_(c),
        ctx_(ctx),
        ck_(std::move(restart)),
        sys_(3, nscd::read_nscd_keys(c, "nscd.", true)),
        machine_(sorter_machine(c)),
        batch_(vibrating(c)),
        feed_(build(c, sys_, machine_)),
        sinks_(ctx.out_dir, machine_, ck_.get(), "out/"),
        metrics_(ctx.out_dir, machine_, read_metrics(c, machine_), ck_.get(), "out/"),
        clock_(cases::output_clock(c, ck_.get())) {
    if (ck_) restore_state(*ck_);
    const CheckpointReader* ck = ck_.get();
    if (auto spec = read_sorting(c, machine_))
      sorting_ = std::make_unique<Sorting>(ctx.out_dir, machine_, std::move(*spec), sys_,
                                           nscd::vec3(c.reals("grains.gravity")));
    if (ck_ && sorting_) sorting_->restore_state(*ck_, "sorting/");
    if (c.boolean("output.grains"))
      grains_ = std::make_unique<cases::GrainFieldWriter>(ctx.out_dir, ck, "out/grains/");
    // the surfaces where the drivers have them at each output (the feeder, the container)
    obstacles_ =
        ck ? std::make_unique<cases::ObstacleSurfaceWriter>(ctx.out_dir, *ck, "out/obstacles/")
           : std::make_unique<cases::ObstacleSurfaceWriter>(ctx.out_dir);
    if (c.boolean("output.tracks"))
      tracks_ = cases::csv_writer(ctx.out_dir / "tracks.csv",
                                  std::vector<std::string>{"t", "id", "class", "x", "y", "z"}, ck,
                                  "out/tracks/");
    write_machine_vtk(sys_.obstacles(), (ctx.out_dir / "machine.vtk").string());
    std::ofstream classes(ctx.out_dir / "classes.csv");
    classes << "class,name,mass_fraction\n";
    for (std::size_t k = 0; k < feed_.classes().size(); ++k)
      classes << k << "," << feed_.classes()[k].name << "," << feed_.classes()[k].fraction << "\n";
  }
  int run();

 private:
  static MassFlowFeed build(const Case& c, GrainSystem& sys, const BeltMachine& m) {
    for (auto& shape : nscd::read_shapes(c)) sys.add_shape(std::move(shape));
    nscd::add_scene_materials(c, scene_options(), sys.laws());
    nscd::add_contact_laws(c, sys.laws());
    nscd::add_obstacles(c, nullptr, sys);
    build_machine(m, sys);
    if (!vibrating(c)) return read_feed(c, sys, read_inlet(c));
    const FeederGeometry f = read_feeder(c, m);
    build_feeder(f, sys);
    return read_feed(c, sys, batch_inlet(c, f));
  }
  int class_of(Index id) const { return feed_.class_of(id); }
  LedgerCounts fed() const { return {feed_.fed_count(), feed_.fed_mass()}; }
  void restore_state(const CheckpointReader& ck);
  /// The checkpoint of step `step`; `output_done`: the output clock wrote this step's outputs.
  void checkpoint(CheckpointSchedule& schedule, long step, bool output_done, long warnings,
                  double wall);
  /// The wall time (s) of the run's parts before the restart.
  double wall_before() const { return ck_ ? ck_->get<double>("run/wall") : 0.0; }
  void output(double t);
  void announce(long n_steps, double dt) const;
  void write_metrics(double t_end, double wall);

  const Case& c_;
  const RunContext& ctx_;
  std::unique_ptr<CheckpointReader> ck_;  ///< the checkpoint continued, or null
  GrainSystem sys_;
  BeltMachine machine_;
  bool batch_;  ///< the vibrating feed: the whole batch at the first step
  MassFlowFeed feed_;
  SorterSinks sinks_;
  TransportMetrics metrics_;
  OutputClock clock_;
  std::unique_ptr<Sorting> sorting_;  ///< valves.count > 0: detection, valves, sorting metrics
  std::unique_ptr<cases::GrainFieldWriter> grains_;
  std::unique_ptr<cases::ObstacleSurfaceWriter> obstacles_;
  std::unique_ptr<CsvWriter> tracks_;
  PhaseTimers timers_;
};

void SorterRun::restore_state(const CheckpointReader& ck) {
  sys_.restore_state(ck, "sys/");
  feed_.restore_state(ck, "feed/");
  sinks_.restore_state(ck, "sinks/");
  metrics_.restore_state(ck, "metrics/");
}

void SorterRun::checkpoint(CheckpointSchedule& schedule, long step, bool output_done,
                           long warnings, double wall) {
  auto _ = timers_.scope("checkpoint");
  CheckpointWriter w = cases::begin_checkpoint(c_, ctx_, step, clock_);
  sys_.save_state(w, "sys/");
  feed_.save_state(w, "feed/");
  sinks_.save_state(w, "sinks/", "out/");
  metrics_.save_state(w, "metrics/", "out/");
  if (sorting_) sorting_->save_state(w, "sorting/");
  w.put("run/warnings", warnings);
  w.put("run/wall", wall);
  w.put("run/output_done", output_done);
  if (grains_) grains_->save_state(w, "out/grains/");
  obstacles_->save_state(w, "out/obstacles/");
  if (tracks_) tracks_->save_state(w, "out/tracks/");
  schedule.write(w, step);
}

void SorterRun::output(double t) {
  auto _ = timers_.scope("output");
  sinks_.check(sys_, t, fed());
  if (grains_) grains_->write(sys_, t);
  obstacles_->write(sys_.obstacles(), t);
  if (!tracks_) return;
  const nscd::Grains& g = sys_.grains();
  for (Index i = 0; i < g.size(); ++i)
    tracks_->row(
        {t, double(g.id[i]), double(class_of(g.id[i])), g.x[i].x(), g.x[i].y(), g.x[i].z()});
}

void SorterRun::announce(long n_steps, double dt) const {
  char feed[96];
  if (batch_)
    std::snprintf(feed, sizeof feed, "a batch of %.4g g on a vibrating feeder",
                  c_.real("container.batch_mass"));
  else
    std::snprintf(feed, sizeof feed, "%.4g g/s", c_.real("feed.rate"));
  std::printf(
      "belt_sorter: belt %.3g x %.3g m at %.3g m/s, splitter %.3g m after the head end at %.3g m, "
      "feed %s of %zu classes, dt %.2e s, %ld steps\n",
      machine_.length, machine_.width, machine_.speed, machine_.splitter_distance,
      machine_.splitter_height, feed, feed_.classes().size(), dt, n_steps);
  for (const auto& shape : sys_.shapes()) std::printf("  %s\n", nscd::describe(shape).c_str());
}

void SorterRun::write_metrics(double t_end, double wall) {
  auto values = metrics_.finish(t_end);
  const double t_feed = std::min(t_end, c_.real("feed.t_end")) - c_.real("feed.t_start");
  const double set = batch_ ? 1e-3 * c_.real("container.batch_mass")
                            : 1e-3 * c_.real("feed.rate") * std::max(t_feed, 0.0);
  values.insert(values.begin(), {{"fed_n", double(feed_.fed_count())},
                                 {"fed_g", 1e3 * feed_.fed_mass()},
                                 {"feed_rate_error", set > 0 ? feed_.fed_mass() / set - 1 : 0.0},
                                 {"accept_n", double(sinks_.accept().n)},
                                 {"accept_g", 1e3 * sinks_.accept().mass},
                                 {"reject_n", double(sinks_.reject().n)},
                                 {"reject_g", 1e3 * sinks_.reject().mass},
                                 {"missing_n", double(sinks_.missing().n)},
                                 {"missing_g", 1e3 * sinks_.missing().mass},
                                 {"machine_n", double(sys_.grains().size())}});
  if (sorting_) {
    const auto sorted = sorting_->finish();
    values.insert(values.end(), sorted.begin(), sorted.end());
  }
  values.push_back({"run_wall_s", wall});
  std::ofstream m(ctx_.out_dir / "metrics.csv");
  m.precision(10);
  m << "key,value\n";
  for (const auto& [k, v] : values) m << k << "," << v << "\n";
  std::printf(
      "belt_sorter: fed %ld grains, %.4g g (%+.2f %% of the set rate); accept %ld (%.4g g), reject "
      "%ld "
      "(%.4g g), missing %ld (%.4g g), in the machine %d\n",
      feed_.fed_count(), 1e3 * feed_.fed_mass(), 100 * values[2].second, sinks_.accept().n,
      1e3 * sinks_.accept().mass, sinks_.reject().n, 1e3 * sinks_.reject().mass, sinks_.missing().n,
      1e3 * sinks_.missing().mass, sys_.grains().size());
  for (const auto& [k, v] : values)
    if (k == "stream_n" || k == "stream_vx_mean" || k == "mass_flow_mean_g_s" ||
        k == "lateral_std_m")
      std::printf("  %s = %.4g\n", k.c_str(), v);
}

/// The run's number of steps (--smoke: at most 0.5 s).
long step_count(const Case& c, const RunContext& ctx) {
  const double t_end = ctx.smoke ? std::min(0.5, c.real("time.end")) : c.real("time.end");
  return static_cast<long>(std::llround(t_end / c.real("time.dt")));
}

int SorterRun::run() {
  const Vec3 gravity = nscd::vec3(c_.reals("grains.gravity"));
  const double dt = c_.real("time.dt");
  const long n_steps = step_count(c_, ctx_);
  const long first = cases::first_step(ck_.get());
  announce(n_steps, dt);
  Progress progress(n_steps * dt, cases::log_every(c_, ctx_), ctx_.quiet);
  CheckpointSchedule checkpoints(c_, ctx_.out_dir);
  if (!ck_) {
    clock_.due(0.0);
    output(0.0);
  }
  long warnings = ck_ ? ck_->get<long>("run/warnings") : 0;
  const auto cls = [this](Index id) { return class_of(id); };
  for (long step = first; step <= n_steps; ++step) {
    const double t0 = (step - 1) * dt, t = step * dt;
    {
      auto _ = timers_.scope("feed");
      if (!batch_ || step == 1) feed_.feed(sys_, batch_ ? 1.0 : t0);
    }
    const bool jets = sorting_ && sorting_->physical();
    if (!jets) apply_gravity(sys_.grains(), gravity);
    {
      auto _ = timers_.scope("nscd step");
      if (jets)
        sorting_->step(t0, dt);  // the jets' drag, gravity and buoyancy, then the NSCD step
      else
        sys_.step(dt);
    }
    warnings += cases::report_contact_warnings(sys_.diagnostics(), step, t);
    {
      auto _ = timers_.scope("metrics and sinks");
      metrics_.observe(sys_, t, cls);
      if (sorting_) sorting_->observe(sys_, t, cls);  // before the sinks remove grains
      sinks_.apply(sys_, t, cls);
    }
    const bool due = clock_.due(t);
    if (due) output(t);
    progress.update(step, t, dt,
                    {{"in machine", double(sys_.grains().size())},
                     {"fed", double(feed_.fed_count())},
                     {"binned", double(sinks_.accept().n + sinks_.reject().n)},
                     {"missing", double(sinks_.missing().n)}});
    // The checkpoint comes before the last step's extra output (written even when the clock is
    // not due): a restart that extends the run (a later time.end) then continues the files as
    // the longer run writes them, without that output.
    if (checkpoints.due(step, step == n_steps))
      checkpoint(checkpoints, step, due, warnings, wall_before() + progress.elapsed());
    if (step == n_steps && !due) output(t);
  }
  // A restart from the last step's checkpoint with the same end: only its extra output is left.
  if (ck_ && first == n_steps + 1 && !ck_->get<bool>("run/output_done")) output(n_steps * dt);
  progress.finish(n_steps, n_steps * dt);
  std::printf("%s", timers_.table(progress.elapsed()).c_str());
  write_metrics(n_steps * dt, wall_before() + progress.elapsed());
  std::printf(
      "belt_sorter: %ld contact warnings; output in %s (grains.xdmf, obstacles.xdmf, machine.vtk, "
      "stream.csv, bins.csv, metrics.csv, ...); plots: sortflow post %s\n",
      warnings, ctx_.out_dir.c_str(), ctx_.out_dir.c_str());
  return 0;
}

int run_sorter(const Case& c, const RunContext& ctx) {
  std::unique_ptr<CheckpointReader> ck = cases::restart_checkpoint(ctx);
  // before any output file is opened (a restart cuts them back to the checkpoint)
  if (ck && cases::first_step(ck.get()) > step_count(c, ctx) + 1)
    c.fail("time.end", "ends the run before the checkpoint's time (" +
                           std::to_string(ck->get<long>("run/step") * c.real("time.dt")) +
                           " s): a restart may only extend it");
  SorterRun run(c, ctx, std::move(ck));
  return run.run();
}

}  // namespace

void register_belt_sorter_case() {
  add_case_runner(
      "belt_sorter",
      {"optical belt sorter transport: feed, slide, conveyor belt, flight, splitter and bins "
       "(docs/CASES.md belt_sorter)",
       declare_sorter,
       check_sorter,
       run_sorter,
       "plot_belt_sorter.py",
       {},
       // a restart may change only restart_free_keys() (time.end, the output pacing): the whole
       // transport is in the checkpoint, so every other key is physics
       {}});
}

}  // namespace sortflow::belt_sorter
