#include "cases/belt_sorter/detection.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "cases/belt_sorter/transport_metrics.h"
#include "core/input_error.h"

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

namespace {
/// A Detection without its path (raw bytes in the checkpoint); n_path: its path's segments.
struct DetectionRecord {
  Index id;
  int cls;
  bool reject, tracked, arrived;
  double t;
  Vec3 x, v;
  double extent_across, extent_along, vx_measured, vy_measured, t_true, y_true, vx_true;
  Bin free_bin;
  long n_path;
};
}  // namespace

void Detector::save_state(CheckpointWriter& ck, const std::string& prefix) const {
  std::vector<DetectionRecord> records;
  std::vector<PathSegment> paths;
  for (const Detection& d : detections_) {
    records.push_back({d.id, d.cls, d.reject, d.tracked, d.arrived, d.t, d.x, d.v,
                       d.extent_across, d.extent_along, d.vx_measured, d.vy_measured, d.t_true,
                       d.y_true, d.vx_true, d.free_bin, long(d.path.size())});
    paths.insert(paths.end(), d.path.begin(), d.path.end());
  }
  ck.put(prefix + "detections", records);
  ck.put(prefix + "paths", paths);
  ck.put(prefix + "prev_t", prev_t_);
  ck.put(prefix + "prev_x", prev_x_);
  ck.put(prefix + "detection_of", detection_of_);
  ck.put(prefix + "track_t", track_t_);
  ck.put(prefix + "track_x", track_x_);
}

void Detector::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  std::vector<DetectionRecord> records;
  std::vector<PathSegment> paths;
  ck.get(prefix + "detections", records);
  ck.get(prefix + "paths", paths);
  ck.get(prefix + "prev_t", prev_t_);
  ck.get(prefix + "prev_x", prev_x_);
  ck.get(prefix + "detection_of", detection_of_);
  ck.get(prefix + "track_t", track_t_);
  ck.get(prefix + "track_x", track_x_);
  const std::size_t n = prev_t_.size();
  long n_path = 0;
  for (const DetectionRecord& r : records) n_path += r.n_path;
  if (prev_x_.size() != n || detection_of_.size() != n || track_t_.size() != n ||
      track_x_.size() != n || n_path != long(paths.size()))
    throw InputError("checkpoint " + ck.path().string() + ": " + prefix +
                     " holds inconsistent per-grain or path sections");
  detections_.clear();
  std::size_t k = 0;
  for (const DetectionRecord& r : records) {
    Detection d;
    d.id = r.id;
    d.cls = r.cls;
    d.reject = r.reject;
    d.tracked = r.tracked;
    d.arrived = r.arrived;
    d.t = r.t;
    d.x = r.x;
    d.v = r.v;
    d.extent_across = r.extent_across;
    d.extent_along = r.extent_along;
    d.vx_measured = r.vx_measured;
    d.vy_measured = r.vy_measured;
    d.t_true = r.t_true;
    d.y_true = r.y_true;
    d.vx_true = r.vx_true;
    d.free_bin = r.free_bin;
    d.path.assign(paths.begin() + k, paths.begin() + k + r.n_path);
    k += r.n_path;
    detections_.push_back(std::move(d));
  }
}

}  // namespace sortflow::belt_sorter
