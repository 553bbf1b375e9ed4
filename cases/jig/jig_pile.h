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
//
// At rest (issue 22): the deposition stops when the kinetic energy per grain (translation and
// rotation), E_k = Σ (½ m |v|² + ½ ω·I ω) / N, has stayed below
//   E_rest = rest_energy · m̄ g tol
// for rest_time (m̄ the mean grain mass, g = 9.81 m/s², tol the deposition's NSCD tolerance):
// m̄ g tol is the energy a mean grain gains falling through the contact tolerance, the scale
// below which the contact solve cannot tell a grain's motion from its own correction. With the
// velocity-level push-out ("velocity" overlap correction) every overlap the tolerance leaves is
// removed at a speed ~ tol/Δt, a kinetic energy ½ m̄ (tol/Δt)² ≈ 0.13 m̄ g tol for each grain so
// pushed at tol = 1e-5 m, Δt = 2 ms: the full pile agitated so ran to its 4-s limit; held
// overlaps with the position-level correction reach 0.01 m̄ g tol, near their own floor (one
// quarter seed of three did not by 4 s: docs/PERFORMANCE.md, the jig's deposition).
// rest_time (0.1 s) is about twice the time a grain takes to fall by its diameter from rest
// (√(2 d/g) = 45 ms at d = 1 cm): a grain that has begun to topple would gain more than E_rest
// within it. settle_tol > tol (optional) lets the lattice collapse at a coarser tolerance, the
// costly part of a deposition: it is used until E_k, having risen above m̄ g settle_tol (the
// grains carry more energy than a fall through that tolerance), falls below it, then tol; the
// rest criterion counts from the switch.
// max_time is a safety stop only: reaching it the report says "not at rest" and the
// runner warns. rest = "rms_speed" keeps the criterion of earlier versions (the RMS speed below
// rest_speed after 0.2 s, or max_time) and with it their pile keys, so their cached piles are
// found again.
//
// Rigid clusters (issue 17): a species whose material has shapes (materials.<name>.shape, or
// shapes + shape_fractions; shape_keys.h) is a bed of clusters instead: each grain's shape is
// drawn by the fractions (the count again follows from the mass, m = ρ V_shape), it is placed
// at a lattice site at a uniformly random orientation (seeded), the lattice spacing 1.06 × the
// largest of d_max and the shapes' bounding diameters so that no two bounding spheres overlap.
// Such a pile is saved with the columns x, y, z, radius, species, shape, qw, qx, qy, qz (x the
// centre of mass, radius the bounding radius, shape the shape's name or "-" for a sphere, q the
// orientation body -> world); a file of five columns is a pile of spheres. The pile key then
// also encodes each species' shapes (names, fractions and member spheres), so a pile of spheres
// is never reused for clusters, nor one of other shapes. A pile of spheres only keeps its key,
// its file and its deposition exactly as before.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "contact_nscd/cluster_shape.h"
#include "contact_nscd/shape_keys.h"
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
  double max_time = 4.0;         ///< safety stop of the deposition, s (not at rest when reached)
  std::string rest = "rms_speed";  ///< rest criterion: rms_speed (earlier versions) | energy
  double rest_speed = 0.005;     ///< rms_speed: at rest when the RMS grain speed is below, m/s
  double rest_energy = 0.01;     ///< energy: E_rest as a fraction of m̄ g tol (-)
  double rest_time = 0.1;        ///< energy: time E_k must stay below E_rest, s
  double tol = 1e-5;             ///< NSCD interpenetration tolerance of the deposition, m
  double settle_tol = 0.0;       ///< energy: a coarser NSCD tolerance while E_k > m̄ g settle_tol, m (0: off)
  double slop = 0.0;             ///< NSCD held overlap (fraction of tol) of the deposition
  double requeue = 1.0;          ///< NSCD requeue threshold (fraction of the tolerance)
  std::string overlap_correction = "velocity";  ///< NSCD overlap correction: velocity | position
  bool regions = false;          ///< NSCD region-parallel solve (2 regions, from 8,192 rows)
  /// Rigid clusters: the case's shapes (read_shapes order; empty when both species are
  /// spheres) and each species' shapes and number fractions (empty: spheres of [d_min, d_max]).
  std::vector<nscd::ClusterShape> shapes;
  nscd::MaterialShapes light_shapes, heavy_shapes;
  const nscd::MaterialShapes& species_shapes(int s) const { return s == 0 ? light_shapes : heavy_shapes; }
  bool has_clusters() const { return !light_shapes.empty() || !heavy_shapes.empty(); }
};

