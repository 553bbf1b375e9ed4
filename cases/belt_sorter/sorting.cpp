#include "cases/belt_sorter/sorting.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include "coupling/drag_law.h"
#include "coupling/one_way_field.h"

namespace sortflow::belt_sorter {

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string quoted_list(const std::vector<std::string>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", \"" : "\"") + v[i] + "\"";
  return s + "]";
}

}  // namespace

void declare_sorting_keys(CaseSchema& s) {
  s.add("detection.offset")
      .real()
      .non_negative()
      .def(0.0)
      .unit("m")
      .doc("the camera's line at x = belt.length + this (0: the belt end; > 0: in flight)");
  s.add("detection.reject")
      .strings()
      .def("[]")
      .doc("the reject classes (names of [classes.*]): what the valves must eject");
  s.add("prediction.models")
      .strings()
      .def(quoted_list(prediction_models().names()))
      .doc("prediction models evaluated on the same stream (" +
           quoted_list(prediction_models().names()) + ")");
  s.add("prediction.tracking_window")
      .real()
      .positive()
      .def(0.03)
      .unit("m")
      .doc("area_scan: the tracking window along x ending at the detection line");
  s.add("valves.count")
      .integer()
      .min(0)
      .def_int(0)
      .doc("valves (nozzles) across the bar (0: no valve bar, no sorting)");
  s.add("valves.distance")
      .real()
      .positive()
      .def(0.05)
      .unit("m")
      .doc("the valve bar's nozzles at x = belt.length + this");
  s.add("valves.width")
      .real()
      .non_negative()
      .def(0.0)
      .unit("m")
      .doc("the bar's width, centred on the belt (0: the belt's width)");
  s.add("valves.delay")
      .real()
      .non_negative()
      .def(0.002)
      .unit("s")
      .doc("activation delay: a valve opens this long after its command");
  s.add("valves.min_duration")
      .real()
      .non_negative()
      .def(0.0025)
      .unit("s")
      .doc("minimum activation duration");
  s.add("valves.margin_along")
      .real()
      .non_negative()
      .def(0.002)
      .unit("m")
      .doc("window margin before and after the grain's extent along the transport");
  s.add("valves.margin_across")
      .real()
      .non_negative()
      .def(0.001)
      .unit("m")
      .doc("window margin on both sides of the grain's extent across the transport");
  s.add("ejection.kind")
      .string()
      .choices({"geometric", "physical"})
      .def_str("geometric")
      .doc(
          "geometric: a grain whose centre enters an open valve's zone is ejected; physical: "
          "the jets of ejection.field act on the grains");
  s.add("ejection.field")
      .string()
      .doc("physical: the nozzle's jet field (jet_field.h5 of a fluid run with a [jet]); required");
  s.add("ejection.model")
      .string()
      .def_str("area_scan")
      .doc("physical: the prediction model whose windows switch the jets (not ideal)");
  s.add("ejection.nozzle_z")
      .real()
      .def(-0.05)
      .unit("m")
      .doc("physical: the height of the nozzles' exits");
  s.add("ejection.axis")
      .reals()
      .lengths({3})
      .def("[0.0, 0.0, 1.0]")
      .doc("physical: the jets' direction");
  s.add("ejection.drag_law")
      .string()
      .choices(coupling::drag_laws().names())
      .def_str("difelice")
      .doc("physical: the drag law of the grains in the air");
  s.add("ejection.zone_length")
      .real()
      .positive()
      .def(0.01)
      .unit("m")
      .doc("a valve's influence zone along x, centred on the bar");
  s.add("ejection.zone_width")
      .real()
      .non_negative()
      .def(0.0)
      .unit("m")
      .doc("a valve's influence zone across, centred on its nozzle (0: the valve pitch)");
}

