// Rigid grains: spheres (3D) or disks (2D), polydisperse, stored as arrays (structure of
// arrays) so the solver and the coupling read contiguous data.
//
// Per grain i: position x (m), velocity v (m/s), angular velocity w (rad/s; only w.z is used
// in 2D), orientation q (unit quaternion; a rotation about z in 2D), radius r (m, > 0), mass m
// (kg), inverse mass, inverse moment of inertia (1/(kg m^2)), material index, a stable id
// (unique over the run, never reused) and the external force and torque of the current step
// (N, N m; held fixed over the sub-steps, set by the caller).
//
// Mass and inertia from density rho:
//   3D sphere: m = rho 4/3 pi r^3, I = 2/5 m r^2
//   2D disk  : m = rho pi r^2 (per unit thickness) or, with `mass_3d`, the sphere's m; I = m r^2/2
// (with mass_3d the disk keeps I = m r^2 / 2 of a disk: rolling gives 2/3 v0.)
//
// Rigid clusters (docs/MODEL.md §2.4; built by GrainSystem::add_cluster, 3D only): shape[i] is
// -1 for a sphere or the index k >= 0 of the grain's ClusterShape in GrainSystem::shapes();
// inv_inertia_body[i] the principal inverse moments (1/(kg m^2); (ii, ii, ii) for a sphere). For
// a cluster, radius is the shape's bounding radius, mass = rho V, inv_inertia = 1/(smallest
// moment) (not used by the cluster path) and q its orientation (body -> world: x_world = x +
// R(q) x_body). Both arrays are moved, permuted and removed with the others.
//
// Grains may be reordered (sort by cell, removal swaps with the last); `index_of(id)` maps
// an id to the current index. Insertion and removal never invalidate persistent contacts:
// contacts are matched by id pair (see ContactDetection).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <tuple>
#include <utility>
#include <vector>

#include "core/checkpoint.h"
#include "core/types.h"

namespace sortflow::nscd {

/// Mass of a grain of radius r and density rho in dimension dim (2: disk per unit thickness).
double grain_mass(int dim, double radius, double density, bool mass_3d = false);
/// Moment of inertia about a diameter (3D) or the z axis (2D).
double grain_inertia(int dim, double radius, double mass);

class Grains {
 public:
  explicit Grains(int dim = 3) : dim_(dim) {}
  int dim() const { return dim_; }
  Index size() const { return static_cast<Index>(x.size()); }

  /// Insert a grain (mass and inertia from the density); returns its id.
  Index add(const Vec3& pos, double radius, double density, int material,
            const Vec3& vel = Vec3::Zero(), const Vec3& omega = Vec3::Zero(), bool mass_3d = false);
  /// Insert with explicit mass and inertia.
  Index add_with_mass(const Vec3& pos, double radius, double mass, double inertia, int material,
                      const Vec3& vel = Vec3::Zero(), const Vec3& omega = Vec3::Zero());
  /// Remove the grain at index i (the last grain takes its place).
  void remove(Index i);
  /// Remove every grain for which pred(index) is true; returns the number removed.
  template <class Pred>
  Index remove_if(Pred pred) {
    Index n = 0;
    for (Index i = size() - 1; i >= 0; --i)
      if (pred(i)) {
        remove(i);
        ++n;
      }
    return n;
  }
  /// Reorder: new grain k is old grain perm[k].
  void permute(const std::vector<Index>& perm);
  /// Current index of a grain id, or -1 if removed.
  Index index_of(Index id) const {
    return id >= 0 && id < static_cast<Index>(index_of_id_.size()) ? index_of_id_[id] : -1;
  }
  /// Incremented by add and remove (not by permute): a changed revision forces a rebuild.
  std::uint64_t revision() const { return revision_; }
  /// Zero the external forces and torques.
  void clear_forces();
  double min_radius() const;
  double max_radius() const;
  /// The bounding box of the centres (lo, hi; size() >= 1).
  std::pair<Vec3, Vec3> bounding_box() const;
  double total_mass() const;
  /// Translational + rotational kinetic energy (J); a cluster's rotation with its principal
  /// moments.
  double kinetic_energy() const;
  /// Grains with shape >= 0.
  Index n_clusters() const { return n_clusters_; }

  // Arrays (public: the solver and the coupling read and write them directly).
  std::vector<Vec3> x, v, w;
  std::vector<Eigen::Quaterniond> q;
  std::vector<double> radius, mass, inv_mass, inv_inertia;
  std::vector<int> material;
  std::vector<Index> id;
  std::vector<Vec3> force, torque;
  std::vector<int> shape;              ///< -1: sphere; k >= 0: GrainSystem::shapes()[k]
  std::vector<Vec3> inv_inertia_body;  ///< principal inverse moments (1/(kg m^2))

  /// Make the last added grain a cluster of shape k with inverse principal moments
  /// inv_moments and orientation q (GrainSystem::add_cluster).
  void make_last_cluster(int k, const Vec3& inv_moments, const Eigen::Quaterniond& orientation);

  /// Checkpoints (core/checkpoint.h): every array, the ids' index, the revision
  /// (contact_nscd/nscd_checkpoint.cpp).
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

 private:
  /// f(a) for each per-grain array a above (the arrays remove() moves and shrinks).
  template <class F>
  void for_each_array(F&& f) {
    std::apply([&](auto&... a) { (f(a), ...); },
               std::tie(x, v, w, q, radius, mass, inv_mass, inv_inertia, material, id, force,
                        torque, shape, inv_inertia_body));
  }

  int dim_;
  std::uint64_t revision_ = 0;
  Index n_clusters_ = 0;
  std::vector<Index> index_of_id_;
};

}  // namespace sortflow::nscd
