#include "cases/belt_sorter/detection.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "cases/belt_sorter/transport_metrics.h"

namespace sortflow::belt_sorter {

namespace {
const double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The fraction s in (0, 1] of the step at which x crosses `line` in +x, or -1.
double crossing(double x0, double x1, double line) {
  if (!(x0 < line && x1 >= line)) return -1;
  return (line - x0) / (x1 - x0);
}
}  // namespace

const char* bin_name(Bin b) {
  switch (b) {
    case Bin::accept:
      return "accept";
    case Bin::reject:
      return "reject";
    case Bin::missing:
      return "missing";
    case Bin::machine:
      break;
  }
  return "machine";
}

Detector::Detector(const BeltMachine& machine, const DetectionSpec& spec)
    : machine_(machine),
      spec_(spec),
      x_det_(machine.length + spec.offset),
      x_track_(machine.length + spec.offset - spec.tracking_window),
      x_bar_(machine.length + spec.bar_distance) {}

void Detector::grow(Index id) {
  if (id < Index(prev_t_.size())) return;
  prev_t_.resize(id + 1, kNaN);
  prev_x_.resize(id + 1, Vec3::Zero());
  detection_of_.resize(id + 1, -1);
  track_t_.resize(id + 1, kNaN);
  track_x_.resize(id + 1, Vec3::Zero());
}

void Detector::observe(const nscd::GrainSystem& sys, double t,
                       const std::function<int(Index)>& class_of) {
  const nscd::Grains& g = sys.grains();
  for (Index i = 0; i < g.size(); ++i) {
    const Index id = g.id[i];
    grow(id);
    if (!std::isnan(prev_t_[id]))
      observe_grain(id, class_of(id), prev_t_[id], prev_x_[id], t, g.x[i], g.v[i],
                    [&] { return grain_extent(sys, i); });
    prev_t_[id] = t;
    prev_x_[id] = g.x[i];
    const Place p = machine_.place(g.x[i], g.radius[i]);
    if (p == Place::machine) continue;
    const std::string name = machine_.bin_name(p);
    leave(id, name == "accept" ? Bin::accept : name == "reject" ? Bin::reject : Bin::missing);
  }
}

void Detector::observe_grain(Index id, int cls, double t0, const Vec3& p0, double t1,
                             const Vec3& p1, const Vec3& v1,
                             const std::function<std::pair<double, double>()>& extent) {
  grow(id);
  const double dt = t1 - t0;
  if (const double s = crossing(p0.x(), p1.x(), x_track_); s >= 0 && std::isnan(track_t_[id])) {
    track_t_[id] = t0 + s * dt;
    track_x_[id] = p0 + s * (p1 - p0);
  }
  if (const double s = crossing(p0.x(), p1.x(), x_det_); s >= 0 && detection_of_[id] < 0) {
    Detection d;
    d.id = id;
    d.cls = cls;
    d.reject = cls >= 0 && cls < int(spec_.reject.size()) && spec_.reject[cls];
    d.t = t0 + s * dt;
    d.x = p0 + s * (p1 - p0);
    d.v = v1;
    std::tie(d.extent_across, d.extent_along) = extent();
    d.tracked = !std::isnan(track_t_[id]) && d.t > track_t_[id];
    if (d.tracked) {
      const double span = d.t - track_t_[id];
      d.vx_measured = (d.x.x() - track_x_[id].x()) / span;
      d.vy_measured = (d.x.y() - track_x_[id].y()) / span;
    } else {
      d.vx_measured = v1.x();
      d.vy_measured = v1.y();
    }
    detection_of_[id] = int(detections_.size());
    detections_.push_back(d);
  }
  const int k = detection_of_[id];
  if (k < 0) return;
  Detection& d = detections_[k];
  if (const double s = crossing(p0.x(), p1.x(), x_bar_); s >= 0 && !d.arrived) {
    d.arrived = true;
    d.t_true = t0 + s * dt;
    d.y_true = p0.y() + s * (p1.y() - p0.y());
    d.vx_true = (p1.x() - p0.x()) / dt;
  }
  const double a = spec_.zone_half_length;
  if (std::max(p0.x(), p1.x()) >= x_bar_ - a && std::min(p0.x(), p1.x()) <= x_bar_ + a)
    d.path.push_back({t0, p0.x(), p0.y(), t1, p1.x(), p1.y()});
}

void Detector::leave(Index id, Bin bin) {
  if (id < Index(detection_of_.size()) && detection_of_[id] >= 0)
    detections_[detection_of_[id]].free_bin = bin;
}

}  // namespace sortflow::belt_sorter
