// The sorter's camera, prediction models, valve bar, geometric ejection and sorting counts on
// hand-made trajectories with answers in closed form.
//
// The trajectories are uniform in x and y (ballistic flight without air: gravity acts along z
// only), sampled at step ends. Every crossing is a linear interpolation of such a motion, so
// predicted and true crossings agree to the rounding of a handful of operations on numbers of
// order 0.1-1 (~1e-16); the tolerances below (1e-12 s, 1e-12 m) leave four orders of margin
// for that rounding and would still catch an error of one step (1e-3 s) or one grain size.
#include <catch2/catch.hpp>

#include <cmath>

#include "cases/belt_sorter/detection.h"
#include "cases/belt_sorter/ejection.h"
#include "cases/belt_sorter/physical_ejection.h"
#include "cases/belt_sorter/prediction.h"
#include "cases/belt_sorter/sorting.h"
#include "cases/belt_sorter/sorting_metrics.h"
#include "cases/belt_sorter/valve_bar.h"

using namespace sortflow;
using namespace sortflow::belt_sorter;

namespace {

// The machine: belt L = 0.4 m at V = 1.3 m/s, 0.16 m wide; camera at the belt end; valve bar of
// 16 valves (pitch 10 mm) D = 0.05 m after it; zones 8 mm long, one pitch wide.
SortingSpec spec_16() {
  SortingSpec s;
  s.class_names = {"good", "bad"};
  s.detection.offset = 0;
  s.detection.tracking_window = 0.03;
  s.detection.bar_distance = 0.05;
  s.detection.zone_half_length = 0.004;
  s.detection.reject = {false, true};
  s.bar.count = 16;
  s.bar.distance = 0.05;
  s.bar.width = 0.16;
  s.bar.delay = 0.002;
  s.bar.min_duration = 0.0025;
  s.bar.margin_along = 0.002;
  s.bar.margin_across = 0.001;
  s.ejection.zone_length = 0.008;
  s.ejection.zone_width = 0;
  return s;
}

// A grain of class `cls` moving uniformly at (vx, vy) from x = 0.35 m at t = 0 through the
// camera and the bar, sampled every dt = 1e-3 s, extents 6 mm x 6 mm.
void fly(Detector& det, Index id, int cls, double y0, double vx, double vy, double t_start = 0) {
  const double dt = 1e-3;
  for (int k = 1; k <= 200; ++k) {
    const double t0 = t_start + (k - 1) * dt, t1 = t_start + k * dt;
    const Vec3 p0(0.35 + vx * (k - 1) * dt, y0 + vy * (k - 1) * dt, 0.003);
    const Vec3 p1(0.35 + vx * k * dt, y0 + vy * k * dt, 0.003);
    det.observe_grain(id, cls, t0, p0, t1, p1, Vec3(vx, vy, 0), [] {
      return std::pair<double, double>{0.006, 0.006};
    });
  }
}

}  // namespace

TEST_CASE("line-scan window hits a grain at belt speed with no cross motion exactly",
          "[belt_sorter][sorting]") {
  BeltMachine m;  // L 0.4, V 1.3
  const SortingSpec s = spec_16();
  // Through a GrainSystem, as the runner calls it: one sphere moved by hand.
  nscd::GrainSystem sys(3);
  sys.laws().add_material({"a", 1000.0});
  sys.grains().add(Vec3(0.35, 0.013, 0.003), 0.003, 1000.0, 0, Vec3(1.3, 0, 0));
  Detector det(m, s.detection);
  for (int k = 0; k <= 200; ++k) {
    sys.grains().x[0].x() = 0.35 + 1.3 * 1e-3 * k;
    det.observe(sys, 1e-3 * k, [](Index) { return 1; });
  }
  REQUIRE(det.detections().size() == 1);
  const Detection& d = det.detections()[0];
  // crosses x = 0.4 at t = 0.05 / 1.3 and the bar x = 0.45 at 0.1 / 1.3
  CHECK(d.t == Approx(0.05 / 1.3).margin(1e-12));
  CHECK(d.extent_across == Approx(0.006).margin(1e-15));
  REQUIRE(d.arrived);
  CHECK(d.t_true == Approx(0.1 / 1.3).margin(1e-12));
  const ModelOutcome o = evaluate_model("line_scan", s, m, det);
  CHECK(std::abs(o.arrivals[0].t - d.t_true) < 1e-12);  // prediction error 0
  CHECK(std::abs(o.arrivals[0].y - d.y_true) < 1e-12);
  // window: y 0.013 +- (3 + 1) mm = [0.009, 0.017]: valves 8 ([0, 10] mm) and 9 ([10, 20] mm);
  // time t_a +- (3 + 2) mm / 1.3 m/s
  const ValveWindow& w = o.windows[0];
  CHECK(w.first == 8);
  CHECK(w.last == 9);
  CHECK(w.t_on == Approx(d.t_true - 0.005 / 1.3).margin(1e-12));
  CHECK(w.t_off == Approx(d.t_true + 0.005 / 1.3).margin(1e-12));
  // the centre (y = 13 mm) is in valve 9's zone [10, 20] mm; it enters the zone's x range
  // x_b - 4 mm at t_a - 0.004 / 1.3, after the valve has opened
  REQUIRE(o.deflections[0].deflected);
  CHECK(o.deflections[0].valve == 9);
  CHECK(o.deflections[0].t == Approx(d.t_true - 0.004 / 1.3).margin(1e-12));
  CHECK(o.total.n_reject == 1);
  CHECK(o.total.deflected_reject == 1);
}

