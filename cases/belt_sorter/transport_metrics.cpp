#include "cases/belt_sorter/transport_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sortflow::belt_sorter {

namespace {
constexpr double kOnBelt = 0.005;  // m: a grain's lowest point this close to the belt is on it
const double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

void declare_metrics_keys(CaseSchema& s) {
  s.add("metrics.detection_offset")
      .real()
      .def(0.0)
      .unit("m")
      .doc("detection line (stream record, mass flow) at x = belt.length + this");
  s.add("metrics.lateral_offset")
      .real()
      .positive()
      .def(0.05)
      .unit("m")
      .doc("the lateral distribution's line before the belt end");
  s.add("metrics.lateral_bins").integer().min(2).def_int(20).doc("bins across the belt width");
  s.add("metrics.neighbour_window")
      .real()
      .positive()
      .def(0.1)
      .unit("m")
      .doc("the window before the belt end of the minimal neighbour distance");
  s.add("metrics.frame_interval")
      .real()
      .positive()
      .def(0.01)
      .unit("s")
      .doc("frames of the neighbour distance and the section velocities");
  s.add("metrics.flow_interval")
      .real()
      .positive()
      .def(0.1)
      .unit("s")
      .doc("bins of the mass flow time series");
  s.add("metrics.average_start")
      .real()
      .non_negative()
      .def(0.0)
      .unit("s")
      .doc("start of the time averages");
  s.add("metrics.average_end")
      .real()
      .positive()
      .def(1e300)
      .unit("s")
      .doc("end of the time averages");
}

MetricsSpec read_metrics(const Case& c, const BeltMachine& m) {
  MetricsSpec s;
  s.detection_offset = c.real("metrics.detection_offset");
  s.lateral_offset = c.real("metrics.lateral_offset");
  s.lateral_bins = static_cast<int>(c.integer("metrics.lateral_bins"));
  s.neighbour_window = c.real("metrics.neighbour_window");
  s.frame_interval = c.real("metrics.frame_interval");
  s.flow_interval = c.real("metrics.flow_interval");
  s.average_start = c.real("metrics.average_start");
  s.average_end = c.real("metrics.average_end");
  if (s.detection_offset <= -m.length || s.detection_offset >= m.bins_length)
    c.fail("metrics.detection_offset",
           "puts the detection line off the machine: it must be in (-belt.length, bins.length)");
  if (s.lateral_offset >= m.length)
    c.fail("metrics.lateral_offset", "must be less than belt.length");
  if (s.neighbour_window > m.length)
    c.fail("metrics.neighbour_window", "must be at most belt.length");
  if (s.average_end <= s.average_start)
    c.fail("metrics.average_end", "must be after metrics.average_start");
  return s;
}

std::pair<double, double> grain_extent(const nscd::GrainSystem& sys, Index i) {
  const nscd::Grains& g = sys.grains();
  if (g.shape[i] < 0) return {2 * g.radius[i], 2 * g.radius[i]};
  const nscd::ClusterShape& s = sys.shapes()[g.shape[i]];
  const Mat3 r = g.q[i].toRotationMatrix();
  double ylo = 1e300, yhi = -1e300, xlo = 1e300, xhi = -1e300;
  for (Index k = 0; k < s.size(); ++k) {
    const Vec3 c = r * s.offsets[k];
    ylo = std::min(ylo, c.y() - s.radii[k]);
    yhi = std::max(yhi, c.y() + s.radii[k]);
    xlo = std::min(xlo, c.x() - s.radii[k]);
    xhi = std::max(xhi, c.x() + s.radii[k]);
  }
  return {yhi - ylo, xhi - xlo};
}

double mean_nearest_distance(const std::vector<Vec3>& x) {
  if (x.size() < 2) return kNaN;
  double sum = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    double best = 1e300;
    for (std::size_t j = 0; j < x.size(); ++j)
      if (j != i) best = std::min(best, (x[i] - x[j]).squaredNorm());
    sum += std::sqrt(best);
  }
  return sum / double(x.size());
}

double normal_share(double a, double b, double mu, double sigma) {
  if (!(sigma > 0)) return (mu >= a && mu < b) ? 1.0 : 0.0;
  const double s = sigma * std::sqrt(2.0);
  return 0.5 * (std::erf((b - mu) / s) - std::erf((a - mu) / s));
}