std::optional<SortingSpec> read_sorting(const Case& c, const BeltMachine& m) {
  if (c.integer("valves.count") == 0) return std::nullopt;
  SortingSpec s;
  s.class_names = c.children("classes");
  s.detection.offset = c.real("detection.offset");
  s.detection.tracking_window = c.real("prediction.tracking_window");
  s.detection.reject.assign(s.class_names.size(), false);
  for (const std::string& name : c.strings("detection.reject")) {
    const auto it = std::find(s.class_names.begin(), s.class_names.end(), name);
    if (it == s.class_names.end())
      c.fail("detection.reject", "names no [classes." + name + "] table");
    s.detection.reject[it - s.class_names.begin()] = true;
  }
  s.models = c.strings("prediction.models");
  if (s.models.empty()) c.fail("prediction.models", "must name at least one model");
  for (std::size_t i = 0; i < s.models.size(); ++i) {
    if (!prediction_models().contains(s.models[i]))
      c.fail("prediction.models", "names an unknown model '" + s.models[i] + "' (valid: " +
                                      quoted_list(prediction_models().names()) + ")");
    if (std::count(s.models.begin(), s.models.end(), s.models[i]) > 1)
      c.fail("prediction.models", "names '" + s.models[i] + "' twice");
  }
  s.bar.count = static_cast<int>(c.integer("valves.count"));
  s.bar.distance = c.real("valves.distance");
  s.bar.width = c.real("valves.width") > 0 ? c.real("valves.width") : m.width;
  s.bar.delay = c.real("valves.delay");
  s.bar.min_duration = c.real("valves.min_duration");
  s.bar.margin_along = c.real("valves.margin_along");
  s.bar.margin_across = c.real("valves.margin_across");
  s.ejection.zone_length = c.real("ejection.zone_length");
  s.ejection.zone_width = c.real("ejection.zone_width");
  s.physical = c.string("ejection.kind") == "physical";
  if (s.physical) {
    if (!c.has("ejection.field")) c.fail("ejection.kind", "physical needs ejection.field");
    s.jets.field = c.file_path("ejection.field").string();
    try {
      if (!coupling::read_jet_frame(s.jets.field))
        c.fail("ejection.field", "has no /jet frame (a fluid run with a [jet] writes it)");
    } catch (const InputError& e) {
      c.fail("ejection.field", e.what());
    }
    s.jets.model = c.string("ejection.model");
    if (!prediction_models().contains(s.jets.model))
      c.fail("ejection.model",
             "names an unknown model (valid: " + quoted_list(prediction_models().names()) + ")");
    if (s.jets.model == "ideal")
      c.fail("ejection.model", "cannot drive the valves during the run (it needs the future)");
    s.jets.nozzle_z = c.real("ejection.nozzle_z");
    const auto a = c.reals("ejection.axis");
    s.jets.axis = Vec3(a[0], a[1], a[2]);
    if (!(s.jets.axis.norm() > 0)) c.fail("ejection.axis", "must not be zero");
    s.jets.drag_law = c.string("ejection.drag_law");
    s.models = {s.jets.model};  // the other models cannot be judged on the deflected stream
  }
  s.detection.bar_distance = s.bar.distance;
  s.detection.zone_half_length = 0.5 * s.ejection.zone_length;
  if (s.bar.distance <= s.detection.offset)
    c.fail("valves.distance", "must exceed detection.offset (" +
                                  std::to_string(s.detection.offset) +
                                  " m): the valve bar comes after the camera");
  if (s.bar.distance + 0.5 * s.ejection.zone_length >= m.bins_length)
    c.fail("valves.distance", "puts the valve bar and its zones beyond the bins (bins.length = " +
                                  std::to_string(m.bins_length) + " m)");
  if (s.detection.tracking_window >= m.length + s.detection.offset)
    c.fail("prediction.tracking_window",
           "must end on the machine: less than belt.length + "
           "detection.offset");
  return s;
}