TEST_CASE("lateral velocity: line-scan is off by v_y D / V, area-scan exact",
          "[belt_sorter][sorting]") {
  BeltMachine m;
  const SortingSpec s = spec_16();
  const double D = 0.05, V = 1.3, vy = 0.2;
  Detector det(m, s.detection);
  fly(det, 0, 1, -0.02, V, vy);
  fly(det, 1, 1, 0.03, 1.1, -0.15);  // slower than the belt
  REQUIRE(det.detections().size() == 2);
  const ModelOutcome line = evaluate_model("line_scan", s, m, det);
  const ModelOutcome area = evaluate_model("area_scan", s, m, det);
  const ModelOutcome ideal = evaluate_model("ideal", s, m, det);
  const Detection& d0 = det.detections()[0];
  const Detection& d1 = det.detections()[1];
  CHECK(d0.tracked);
  CHECK(std::abs(line.arrivals[0].y - d0.y_true) == Approx(vy * D / V).epsilon(1e-10));
  CHECK(std::abs(line.arrivals[0].t - d0.t_true) < 1e-12);  // at belt speed: time exact
  CHECK(std::abs(area.arrivals[0].y - d0.y_true) < 1e-12);
  CHECK(std::abs(area.arrivals[0].t - d0.t_true) < 1e-12);
  // at 1.1 m/s line-scan is early by D/1.1 - D/1.3, and off across by v_y times the true
  // flight time, 0.15 D/1.1
  CHECK(d1.t_true - line.arrivals[1].t == Approx(D / 1.1 - D / V).epsilon(1e-10));
  CHECK(std::abs(line.arrivals[1].y - d1.y_true) == Approx(0.15 * D / 1.1).epsilon(1e-10));
  CHECK(std::abs(area.arrivals[1].t - d1.t_true) < 1e-12);
  CHECK(std::abs(area.arrivals[1].y - d1.y_true) < 1e-12);
  CHECK(ideal.t_error == 0.0);
  CHECK(ideal.y_error_max == 0.0);
  CHECK(area.y_error_max < 1e-12);
}