namespace {

/// A CSV file, new or (ck not null) continuing the one saved under `prefix`.
CsvWriter csv(const std::filesystem::path& path, const std::vector<std::string>& columns,
              const CheckpointReader* ck, const std::string& prefix) {
  return ck ? CsvWriter(path, columns, *ck, prefix) : CsvWriter(path, columns);
}

}  // namespace

TransportMetrics::TransportMetrics(const std::filesystem::path& dir, const BeltMachine& machine,
                                   const MetricsSpec& spec, const CheckpointReader* ck,
                                   const std::string& files)
    : m_(machine),
      spec_(spec),
      dir_(dir),
      stream_(csv(dir / "stream.csv",
                  {"id", "class", "t", "x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "qw",
                   "qx", "qy", "qz", "extent_across", "extent_along", "mass"},
                  ck, files + "stream/")),
      neighbour_(csv(dir / "neighbour.csv", {"t", "n", "mean_min_distance"}, ck,
                     files + "neighbour/")),
      sections_(csv(dir / "sections.csv",
                    {"t", "n_1", "vx_1", "vy_1", "n_2", "vx_2", "vy_2", "n_3", "vx_3", "vy_3",
                     "n_4", "vx_4", "vy_4"},
                    ck, files + "sections/")) {}

#define SORTFLOW_METRICS_STATE(X)                                                      \
  X(prev_x_) X(flow_mass_) X(flow_n_) X(lateral_y_) X(next_frame_) X(window_mass_) \
      X(n_stream_) X(vx_sum_) X(vx2_sum_) X(vy2_sum_) X(nd_sum_) X(nd_frames_) X(sec_vx_) X(sec_n_)
#define SORTFLOW_CK_PUT(m) ck.put(prefix + #m, m);
#define SORTFLOW_CK_GET(m) ck.get(prefix + #m, m);

void TransportMetrics::save_state(CheckpointWriter& ck, const std::string& prefix,
                                  const std::string& files) const {
  SORTFLOW_METRICS_STATE(SORTFLOW_CK_PUT)
  stream_.save_state(ck, files + "stream/");
  neighbour_.save_state(ck, files + "neighbour/");
  sections_.save_state(ck, files + "sections/");
}

void TransportMetrics::restore_state(const CheckpointReader& ck, const std::string& prefix) {
  SORTFLOW_METRICS_STATE(SORTFLOW_CK_GET)
}

#undef SORTFLOW_CK_PUT
#undef SORTFLOW_CK_GET
#undef SORTFLOW_METRICS_STATE

void TransportMetrics::observe(const nscd::GrainSystem& sys, double t,
                               const std::function<int(Index)>& class_of) {
  const nscd::Grains& g = sys.grains();
  const double x_det = m_.length + spec_.detection_offset, x_lat = m_.length - spec_.lateral_offset;
  for (Index i = 0; i < g.size(); ++i) {
    const Index id = g.id[i];
    if (id >= Index(prev_x_.size())) prev_x_.resize(id + 1, kNaN);
    const double x0 = prev_x_[id], x1 = g.x[i].x();
    prev_x_[id] = x1;
    if (std::isnan(x0)) continue;
    if (x0 < x_lat && x1 >= x_lat) lateral_y_.push_back(g.x[i].y());
    if (!(x0 < x_det && x1 >= x_det)) continue;
    const auto [across, along] = grain_extent(sys, i);
    const auto& q = g.q[i];
    stream_.row({double(id), double(class_of(id)), t, g.x[i].x(), g.x[i].y(), g.x[i].z(),
                 g.v[i].x(), g.v[i].y(), g.v[i].z(), g.w[i].x(), g.w[i].y(), g.w[i].z(), q.w(),
                 q.x(), q.y(), q.z(), across, along, 1e3 * g.mass[i]});
    const auto bin = static_cast<std::size_t>(t / spec_.flow_interval);
    if (bin >= flow_mass_.size()) {
      flow_mass_.resize(bin + 1, 0.0);
      flow_n_.resize(bin + 1, 0);
    }
    flow_mass_[bin] += g.mass[i];
    ++flow_n_[bin];
    ++n_stream_;
    vx_sum_ += g.v[i].x();
    vx2_sum_ += g.v[i].x() * g.v[i].x();
    vy2_sum_ += g.v[i].y() * g.v[i].y();
    if (averaging(t)) window_mass_ += g.mass[i];
  }
  if (t + 1e-12 >= next_frame_) {
    frame(sys, t);
    next_frame_ += spec_.frame_interval;
  }
}

