// Initial piles of the jig (docs/CASES.md §1): a binary bed of spheres with diameters uniform
// in [d_min, d_max], the number of grains of each species following from its prescribed
// mass, deposited under gravity (dry, inelastic, Coulomb friction) from a loose lattice
// until at rest, in the tank [0, W_x] × [0, ∞) × [0, W_z] (y up).
//
// Configurations: "inverse" (every light grain below every heavy grain at the start of the
// deposition) or "mixed" (random order). The pile depends only on its PileSpec (seeded,
// deterministic), so it is generated once, saved as CSV (x, y, z, radius, species) under a
// name that encodes the spec (pile_key) and reused by every variant of a sweep; a set of
// seeds gives a set of deposits for error bars.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/types.h"

namespace sortflow::jig {

struct PileSpec {
  double width_x = 0.33, width_z = 0.33;  ///< tank, m
  double d_min = 0.009, d_max = 0.011;     ///< diameters, m
  double rho_light = 2500, rho_heavy = 3670;  ///< kg/m³
  double mass_light = 14.392, mass_heavy = 19.300;  ///< kg of each species
  std::string configuration = "inverse";  ///< inverse | mixed
  std::uint64_t seed = 1;
  double friction = 0.5;         ///< deposition friction, grains and walls
  double dt = 2e-3;              ///< deposition time step, s
  double max_time = 4.0;         ///< deposition stops at rest or after this time, s
  double rest_speed = 0.005;     ///< at rest when the RMS grain speed is below, m/s
  double tol = 1e-5;             ///< NSCD interpenetration tolerance of the deposition, m
  double slop = 0.0;             ///< NSCD held overlap (fraction of tol) of the deposition
  double requeue = 1.0;          ///< NSCD requeue threshold (fraction of the tolerance)
};

struct Pile {
  std::vector<Vec3> x;
  std::vector<double> radius;
  std::vector<int> species;  ///< 0 light, 1 heavy
  std::size_t size() const { return x.size(); }
  double height() const;     ///< max(y + r)
};

/// The radii of each species drawn until its mass is reached (deterministic in the seed).
void draw_radii(const PileSpec& spec, std::vector<double>& radius, std::vector<int>& species);
/// Deposit a pile; `progress(t, v_rms)` is called after every step (may be empty).
Pile deposit_pile(const PileSpec& spec, const std::function<void(double, double)>& progress = {});
/// A file name that identifies the spec ("pile_inverse_s1_<hash>.csv").
std::string pile_key(const PileSpec& spec);
void save_pile(const std::filesystem::path& path, const Pile& pile);
Pile load_pile(const std::filesystem::path& path);
/// Load the cached pile of this spec from `dir`, or deposit and save it (atomically).
Pile cached_pile(const std::filesystem::path& dir, const PileSpec& spec, bool* generated = nullptr,
                 const std::function<void(double, double)>& progress = {});

}  // namespace sortflow::jig