TEST_CASE("geometric ejection of one grain against its window", "[belt_sorter][sorting]") {
  ValveBarSpec bar;  // 16 valves over 0.16 m
  const double x_b = 0.45;
  EjectionSpec e;
  e.zone_length = 0.008;
  const GeometricEjection ej(bar, x_b, e);
  CHECK(ej.half_width() == Approx(0.005));
  // one step through the whole zone: x 0.44 -> 0.46 in t 1 -> 2 s, at y = 13 mm (valve 9); the
  // centre is in [x_b - 4 mm, x_b + 4 mm] for t in [1.3, 1.7] s
  const std::vector<PathSegment> path{{1.0, 0.44, 0.013, 2.0, 0.46, 0.013}};
  const auto timeline = [&](int valve, double on, double off) {
    ValveTimeline tl(16);
    ValveWindow w;
    w.first = w.last = valve;
    w.t_on = on;
    w.t_off = off;
    tl.add(w);
    tl.merge();
    return tl;
  };
  double t_in = 0, t_out = 0;
  REQUIRE(clip_segment(path[0], x_b - 0.004, x_b + 0.004, 0.01, 0.02, &t_in, &t_out));
  CHECK(t_in == Approx(1.3).margin(1e-12));
  CHECK(t_out == Approx(1.7).margin(1e-12));
  Deflection d = ej.judge(path, timeline(9, 1.5, 1.6));  // open inside the passage
  CHECK(d.deflected);
  CHECK(d.valve == 9);
  CHECK(d.t == Approx(1.5));
  d = ej.judge(path, timeline(9, 1.0, 1.3 + 1e-9));  // closes just after the zone entry
  CHECK(d.deflected);
  CHECK(d.t == Approx(1.3).margin(1e-12));
  CHECK_FALSE(ej.judge(path, timeline(9, 1.0, 1.3 - 1e-9)).deflected);  // closes just before
  CHECK_FALSE(ej.judge(path, timeline(9, 1.7 + 1e-9, 2.0)).deflected);  // opens just after
  CHECK_FALSE(ej.judge(path, timeline(10, 1.0, 2.0)).deflected);        // the next valve
  CHECK_FALSE(ej.judge(path, timeline(8, 1.0, 2.0)).deflected);
}

TEST_CASE("window: valves from the lateral extent, delay and minimum duration",
          "[belt_sorter][sorting]") {
  ValveBarSpec bar;  // 16 valves, pitch 10 mm, delay 2 ms, min 2.5 ms, margins 2 mm / 1 mm
  Arrival a{true, 1.0, -0.0795, 4.0};  // 0.5 mm inside the bar's -y edge, at 4 m/s
  ValveWindow w = deflection_window(bar, a, 0.5, 0.004, 0.002);
  CHECK(w.first == 0);
  CHECK(w.last == 0);  // [-0.0825, -0.0745]: off the bar below, valve 0 only
  // body +- (1 + 2) mm at 4 m/s: 0.75 ms each side, 1.5 ms < 2.5 ms: extended after
  CHECK(w.t_on == Approx(1.0 - 0.00075));
  CHECK(w.t_off == Approx(1.0 - 0.00075 + 0.0025));
  // detected 1 ms before the arrival: the valve opens at t_d + delay
  w = deflection_window(bar, a, 0.999, 0.004, 0.002);
  CHECK(w.t_on == Approx(0.999 + 0.002));
  CHECK(w.t_off == Approx(0.999 + 0.002 + 0.0025));
  a.y = 0.2;  // off the bar
  CHECK(deflection_window(bar, a, 0.5, 0.004, 0.002).empty());
  a.valid = false;
  CHECK(deflection_window(bar, a, 0.5, 0.004, 0.002).empty());
}

TEST_CASE("overlapping windows of a valve are merged", "[belt_sorter][sorting]") {
  const auto m = merge_openings({{3, 4, 1}, {0, 1, 1}, {2, 2.5, 1}, {0.5, 2, 1}, {4, 4.5, 1}});
  REQUIRE(m.size() == 2);
  CHECK(m[0].t_on == 0);
  CHECK(m[0].t_off == 2.5);  // [0, 1] + [0.5, 2] + [2, 2.5] (touching)
  CHECK(m[0].n_windows == 3);
  CHECK(m[1].t_on == 3);
  CHECK(m[1].t_off == 4.5);
  CHECK(m[1].n_windows == 2);
  ValveTimeline tl(2);
  tl.add({0, 1, 0.0, 1.0});  // valves 0 and 1 over [0, 1]
  tl.add({1, 1, 0.5, 1.5});  // valve 1 over [0.5, 1.5]
  tl.merge();
  CHECK(tl.open_time() == Approx(2.5));  // valve 0: [0, 1]; valve 1: [0, 1.5]
  CHECK(tl.n_openings() == 2);
  double first = 0;
  CHECK(tl.open_during(1, 1.2, 1.3, &first));
  CHECK(first == 1.2);
  CHECK_FALSE(tl.open_during(0, 1.2, 1.3));
  CHECK_FALSE(tl.open_during(1, 1.6, 2.0));
}

