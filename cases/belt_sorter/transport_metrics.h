// The sorter's transport metrics (docs/CASES.md "belt_sorter"), measured on the grains after
// every step and written as CSV into the run folder.
//
//   stream.csv     the stream record: every grain whose centre crosses the detection line
//                  x = L + detection_offset in +x (L the belt length), at the end of the step in
//                  which it crossed: id, class, t (s), x, y, z (m), vx, vy, vz (m/s), wx, wy, wz
//                  (rad/s), qw, qx, qy, qz (orientation, body -> world), extent_across (along y)
//                  and extent_along (along x) (m: of the member spheres for a cluster, 2 r for a
//                  sphere), mass (g). The input of the detection models.
//   mass_flow.csv  the mass crossing the detection line per flow_interval: t_start, t_end (s),
//                  n, mass_flow (g/s); the mean over [average_start, average_end] goes to
//                  metrics.csv (mass_flow_mean_g_s)
//   lateral.csv    the grains crossing the line x = L - lateral_offset, in lateral_bins bins
//                  across the belt: y_lo, y_hi (m), count, fraction, normal_fraction (the fitted
//                  normal distribution's share of the bin: mean and standard deviation of the
//                  crossings' y, the maximum-likelihood fit)
//   neighbour.csv  per frame (every frame_interval): the grains with centre in
//                  [L - neighbour_window, L]: t, n, mean over them of the centre distance to the
//                  nearest other one of them (m; empty below two grains)
//   sections.csv   per frame: the belt [0, L] in four equal sections, the grains on it (lowest
//                  point within 5 mm of the belt surface): t, n_k, vx_k, vy_k (m/s) for k = 1..4
// metrics.csv (key,value; `sortflow sweep` collects it into its summary) adds to these the
// time means over the averaging window.
//
// Restarts (docs/RESTART.md): the running accumulators (every grain's previous centre x, the
// mass-flow bins, the lateral crossings, the sums of the means, the next frame's time) are the
// metrics' state (save_state / restore_state); stream.csv, neighbour.csv and sections.csv are
// continued by the constructor given the checkpoint; mass_flow.csv and lateral.csv are written
// at the end from the accumulators.
//
// Keys [metrics] (unit, default): detection_offset (m, 0, in [-L, bins.length)),
// lateral_offset (m, 0.05, in (0, L)), lateral_bins (20, >= 2), neighbour_window (m, 0.1, > 0),
// frame_interval (s, 0.01, > 0), flow_interval (s, 0.1, > 0), average_start (s, 0),
// average_end (s, 1e300).
#pragma once

#include <array>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "cases/belt_sorter/belt_machine.h"
#include "contact_nscd/grain_system.h"
#include "core/case_file.h"
#include "core/case_schema.h"
#include "core/checkpoint.h"
#include "core/output.h"

namespace sortflow::belt_sorter {

struct MetricsSpec {
  double detection_offset = 0, lateral_offset = 0.05, neighbour_window = 0.1;
  int lateral_bins = 20;
  double frame_interval = 0.01, flow_interval = 0.1, average_start = 0, average_end = 1e300;
};

void declare_metrics_keys(CaseSchema& s);
MetricsSpec read_metrics(const Case& c, const BeltMachine& m);

/// Extents (m) of grain i across (y) and along (x) the transport direction.
std::pair<double, double> grain_extent(const nscd::GrainSystem& sys, Index i);
/// Mean over the points of the distance to the nearest other point (NaN below two points).
double mean_nearest_distance(const std::vector<Vec3>& x);
/// The normal distribution's share of [a, b] for mean mu and standard deviation sigma.
double normal_share(double a, double b, double mu, double sigma);

class TransportMetrics {
 public:
  /// ck: a restart's checkpoint, whose CSV files (saved under `files`) are continued; null:
  /// new files.
  TransportMetrics(const std::filesystem::path& dir, const BeltMachine& machine,
                   const MetricsSpec& spec, const CheckpointReader* ck = nullptr,
                   const std::string& files = "");
  /// After a step ending at time t (s); `class_of` maps a grain id to its class.
  void observe(const nscd::GrainSystem& sys, double t, const std::function<int(Index)>& class_of);
  /// Writes mass_flow.csv and lateral.csv for a run ending at t_end and returns the summary
  /// values (metrics.csv keys).
  std::vector<std::pair<std::string, double>> finish(double t_end);
  long n_stream() const { return n_stream_; }
  /// The accumulators under `prefix`, the CSV files' sizes under `files`.
  void save_state(CheckpointWriter& ck, const std::string& prefix, const std::string& files) const;
  /// The accumulators saved by save_state.
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

 private:
  void frame(const nscd::GrainSystem& sys, double t);
  bool averaging(double t) const { return t >= spec_.average_start && t <= spec_.average_end; }

  const BeltMachine& m_;
  MetricsSpec spec_;
  std::filesystem::path dir_;
  CsvWriter stream_, neighbour_, sections_;
  std::vector<double> prev_x_;     ///< per grain id: centre x after the previous step (NaN: none)
  std::vector<double> flow_mass_;  ///< per flow interval: mass across the detection line (kg)
  std::vector<long> flow_n_;
  std::vector<double> lateral_y_;  ///< y of every crossing of the lateral line (m)
  double next_frame_ = 0, window_mass_ = 0;
  long n_stream_ = 0;
  double vx_sum_ = 0, vx2_sum_ = 0, vy2_sum_ = 0;  // over the stream's crossings
  double nd_sum_ = 0;
  long nd_frames_ = 0;
  std::array<double, 4> sec_vx_{}, sec_n_{};
};

}  // namespace sortflow::belt_sorter
