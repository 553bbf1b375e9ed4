// The sorter's camera and the ground truth it is judged against (docs/CASES.md §2.8).
//
// The camera: a line across the transport at x_d = L + offset (L the belt length; offset 0:
// at the belt's head end, > 0: a line-scan camera in flight). A grain is detected once, when
// its centre first crosses x_d in +x between two steps (x0 < x_d <= x1). The crossing time
// and position are the linear interpolation between the two step ends,
//     s = (x_d - x0) / (x1 - x0),  t_d = t0 + s (t1 - t0),  p_d = p0 + s (p1 - p0),
// exact for a grain moving uniformly in x and y (ballistic flight: gravity is along z). The
// camera also sees the grain's velocity at the step end, its extent across (y) and along (x)
// the transport (of the member spheres for a cluster, grain_extent) and its class: accept or
// reject from its [classes.*] entry (`reject` lists the reject classes).
//   Tracking (the area-scan camera): the grain's crossing of x_t = x_d - tracking_window, by
// the same interpolation, gives the measured velocity over the window
//     v_m = (p_d - p_t) / (t_d - t_t)   (x and y only: a top view),
// or the step-end velocity when the grain entered beyond x_t (tracked = false).
//
// The ground truth (recorded during the run for the ideal model and the geometric ejection,
// never used by a camera model): the first crossing of the valve-bar plane x_b = L + distance
// (same interpolation: t, y, and the x speed over that step), and every step segment of the
// centre that overlaps the ejection zones' x range [x_b - a, x_b + a] (a = zone_length / 2),
// so that the zone entry can be found on the linear path between step ends. And the grain's
// free bin (no valve acts on the simulated grains): the machine's place (BeltMachine::place)
// at the step it leaves the machine (accept, reject or missing), else "in the machine".
//
// Keys [detection] (unit, default, range): offset (m, 0, in [0, valves.distance)),
// reject (names of [classes.*], []: the classes the valves must eject).
// Keys [prediction] tracking_window (m, 0.03, > 0): the area-scan camera's window before x_d.
//
// State: plain vectors (per detection, per grain id), so that it can be checkpointed.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "cases/belt_sorter/belt_machine.h"
#include "contact_nscd/grain_system.h"
#include "core/checkpoint.h"
#include "core/types.h"

namespace sortflow::belt_sorter {

/// A grain's bin: accept, reject, missing, or still in the machine at the end of the run.
enum class Bin { accept = 0, reject = 1, missing = -1, machine = 2 };
const char* bin_name(Bin b);

/// One step of a grain's centre near the valve bar: from (t0, x0, y0) to (t1, x1, y1).
struct PathSegment {
  double t0 = 0, x0 = 0, y0 = 0, t1 = 0, x1 = 0, y1 = 0;
};

/// What the camera records when a grain crosses the detection line, and its ground truth.
struct Detection {
  Index id = -1;
  int cls = -1;                                ///< class index ([classes.*] in file order)
  bool reject = false;                         ///< a reject class: the valves must eject it
  double t = 0;                                ///< crossing time (s)
  Vec3 x = Vec3::Zero();                       ///< crossing position (m)
  Vec3 v = Vec3::Zero();                       ///< velocity at the step end (m/s)
  double extent_across = 0, extent_along = 0;  ///< m
  bool tracked = false;                        ///< crossed the tracking line before
  double vx_measured = 0, vy_measured = 0;     ///< over the tracking window (m/s)
  // ground truth, recorded during the run
  bool arrived = false;                        ///< crossed the valve-bar plane
  double t_true = 0, y_true = 0, vx_true = 0;  ///< its crossing: time (s), y (m), x speed (m/s)
  std::vector<PathSegment> path;               ///< the centre's steps over the zones' x range
  Bin free_bin = Bin::machine;                 ///< where the simulated (undeflected) grain went
};

struct DetectionSpec {
  double offset = 0;                ///< x_d - L (m)
  double tracking_window = 0.03;    ///< x_d - x_t (m)
  double bar_distance = 0.05;       ///< x_b - L (m)
  double zone_half_length = 0.005;  ///< a (m)
  std::vector<bool> reject;         ///< per class index
};

class Detector {
 public:
  Detector(const BeltMachine& machine, const DetectionSpec& spec);
  /// After a step ending at t (s), before the sinks remove anything: detects, tracks and
  /// records the truth. `class_of` maps a grain id to its class.
  void observe(const nscd::GrainSystem& sys, double t, const std::function<int(Index)>& class_of);
  /// One grain's step (the part of observe that needs no GrainSystem): centre from p0 at t0
  /// to p1 at t1, velocity v1 at t1; `extent` is called at detection (across, along).
  void observe_grain(Index id, int cls, double t0, const Vec3& p0, double t1, const Vec3& p1,
                     const Vec3& v1, const std::function<std::pair<double, double>()>& extent);
  /// The place of a grain leaving the machine this step (call before it is removed).
  void leave(Index id, Bin bin);
  const std::vector<Detection>& detections() const { return detections_; }
  double x_detection() const { return x_det_; }
  double x_bar() const { return x_bar_; }
  /// The detections (their truth and paths included) and the per-grain state of the last step.
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  /// InputError naming the checkpoint if its sections do not fit together.
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

 private:
  void grow(Index id);

  BeltMachine machine_;
  DetectionSpec spec_;
  double x_det_ = 0, x_track_ = 0, x_bar_ = 0;
  std::vector<Detection> detections_;
  std::vector<double> prev_t_;     ///< per grain id: time of the previous step end (NaN: none)
  std::vector<Vec3> prev_x_;       ///< per grain id: centre at the previous step end
  std::vector<int> detection_of_;  ///< per grain id: index in detections_ (-1: not detected)
  std::vector<double> track_t_;    ///< per grain id: tracking-line crossing time (NaN: none)
  std::vector<Vec3> track_x_;      ///< per grain id: tracking-line crossing position
};

}  // namespace sortflow::belt_sorter
