// The sorting part of the belt sorter (docs/CASES.md §2.8): the camera (detection.h), the
// prediction models (prediction.h), the valve bar (valve_bar.h), the geometric ejection
// (ejection.h) and the sorting metrics (sorting_metrics.h), on when valves.count > 0.
//
// During the run the Detector records the detections and the ground truth of the grains (the
// valves do not act on the simulated grains). At the end every model of `prediction.models`
// is evaluated on that same stream: each reject grain's window from the model's arrival, the
// windows of each valve merged into its timeline, each detected grain judged against the
// timeline by the geometric ejection, the bins and the counts. Written into the run folder:
//   particles.csv        per model and detected grain: model, id, class, reject (1/0),
//                        t_detect (s), x_detect, y_detect, z_detect (m), vx_measured,
//                        vy_measured (m/s), extent_across, extent_along (m), t_pred, y_pred
//                        (the model's arrival; NaN: none), t_true, y_true (the true crossing of
//                        the bar; NaN: none), valve_first, valve_last (the window's valves, -1:
//                        none), t_on, t_off (s), deflected (1/0), valve_hit, t_hit, bin (0
//                        accept, 1 reject, -1 missing, 2 in the machine at the end)
//   valves.csv           the valve timelines: model, valve, y_centre (m), t_on, t_off (s),
//                        n_windows (merged into this opening)
//   sorting.csv          the comparison table, one row per model: n_detected, n_reject,
//                        n_accept, TN, FP, TP, FN, TNR, TPR, not_ejected, by_catch, missing,
//                        in_machine, openings, air_nozzle_s (valve-open time summed over the
//                        nozzles), t_error_mean_abs (s), y_error_mean_abs, y_error_max_abs (m:
//                        the model's arrival against the true one, over the grains reaching the
//                        bar)
//   sorting_classes.csv  per model and class: n, deflected, accept_bin, reject_bin, missing,
//                        in_machine
// and metrics.csv gains detected_n and per model <key>_<model> for tnr, tpr, not_ejected,
// by_catch, missing, air_nozzle_s.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "cases/belt_sorter/belt_machine.h"
#include "cases/belt_sorter/detection.h"
#include "cases/belt_sorter/ejection.h"
#include "cases/belt_sorter/physical_ejection.h"
#include "cases/belt_sorter/prediction.h"
#include "cases/belt_sorter/sorting_metrics.h"
#include "cases/belt_sorter/valve_bar.h"
#include "core/case_file.h"
#include "core/case_schema.h"
#include "core/checkpoint.h"

namespace sortflow::belt_sorter {

struct SortingSpec {
  DetectionSpec detection;
  ValveBarSpec bar;
  EjectionSpec ejection;
  std::vector<std::string> models{"line_scan", "area_scan", "ideal"};
  std::vector<std::string> class_names;
  bool physical = false;  ///< ejection.kind = "physical": the jets act on the grains
  PhysicalEjectionSpec jets;
};

/// The keys of [detection], [prediction], [valves], [ejection].
void declare_sorting_keys(CaseSchema& s);
/// The sorting set-up, or nothing when valves.count = 0; InputError naming the key for an
/// unknown class or model, a valve bar not after the camera or beyond the bins.
std::optional<SortingSpec> read_sorting(const Case& c, const BeltMachine& m);

/// One model's evaluation on the detections.
struct ModelOutcome {
  std::string model;
  std::vector<Arrival> arrivals;        ///< per detection
  std::vector<ValveWindow> windows;     ///< per detection (empty for accept grains)
  std::vector<Deflection> deflections;  ///< per detection
  ValveTimeline timeline{0};
  SortingCounts total;
  std::vector<SortingCounts> per_class;
  double t_error = 0, y_error = 0, y_error_max = 0;  ///< mean |.|, max |.| against the truth
  long n_errors = 0;                                 ///< grains with both arrivals
};

/// Evaluates `model` on the detections of `det` with the bar and ejection of `spec` (with
/// spec.physical, the grains' bins are their real ones).
ModelOutcome evaluate_model(const std::string& model, const SortingSpec& spec, const BeltMachine& m,
                            const Detector& det);
/// A reject grain's window by `predictor` (empty for an accept grain).
ValveWindow window_of(const PredictionModel& predictor, const ValveBarSpec& bar,
                      const Detection& d);

class Sorting {
 public:
  /// `sys` and `gravity` for the physical ejection's one-way coupling.
  Sorting(const std::filesystem::path& dir, const BeltMachine& machine, SortingSpec spec,
          nscd::GrainSystem& sys, const Vec3& gravity);
  /// After a step ending at t (s), before the sinks (detection.h); with the physical
  /// ejection, the driving model's windows of the new detections join the live timeline.
  void observe(const nscd::GrainSystem& sys, double t, const std::function<int(Index)>& class_of);
  /// The physical ejection: the jets and the grains take their step from t0 (s) here.
  bool physical() const { return jets_ != nullptr; }
  void step(double t0, double dt) { jets_->step(live_, t0, dt); }
  /// Evaluates every model, writes the files and prints the comparison table; returns the
  /// metrics.csv keys.
  std::vector<std::pair<std::string, double>> finish();
  const Detector& detector() const { return detector_; }
  /// The detector's state and, with the physical ejection, the live timeline and how many
  /// detections it holds (the jets keep nothing between steps: they are switched from the live
  /// timeline before each step, and the coupling's time is set then). The files are written by
  /// finish() only, so nothing of them is stored.
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

 private:
  std::filesystem::path dir_;
  BeltMachine machine_;
  SortingSpec spec_;
  Detector detector_;
  std::unique_ptr<PhysicalEjection> jets_;
  std::unique_ptr<PredictionModel> driver_;  ///< the physical ejection's model
  ValveTimeline live_{0};                    ///< its windows so far, merged
  std::size_t n_scheduled_ = 0;              ///< detections whose window is in live_
};

}  // namespace sortflow::belt_sorter
