// The jig's published metrics (docs/CASES.md §1), computed from a snapshot of the grains.
//
// Conventions: y is vertical (height above the bottom grid, m); x and z horizontal; the
// tank occupies [0, W_x] × [0, H] × [0, W_z]. Species 0 is the light material, 1 the heavy.
//
// * layer composition: drawers stacked from the bottom (default 6 × 2.5 cm then 4 × 5 cm);
//   per layer the counts n_L, n_H of grain centres, the number fraction
//   x_L = n_L / (n_L + n_H), and the laboratory's mass-based estimate
//   x_L,m = (m_L/ρ_L) / (m_L/ρ_L + m_H/ρ_H) (m = the grain masses in the layer), which
//   equals the volume fraction of light grains and differs from x_L with polydispersity.
// * ρ̄_sup: Σm/ΣV of the grains whose centre is above the median centre height (the
//   upper half of the pile by count: robust against a few grains thrown up by a pulse).
// * ρ_int, ρ_ext: Σm/ΣV inside the central column Ω_int (the centred square of side
//   `interior_fraction` × the tank width; default 1/2) and outside it.
// * kinetic energy per species: Σ ½ m |v|² (J).
// * speed map: V_ij += w Σ_s exp(−((X_i−x_s)² + (Z_j−z_s)²)/h²)/(π h²) |v_s| V_s with weight
//   w = Δt / T_end per sample, on a n_x × n_z grid of cell centres (m/s · m³/m² = m²/s).
// * Pearson correlation of a simulated layer profile with a measured (height, x_L) list:
//   the simulated x_L of the layer containing each measured height.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/checkpoint.h"
#include "core/types.h"

namespace sortflow::jig {

/// What the metrics read of the grains.
struct GrainSnapshot {
  std::vector<Vec3> position;   ///< centre (of mass), m
  std::vector<Vec3> velocity;   ///< m/s
  std::vector<double> radius;   ///< m (a rigid cluster: d_eq / 2, the radius of its volume)
  std::vector<double> density;  ///< kg/m³
  std::vector<int> species;     ///< 0 light, 1 heavy
  std::size_t size() const { return position.size(); }
  double volume(std::size_t i) const;
  double mass(std::size_t i) const { return density[i] * volume(i); }
};

struct Layer {
  double bottom = 0, top = 0;  ///< m
  int n_light = 0, n_heavy = 0;
  double m_light = 0, m_heavy = 0;  ///< kg
  double x_count = 0;  ///< n_L / (n_L + n_H); NaN for an empty layer
  double x_mass = 0;   ///< (m_L/ρ_L) / (m_L/ρ_L + m_H/ρ_H); NaN for an empty layer
};

/// Layer edges from the bottom: `n_small` drawers of `small` then `n_large` of `large` (m).
std::vector<double> drawer_edges(int n_small = 6, double small = 0.025, int n_large = 4, double large = 0.05);

std::vector<Layer> layer_composition(const GrainSnapshot& g, const std::vector<double>& edges, double rho_light,
                                     double rho_heavy);

/// Σm/ΣV of the upper half (by count) of the grains; NaN without grains.
double upper_half_density(const GrainSnapshot& g);

struct InteriorExterior {
  double rho_int = 0, rho_ext = 0;  ///< kg/m³ (NaN if a region is empty)
  int n_int = 0, n_ext = 0;
};
/// Central column of side `fraction` × width, centred in the tank [0, wx] × [0, wz].
InteriorExterior interior_exterior(const GrainSnapshot& g, double wx, double wz, double fraction = 0.5);

/// Translational kinetic energy of each species (index 0 light, 1 heavy), J.
std::array<double, 2> kinetic_energy(const GrainSnapshot& g);

/// Time-averaged Gaussian-smoothed horizontal speed map per species.
class SpeedMap {
 public:
  SpeedMap(double wx, double wz, int nx, int nz, double h);
  /// Add one sample with weight dt / t_total.
  void add(const GrainSnapshot& g, double weight);
  const std::vector<double>& values(int species) const { return v_[species]; }
  int nx() const { return nx_; }
  int nz() const { return nz_; }
  double x_centre(int i) const { return (i + 0.5) * wx_ / nx_; }
  double z_centre(int j) const { return (j + 0.5) * wz_ / nz_; }
  /// CSV: x, z, V_light, V_heavy.
  void write_csv(const std::string& path) const;
  /// Checkpoints: the accumulated map.
  void save_state(CheckpointWriter& ck, const std::string& prefix) const {
    ck.put(prefix + "light", v_[0]);
    ck.put(prefix + "heavy", v_[1]);
  }
  void restore_state(const CheckpointReader& ck, const std::string& prefix) {
    ck.get(prefix + "light", v_[0]);
    ck.get(prefix + "heavy", v_[1]);
  }
  /// Multiplies every value by `f` (a restart with another run length: the weights are dt / t_total).
  void scale(double f) {
    for (auto& v : v_)
      for (double& x : v) x *= f;
  }

 private:
  double wx_, wz_, h_;
  int nx_, nz_;
  std::vector<double> v_[2];
};

/// Pearson correlation of two equally long series (NaN pairs skipped); NaN if < 2 pairs.
double pearson(const std::vector<double>& a, const std::vector<double>& b);

/// Simulated x_L (count based) at the measured heights: the value of the layer containing each.
std::vector<double> profile_at(const std::vector<Layer>& layers, const std::vector<double>& heights);

}  // namespace sortflow::jig