void TransportMetrics::frame(const nscd::GrainSystem& sys, double t) {
  const nscd::Grains& g = sys.grains();
  std::vector<Vec3> window;
  std::array<double, 4> n{}, vx{}, vy{};
  for (Index i = 0; i < g.size(); ++i) {
    const Vec3& x = g.x[i];
    if (x.x() >= m_.length - spec_.neighbour_window && x.x() <= m_.length) window.push_back(x);
    if (x.x() < 0 || x.x() >= m_.length || x.z() - g.radius[i] > kOnBelt) continue;
    const int k = std::min(3, static_cast<int>(4 * x.x() / m_.length));
    n[k] += 1;
    vx[k] += g.v[i].x();
    vy[k] += g.v[i].y();
  }
  const double nd = mean_nearest_distance(window);
  neighbour_.row({t, double(window.size()), nd});
  std::vector<double> row{t};
  for (int k = 0; k < 4; ++k) {
    row.insert(row.end(), {n[k], n[k] > 0 ? vx[k] / n[k] : kNaN, n[k] > 0 ? vy[k] / n[k] : kNaN});
    if (averaging(t)) {
      sec_vx_[k] += vx[k];
      sec_n_[k] += n[k];
    }
  }
  sections_.row(row);
  if (averaging(t) && !std::isnan(nd)) {
    nd_sum_ += nd;
    ++nd_frames_;
  }
}

std::vector<std::pair<std::string, double>> TransportMetrics::finish(double t_end) {
  {
    CsvWriter flow(dir_ / "mass_flow.csv", {"t_start", "t_end", "n", "mass_flow"});
    const auto n_bins = static_cast<std::size_t>(std::ceil(t_end / spec_.flow_interval - 1e-9));
    for (std::size_t b = 0; b < n_bins; ++b) {
      const double t0 = b * spec_.flow_interval, t1 = std::min(t_end, t0 + spec_.flow_interval);
      const double m = b < flow_mass_.size() ? flow_mass_[b] : 0.0;
      flow.row({t0, t1, double(b < flow_n_.size() ? flow_n_[b] : 0), 1e3 * m / (t1 - t0)});
    }
  }
  double mu = 0, sigma = 0;
  for (double y : lateral_y_) mu += y / lateral_y_.size();
  for (double y : lateral_y_) sigma += (y - mu) * (y - mu) / lateral_y_.size();
  sigma = std::sqrt(sigma);
  {
    CsvWriter lat(dir_ / "lateral.csv", {"y_lo", "y_hi", "count", "fraction", "normal_fraction"});
    const int nb = spec_.lateral_bins;
    const double w = m_.width / nb;
    for (int b = 0; b < nb; ++b) {
      const double a = -0.5 * m_.width + b * w, c = a + w;
      long count = 0;
      for (double y : lateral_y_) count += (y >= a && (y < c || (b == nb - 1 && y <= c)));
      const double frac = lateral_y_.empty() ? kNaN : double(count) / lateral_y_.size();
      lat.row(
          {a, c, double(count), frac, lateral_y_.empty() ? kNaN : normal_share(a, c, mu, sigma)});
    }
  }
  const double window = std::min(t_end, spec_.average_end) - spec_.average_start;
  const double ns = double(n_stream_);
  std::vector<std::pair<std::string, double>> out{
      {"stream_n", ns},
      {"mass_flow_mean_g_s", window > 0 ? 1e3 * window_mass_ / window : kNaN},
      {"stream_vx_mean", ns > 0 ? vx_sum_ / ns : kNaN},
      {"stream_vx_std",
       ns > 1 ? std::sqrt(std::max(0.0, vx2_sum_ / ns - std::pow(vx_sum_ / ns, 2))) : kNaN},
      {"stream_vy_rms", ns > 0 ? std::sqrt(vy2_sum_ / ns) : kNaN},
      {"lateral_n", double(lateral_y_.size())},
      {"lateral_mean_m", lateral_y_.empty() ? kNaN : mu},
      {"lateral_std_m", lateral_y_.empty() ? kNaN : sigma},
      {"neighbour_distance_mean_m", nd_frames_ > 0 ? nd_sum_ / nd_frames_ : kNaN}};
  for (int k = 0; k < 4; ++k)
    out.push_back(
        {"v_section_" + std::to_string(k + 1), sec_n_[k] > 0 ? sec_vx_[k] / sec_n_[k] : kNaN});
  return out;
}

}  // namespace sortflow::belt_sorter