ModelOutcome evaluate_model(const std::string& model, const SortingSpec& spec, const BeltMachine& m,
                            const Detector& det) {
  PredictionSetup setup;
  setup.belt_speed = m.speed;
  setup.x_detection = det.x_detection();
  setup.x_bar = det.x_bar();
  const auto predictor = prediction_models().get(model)(setup);
  const auto& ds = det.detections();
  ModelOutcome out;
  out.model = model;
  out.timeline = ValveTimeline(spec.bar.count);
  out.per_class.resize(spec.class_names.size());
  for (const Detection& d : ds) {
    const Arrival a = predictor->predict(d);
    out.arrivals.push_back(a);
    out.windows.push_back(d.reject
                              ? deflection_window(spec.bar, a, d.t, d.extent_across, d.extent_along)
                              : ValveWindow{});
    if (!out.windows.back().empty()) out.timeline.add(out.windows.back());
    if (a.valid && d.arrived) {
      const double et = std::abs(a.t - d.t_true), ey = std::abs(a.y - d.y_true);
      out.t_error += et;
      out.y_error += ey;
      out.y_error_max = std::max(out.y_error_max, ey);
      ++out.n_errors;
    }
  }
  if (out.n_errors > 0) {
    out.t_error /= double(out.n_errors);
    out.y_error /= double(out.n_errors);
  }
  out.timeline.merge();
  const GeometricEjection ejection(spec.bar, det.x_bar(), spec.ejection);
  for (const Detection& d : ds) {
    const Deflection f = ejection.judge(d.path, out.timeline);
    out.deflections.push_back(f);
    out.total.add(d.reject, f.deflected, d.free_bin, spec.physical);
    if (d.cls >= 0 && d.cls < int(out.per_class.size()))
      out.per_class[d.cls].add(d.reject, f.deflected, d.free_bin, spec.physical);
  }
  return out;
}

ValveWindow window_of(const PredictionModel& predictor, const ValveBarSpec& bar,
                      const Detection& d) {
  if (!d.reject) return {};
  return deflection_window(bar, predictor.predict(d), d.t, d.extent_across, d.extent_along);
}

Sorting::Sorting(const std::filesystem::path& dir, const BeltMachine& machine, SortingSpec spec,
                 nscd::GrainSystem& sys, const Vec3& gravity)
    : dir_(dir), machine_(machine), spec_(std::move(spec)), detector_(machine_, spec_.detection) {
  if (!spec_.physical) return;
  PredictionSetup setup;
  setup.belt_speed = machine_.speed;
  setup.x_detection = detector_.x_detection();
  setup.x_bar = detector_.x_bar();
  driver_ = prediction_models().get(spec_.jets.model)(setup);
  live_ = ValveTimeline(spec_.bar.count);
  jets_ =
      std::make_unique<PhysicalEjection>(coupling::OneWayField::load(spec_.jets.field), spec_.bar,
                                         detector_.x_bar(), spec_.jets, sys, gravity);
}

void Sorting::observe(const nscd::GrainSystem& sys, double t,
                      const std::function<int(Index)>& class_of) {
  detector_.observe(sys, t, class_of);
  if (!jets_) return;
  const auto& ds = detector_.detections();
  bool added = false;
  for (; n_scheduled_ < ds.size(); ++n_scheduled_) {
    const ValveWindow w = window_of(*driver_, spec_.bar, ds[n_scheduled_]);
    if (w.empty()) continue;
    live_.add(w);
    added = true;
  }
  if (added) live_.merge();
}

void Sorting::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  detector_.save_state(ck, prefix + "detector/");
  live_.save_state(ck, prefix + "live/");
  ck.put(prefix + "n_scheduled", n_scheduled_);
}

void Sorting::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  detector_.restore_state(ck, prefix + "detector/");
  live_.restore_state(ck, prefix + "live/");
  ck.get(prefix + "n_scheduled", n_scheduled_);
}