TEST_CASE("sorting counts: TNR, TPR, not ejected, by-catch, missing", "[belt_sorter][sorting]") {
  SortingCounts c;
  // reject grains: 3 deflected (one of them would have gone missing), 1 not (accept bin)
  c.add(true, true, Bin::accept);
  c.add(true, true, Bin::accept);
  c.add(true, true, Bin::missing);
  c.add(true, false, Bin::accept);
  // accept grains: 1 deflected (by-catch), 2 to the accept bin, 1 missing, 1 still in flight
  c.add(false, true, Bin::accept);
  c.add(false, false, Bin::accept);
  c.add(false, false, Bin::accept);
  c.add(false, false, Bin::missing);
  c.add(false, false, Bin::machine);
  CHECK(c.tn == 3);
  CHECK(c.fp == 1);
  CHECK(c.tp == 2);
  CHECK(c.fn == 1);
  CHECK(c.missing == 1);
  CHECK(c.in_machine == 1);
  CHECK(c.tnr() == Approx(0.75));
  CHECK(c.tpr() == Approx(2.0 / 3.0));
  CHECK(c.not_ejected() == Approx(0.25));
  CHECK(c.by_catch() == Approx(0.2));
  CHECK(std::isnan(SortingCounts{}.tnr()));
}

TEST_CASE("prediction models are registry entries", "[belt_sorter][sorting]") {
  for (const char* name : {"line_scan", "area_scan", "ideal"})
    CHECK(prediction_models().contains(name));
  CHECK(prediction_models().names().size() == 3);
  CHECK_THROWS_AS(prediction_models().get("psychic"), std::out_of_range);
}

TEST_CASE("physical ejection: a closed valve's jet exerts no force", "[belt_sorter][sorting]") {
  // One nozzle's field: an axisymmetric x-r box [0, 0.1] x [0, 0.005] m, the nozzle at the
  // origin, a uniform 20 m/s along the axis. Two valves (pitch 20 mm, nozzles at y = -10 and
  // +10 mm) at x_b = 0.45 m, 50 mm below the belt, blowing up (+z).
  Mesh mesh = make_box_mesh(2, {10, 2, 0}, Vec3(0.1, 0.005, 0.0));
  std::vector<Vec3> u(mesh.n_nodes(), Vec3(20.0, 0.0, 0.0));
  coupling::OneWayField field(std::move(mesh), std::move(u));
  coupling::JetFrame frame;
  frame.density = 1.225;
  frame.viscosity = 1.79e-5;
  field.set_jet_frame(frame);
  ValveBarSpec bar;
  bar.count = 2;
  bar.width = 0.04;
  PhysicalEjectionSpec spec;
  spec.nozzle_z = -0.05;
  spec.axis = Vec3(0, 0, 1);
  // A brick sphere of 6 mm at rest 20 mm above valve 1's nozzle, on its axis; no gravity, so
  // the only force is the air's drag (and buoyancy, zero without gravity).
  nscd::GrainSystem sys(3);
  sys.laws().add_material({"brick", 2541.0});
  sys.grains().add(Vec3(0.45, 0.01, -0.03), 0.003, 2541.0, 0);
  PhysicalEjection jets(std::move(field), bar, 0.45, spec, sys, Vec3::Zero());
  REQUIRE(jets.field().n_copies() == 2);
  ValveTimeline tl(2);
  tl.add({0, 0, 0.1, 0.2});  // valve 0 (the other nozzle, 20 mm away: beyond its 5 mm jet)
  tl.add({1, 1, 0.3, 0.4});  // valve 1, under the grain
  tl.merge();
  const double dt = 1e-4;
  // Closed, or only the other valve open: the air at the grain is at rest and so is the grain:
  // the slip is zero and the drag exactly zero.
  for (const double t0 : {0.0, 0.15 - dt}) {
    jets.step(tl, t0, dt);
    CHECK(jets.coupling().drag_force()[0] == Vec3::Zero());
    CHECK(sys.grains().v[0] == Vec3::Zero());
  }
  // Valve 1 open at the end of the step: the jet pushes the grain up, along its axis only.
  jets.step(tl, 0.35 - dt, dt);
  const Vec3 f = jets.coupling().drag_force()[0];
  CHECK(f.z() > 0);
  CHECK(std::abs(f.x()) <= 1e-12 * f.z());
  CHECK(std::abs(f.y()) <= 1e-12 * f.z());
  CHECK(sys.grains().v[0].z() > 0);
  // Closed again after the opening: no jet, the grain now moves up through still air, so the
  // drag opposes its motion.
  jets.step(tl, 0.5 - dt, dt);
  CHECK(jets.coupling().drag_force()[0].z() < 0);
}
