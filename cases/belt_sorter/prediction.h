// Prediction models (docs/CASES.md §2.8): from a grain's detection, when and where its centre
// crosses the valve-bar plane x_b = L + valves.distance, and at what speed along x (which
// turns its extent along the transport into a time). Chosen by name from the case file
// (`prediction.models`) through the registry prediction_models(), so that users can add
// their own (docs/EXTENDING.md "A prediction model").
//
// With D = x_b - x_d (x_d the detection line, detection.h) and the detection's time t_d and
// position (x_d, y_d):
//  * line_scan: the grain moves at the belt speed V with no cross motion: a fixed delay,
//        t_a = t_d + D / V,  y_a = y_d,  speed V.
//    A grain with lateral velocity v_y and x velocity V is then off by v_y D / V across.
//  * area_scan: velocities measured over the tracking window (v_x^m, v_y^m, detection.h) and
//    ballistic flight (no air: uniform motion in x and y; gravity acts along z only),
//        t_a = t_d + D / v_x^m,  y_a = y_d + v_y^m D / v_x^m,  speed v_x^m
//    (v_x^m <= 0, a grain that the camera sees standing or going back: the line-scan answer).
//    Exact for a grain in free flight from the tracking line on.
//  * ideal: the true crossing recorded during the run (Detection::t_true, y_true, vx_true):
//    the reference; no prediction for a grain that never reaches the plane.
// A model sees the whole Detection but, apart from `ideal`, must use only what a camera sees
// (the fields above the "ground truth" ones).
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "cases/belt_sorter/detection.h"
#include "core/registry.h"

namespace sortflow::belt_sorter {

/// A predicted crossing of the valve-bar plane.
struct Arrival {
  bool valid = false;  ///< false: no prediction (no window)
  double t = 0;        ///< s
  double y = 0;        ///< m
  double speed = 0;    ///< along x (m/s, > 0)
};

/// What every model may know of the machine.
struct PredictionSetup {
  double belt_speed = 1.3;   ///< V (m/s)
  double x_detection = 0.4;  ///< x_d (m)
  double x_bar = 0.45;       ///< x_b (m)
};

class PredictionModel {
 public:
  virtual ~PredictionModel() = default;
  virtual Arrival predict(const Detection& d) const = 0;
};

using PredictionFactory = std::function<std::unique_ptr<PredictionModel>(const PredictionSetup&)>;
/// The registry: "line_scan", "area_scan", "ideal".
Registry<PredictionFactory>& prediction_models();

}  // namespace sortflow::belt_sorter