struct Pile {
  std::vector<Vec3> x;        ///< centre (of mass), m
  std::vector<double> radius; ///< m (a cluster's bounding radius)
  std::vector<int> species;   ///< 0 light, 1 heavy
  std::vector<int> shape;     ///< -1 sphere; k >= 0: PileSpec::shapes[k] (a cluster)
  std::vector<Eigen::Quaterniond> q;  ///< orientation, body -> world (identity for a sphere)
  std::size_t size() const { return x.size(); }
  double height() const;     ///< max(y + r)
  bool has_clusters() const;
};

/// The state of a deposition after a step (the last one: its outcome).
struct DepositStatus {
  long step = 0;               ///< steps taken
  double t = 0;                ///< simulated time, s
  double v_rms = 0;            ///< RMS grain speed, m/s
  double ke_per_grain = 0;     ///< E_k, J
  double ke_rest = 0;          ///< E_rest (energy criterion), J
  double tol = 0;              ///< NSCD tolerance of the step, m
  double below_since = -1;     ///< time E_k has stayed below E_rest since, s (-1: above)
  bool at_rest = false;        ///< the criterion holds (false at the end: stopped at max_time)
  int substeps = 0;            ///< sub-steps of the last step
  long pops = 0;               ///< contact local solves of the last step
};
/// One row per step: the deposition's history, and its wall time (s).
struct DepositReport {
  std::vector<DepositStatus> history;
  double wall_s = 0;
  const DepositStatus& last() const { return history.back(); }
};
using DepositProgress = std::function<void(const DepositStatus&)>;

/// E_rest of the energy criterion (J): rest_energy · m̄ g tol, m̄ the mean mass of the grains
/// the spec draws.
double rest_energy_threshold(const PileSpec& spec);

/// The grains of each species drawn until its mass is reached (deterministic in the seed):
/// spheres' radii uniform in [d_min, d_max] / 2, or clusters' shapes by the species' fractions
/// (shape -1 for a sphere, radius then the shape's bounding radius).
void draw_grains(const PileSpec& spec, std::vector<double>& radius, std::vector<int>& species,
                 std::vector<int>& shape);
/// Deposit a pile; `progress` is called after every step (may be empty); `report` (may be
/// null) receives the history. std::invalid_argument on a spec of unknown choices.
Pile deposit_pile(const PileSpec& spec, const DepositProgress& progress = {}, DepositReport* report = nullptr);
/// A file name that identifies the spec ("pile_inverse_s1_<hash>.csv").
std::string pile_key(const PileSpec& spec);
/// `shape_names`: the names of PileSpec::shapes (written for the clusters; needed when the
/// pile has clusters). std::runtime_error on a file that cannot be read or written, or a
/// shape name that is not in `shape_names`.
void save_pile(const std::filesystem::path& path, const Pile& pile,
               const std::vector<std::string>& shape_names = {});
Pile load_pile(const std::filesystem::path& path, const std::vector<std::string>& shape_names = {});
/// Load the cached pile of this spec from `dir`, or deposit and save it (atomically); `report`
/// is filled only when it deposits.
Pile cached_pile(const std::filesystem::path& dir, const PileSpec& spec, bool* generated = nullptr,
                 const DepositProgress& progress = {}, DepositReport* report = nullptr);

}  // namespace sortflow::jig
