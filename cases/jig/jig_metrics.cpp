#include "cases/jig/jig_metrics.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace sortflow::jig {

namespace {
constexpr double nan = std::numeric_limits<double>::quiet_NaN();
}

double GrainSnapshot::volume(std::size_t i) const { return 4.0 / 3.0 * M_PI * std::pow(radius[i], 3); }

std::vector<double> drawer_edges(int n_small, double small, int n_large, double large) {
  std::vector<double> e = {0.0};
  for (int i = 0; i < n_small; ++i) e.push_back(e.back() + small);
  for (int i = 0; i < n_large; ++i) e.push_back(e.back() + large);
  return e;
}

std::vector<Layer> layer_composition(const GrainSnapshot& g, const std::vector<double>& edges, double rho_light,
                                     double rho_heavy) {
  if (edges.size() < 2) throw std::invalid_argument("layer_composition: need at least two edges");
  std::vector<Layer> layers(edges.size() - 1);
  for (std::size_t k = 0; k + 1 < edges.size(); ++k) {
    layers[k].bottom = edges[k];
    layers[k].top = edges[k + 1];
  }
  for (std::size_t i = 0; i < g.size(); ++i) {
    double y = g.position[i].y();
    auto it = std::upper_bound(edges.begin(), edges.end(), y);
    if (it == edges.begin() || it == edges.end()) continue;  // below the grid or above the top drawer
    Layer& l = layers[std::distance(edges.begin(), it) - 1];
    if (g.species[i] == 0) {
      ++l.n_light;
      l.m_light += g.mass(i);
    } else {
      ++l.n_heavy;
      l.m_heavy += g.mass(i);
    }
  }
  for (auto& l : layers) {
    int n = l.n_light + l.n_heavy;
    l.x_count = n ? static_cast<double>(l.n_light) / n : nan;
    double vl = l.m_light / rho_light, vh = l.m_heavy / rho_heavy;
    l.x_mass = n ? vl / (vl + vh) : nan;
  }
  return layers;
}

double upper_half_density(const GrainSnapshot& g) {
  if (g.size() == 0) return nan;
  std::vector<std::size_t> order(g.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return g.position[a].y() < g.position[b].y(); });
  double m = 0, v = 0;
  for (std::size_t k = g.size() / 2; k < g.size(); ++k) {
    m += g.mass(order[k]);
    v += g.volume(order[k]);
  }
  return m / v;
}

InteriorExterior interior_exterior(const GrainSnapshot& g, double wx, double wz, double fraction) {
  InteriorExterior r;
  double hx = 0.5 * fraction * wx, hz = 0.5 * fraction * wz;
  double mi = 0, vi = 0, me = 0, ve = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    bool in = std::abs(g.position[i].x() - 0.5 * wx) <= hx && std::abs(g.position[i].z() - 0.5 * wz) <= hz;
    (in ? mi : me) += g.mass(i);
    (in ? vi : ve) += g.volume(i);
    (in ? r.n_int : r.n_ext) += 1;
  }
  r.rho_int = vi > 0 ? mi / vi : nan;
  r.rho_ext = ve > 0 ? me / ve : nan;
  return r;
}

std::array<double, 2> kinetic_energy(const GrainSnapshot& g) {
  std::array<double, 2> e{0, 0};
  for (std::size_t i = 0; i < g.size(); ++i) e[g.species[i] ? 1 : 0] += 0.5 * g.mass(i) * g.velocity[i].squaredNorm();
  return e;
}

SpeedMap::SpeedMap(double wx, double wz, int nx, int nz, double h) : wx_(wx), wz_(wz), h_(h), nx_(nx), nz_(nz) {
  v_[0].assign(static_cast<std::size_t>(nx) * nz, 0.0);
  v_[1].assign(static_cast<std::size_t>(nx) * nz, 0.0);
}

void SpeedMap::add(const GrainSnapshot& g, double weight) {
  const double inv_h2 = 1.0 / (h_ * h_), norm = 1.0 / (M_PI * h_ * h_);
  const double cut = 3.0 * h_;  // exp(-9) ≈ 1e-4: negligible beyond
  for (std::size_t s = 0; s < g.size(); ++s) {
    const double xs = g.position[s].x(), zs = g.position[s].z();
    const double w = weight * norm * g.velocity[s].norm() * g.volume(s);
    auto& v = v_[g.species[s] ? 1 : 0];
    int i0 = std::max(0, static_cast<int>((xs - cut) / wx_ * nx_)), i1 = std::min(nx_ - 1, static_cast<int>((xs + cut) / wx_ * nx_));
    int j0 = std::max(0, static_cast<int>((zs - cut) / wz_ * nz_)), j1 = std::min(nz_ - 1, static_cast<int>((zs + cut) / wz_ * nz_));
    for (int i = i0; i <= i1; ++i)
      for (int j = j0; j <= j1; ++j) {
        double dx = x_centre(i) - xs, dz = z_centre(j) - zs;
        v[static_cast<std::size_t>(i) * nz_ + j] += w * std::exp(-(dx * dx + dz * dz) * inv_h2);
      }
  }
}

void SpeedMap::write_csv(const std::string& path) const {
  std::ofstream out(path);
  out << "x,z,V_light,V_heavy\n";
  out.precision(8);
  for (int i = 0; i < nx_; ++i)
    for (int j = 0; j < nz_; ++j) {
      std::size_t k = static_cast<std::size_t>(i) * nz_ + j;
      out << x_centre(i) << "," << z_centre(j) << "," << v_[0][k] << "," << v_[1][k] << "\n";
    }
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  double sa = 0, sb = 0;
  int n = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    if (std::isfinite(a[i]) && std::isfinite(b[i])) {
      sa += a[i];
      sb += b[i];
      ++n;
    }
  if (n < 2) return nan;
  double ma = sa / n, mb = sb / n, cab = 0, caa = 0, cbb = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    if (std::isfinite(a[i]) && std::isfinite(b[i])) {
      cab += (a[i] - ma) * (b[i] - mb);
      caa += (a[i] - ma) * (a[i] - ma);
      cbb += (b[i] - mb) * (b[i] - mb);
    }
  if (caa <= 0 || cbb <= 0) return nan;
  return cab / std::sqrt(caa * cbb);
}

std::vector<double> profile_at(const std::vector<Layer>& layers, const std::vector<double>& heights) {
  std::vector<double> out;
  for (double h : heights) {
    double v = nan;
    for (const auto& l : layers)
      if (h >= l.bottom && h < l.top) v = l.x_count;
    out.push_back(v);
  }
  return out;
}

}  // namespace sortflow::jig
