// The sorter's mass-flow feed (feed.kind = "mass_flow", docs/CASES.md "belt_sorter"): premixed
// material generated at a set rate in an inlet box above the slide.
//
// The material is a mix of classes; a class is a material with a mass fraction f_k and either
// a diameter distribution (spheres) or shapes (rigid clusters of [shapes.*], at their own size).
// Generation: the feed owes m_owed(t) = R (min(t, t_end) - t_start) - M_fed(t) (R the rate, kg/s);
// the next grain is drawn in advance (its class the one furthest behind its share,
// argmax_k f_k M_fed - M_k, so the mix holds to one grain; its diameter, shape and orientation
// from a seeded generator) and inserted when m_owed >= its mass m, at a uniformly random centre
// in the inlet box shrunk by its bounding radius where it overlaps no grain already there
// (bounding spheres, a gap of 1e-3 of the radius), with velocity v0 and no spin. A grain that finds
// no free place in `attempts` tries waits for the next call. So 0 <= m_owed < m after every call
// while the inlet has room: the fed mass is R t to within one grain (at 20 g/s over 10 s of 4-8 mm
// brick, 0.7 g in 200 g: 0.35 %).
//
// Restarts (docs/RESTART.md): save_state / restore_state keep the generator's state, the grain
// drawn next (the pending insertion: class, shape, size, mass, orientation), the fed counts and
// masses (total and per class) and the class of every grain id fed; the classes and the inlet are
// built again from the case.
//
// Diameter distributions (a number distribution of the sphere diameter, m): "uniform" in
// [d_min, d_max]; "normal" of mean and standard deviation, truncated to [d_min, d_max] (redrawn).
//
// Keys (unit, default):
//   [feed]           kind ("mass_flow"; "vibrating": vibrating_feed.h), rate (g/s, 20, > 0),
//                    t_start (s, 0), t_end (s, 1e300), inlet_lo, inlet_hi (m, required for
//                    mass_flow: the inlet box), velocity (m/s, [0, 0, 0]),
//                    attempts (50: tries per grain and call)
//   [classes.<name>] material (required, a [materials.*] table), mass_fraction (required,
//                    (0, 1], the fractions sum to 1), diameter = [min, max] (m; spheres),
//                    distribution ("uniform" | "normal"), diameter_mean, diameter_std (m; normal,
//                    default the middle of the range and a quarter of it), shape (a [shapes.*]
//                    name; default the material's shape keys, none: spheres)
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "contact_nscd/grain_system.h"
#include "core/case_file.h"
#include "core/checkpoint.h"
#include "core/case_schema.h"
#include "core/types.h"

namespace sortflow::belt_sorter {

struct FeedClass {
  std::string name;
  int material = 0;     ///< index in the ContactLawTable
  double density = 0;   ///< kg/m^3
  double fraction = 1;  ///< mass fraction
  bool normal = false;  ///< diameter distribution normal (else uniform)
  double d_min = 0.004, d_max = 0.008, d_mean = 0.006, d_std = 0.001;  ///< m
  std::vector<int> shapes;  ///< cluster shapes (indices in GrainSystem::shapes()); empty: spheres
  std::vector<double> cumulative;  ///< their cumulative number fractions
};

struct FeedInlet {
  Vec3 lo = Vec3::Zero(), hi = Vec3::Ones();  ///< the inlet box (m)
  double rate = 0.02;                         ///< kg/s
  double t_start = 0, t_end = 1e300;          ///< s
  Vec3 velocity = Vec3::Zero();               ///< m/s
  int attempts = 50;
};

class MassFlowFeed {
 public:
  /// `sys` must hold the classes' shapes (their volumes and bounding radii are read here).
  MassFlowFeed(std::vector<FeedClass> classes, const FeedInlet& inlet, std::uint64_t seed,
               const nscd::GrainSystem& sys);
  /// Insert the grains owed at time t (s); returns how many.
  int feed(nscd::GrainSystem& sys, double t);
  double fed_mass() const { return fed_mass_; }
  long fed_count() const { return fed_count_; }
  /// Mass fed per class (kg).
  const std::vector<double>& class_mass() const { return class_mass_; }
  const std::vector<FeedClass>& classes() const { return classes_; }
  /// The class of a grain id (-1: not from the feed).
  int class_of(Index id) const {
    return id >= 0 && id < Index(class_of_.size()) ? class_of_[id] : -1;
  }
  /// The largest bounding radius of any grain the feed makes (m).
  double max_radius() const { return max_radius_; }
  /// The feed's state under `prefix` (see the header comment).
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  /// The state saved by save_state; InputError naming the checkpoint if its classes differ.
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

 private:
  struct Next {
    int cls = 0, shape = -1;
    double radius = 0, mass = 0;  ///< bounding radius (m), mass (kg)
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  };
  Next draw();
  bool place(nscd::GrainSystem& sys, const Next& n);

  std::vector<FeedClass> classes_;
  FeedInlet inlet_;
  std::mt19937_64 rng_;
  std::vector<double> shape_volume_, shape_radius_;
  Next next_;
  double fed_mass_ = 0, max_radius_ = 0;
  long fed_count_ = 0;
  std::vector<double> class_mass_;
  std::vector<int> class_of_;
};

void declare_feed_keys(CaseSchema& s);
/// Checks the [feed] and [classes.*] keys (fractions summing to 1, known materials and
/// shapes, diameters); `shapes` the case's shapes (read_shapes). Returns the largest bounding
/// radius of the feed's grains (m).
double check_feed(const Case& c, const std::vector<nscd::ClusterShape>& shapes);
/// The [feed] inlet of a mass_flow feed (InputError without inlet_lo, inlet_hi).
FeedInlet read_inlet(const Case& c);
/// The feed of the case's classes into `sys` (its materials and shapes already added) at `inlet`.
MassFlowFeed read_feed(const Case& c, nscd::GrainSystem& sys, const FeedInlet& inlet);

}  // namespace sortflow::belt_sorter