std::vector<std::pair<std::string, double>> Sorting::finish() {
  std::vector<ModelOutcome> outcomes;
  for (const std::string& model : spec_.models)
    outcomes.push_back(evaluate_model(model, spec_, machine_, detector_));
  const auto& ds = detector_.detections();
  std::ofstream particles(dir_ / "particles.csv"), valves(dir_ / "valves.csv"),
      table(dir_ / "sorting.csv"), classes(dir_ / "sorting_classes.csv");
  for (auto* f : {&particles, &valves, &table, &classes}) f->precision(10);
  particles << "model,id,class,reject,t_detect,x_detect,y_detect,z_detect,vx_measured,"
               "vy_measured,extent_across,extent_along,t_pred,y_pred,t_true,y_true,valve_first,"
               "valve_last,t_on,t_off,deflected,valve_hit,t_hit,bin\n";
  valves << "model,valve,y_centre,t_on,t_off,n_windows\n";
  table << "model,n_detected,n_reject,n_accept,TN,FP,TP,FN,TNR,TPR,not_ejected,by_catch,missing,"
           "in_machine,openings,air_nozzle_s,t_error_mean_abs,y_error_mean_abs,y_error_max_abs\n";
  classes << "model,class,name,role,n,deflected,accept_bin,reject_bin,missing,in_machine\n";
  std::vector<std::pair<std::string, double>> values{{"detected_n", double(ds.size())}};
  std::printf(
      "belt_sorter: sorting %zu detected grains with %d valves at %.3g m after the belt end "
      "(%s ejection)\n  %-10s %6s %6s %6s %6s %7s %7s %11s %8s %7s %9s %10s\n",
      ds.size(), spec_.bar.count, spec_.bar.distance, spec_.physical ? "physical" : "geometric",
      "model", "TN", "FP", "TP", "FN", "TNR", "TPR", "not_ejected", "by_catch", "missing",
      "openings", "air (n s)");
  for (const ModelOutcome& o : outcomes) {
    for (std::size_t k = 0; k < ds.size(); ++k) {
      const Detection& d = ds[k];
      const Arrival& a = o.arrivals[k];
      const ValveWindow& w = o.windows[k];
      const Deflection& f = o.deflections[k];
      particles << o.model << "," << d.id << "," << d.cls << "," << int(d.reject) << "," << d.t
                << "," << d.x.x() << "," << d.x.y() << "," << d.x.z() << "," << d.vx_measured << ","
                << d.vy_measured << "," << d.extent_across << "," << d.extent_along << ","
                << (a.valid ? a.t : kNaN) << "," << (a.valid ? a.y : kNaN) << ","
                << (d.arrived ? d.t_true : kNaN) << "," << (d.arrived ? d.y_true : kNaN) << ","
                << (w.empty() ? -1 : w.first) << "," << (w.empty() ? -1 : w.last) << ","
                << (w.empty() ? kNaN : w.t_on) << "," << (w.empty() ? kNaN : w.t_off) << ","
                << int(f.deflected) << "," << f.valve << "," << (f.deflected ? f.t : kNaN) << ","
                << int(spec_.physical ? d.free_bin : final_bin(f.deflected, d.free_bin)) << "\n";
    }
    for (int v = 0; v < o.timeline.n_valves(); ++v)
      for (const Opening& op : o.timeline.openings(v))
        valves << o.model << "," << v << "," << spec_.bar.centre(v) << "," << op.t_on << ","
               << op.t_off << "," << op.n_windows << "\n";
    const SortingCounts& s = o.total;
    const double air = o.timeline.open_time();
    table << o.model << "," << ds.size() << "," << s.n_reject << "," << s.n_accept << "," << s.tn
          << "," << s.fp << "," << s.tp << "," << s.fn << "," << s.tnr() << "," << s.tpr() << ","
          << s.not_ejected() << "," << s.by_catch() << "," << s.missing << "," << s.in_machine
          << "," << o.timeline.n_openings() << "," << air << "," << (o.n_errors ? o.t_error : kNaN)
          << "," << (o.n_errors ? o.y_error : kNaN) << "," << (o.n_errors ? o.y_error_max : kNaN)
          << "\n";
    for (std::size_t c = 0; c < o.per_class.size(); ++c) {
      const SortingCounts& p = o.per_class[c];
      classes << o.model << "," << c << "," << spec_.class_names[c] << ","
              << (spec_.detection.reject[c] ? "reject" : "accept") << "," << p.n_reject + p.n_accept
              << "," << p.deflected_reject + p.deflected_accept << "," << p.tp + p.fp << ","
              << p.tn + p.fn << "," << p.missing << "," << p.in_machine << "\n";
    }
    std::printf("  %-10s %6ld %6ld %6ld %6ld %7.4f %7.4f %11.4f %8.4f %7ld %9ld %10.4g\n",
                o.model.c_str(), s.tn, s.fp, s.tp, s.fn, s.tnr(), s.tpr(), s.not_ejected(),
                s.by_catch(), s.missing, o.timeline.n_openings(), air);
    for (const auto& [key, v] :
         std::vector<std::pair<std::string, double>>{{"tnr", s.tnr()},
                                                     {"tpr", s.tpr()},
                                                     {"not_ejected", s.not_ejected()},
                                                     {"by_catch", s.by_catch()},
                                                     {"missing", double(s.missing)},
                                                     {"air_nozzle_s", air}})
      values.push_back({key + "_" + o.model, v});
  }
  std::printf("  (sorting.csv, sorting_classes.csv, particles.csv, valves.csv)\n");
  return values;
}

}  // namespace sortflow::belt_sorter
