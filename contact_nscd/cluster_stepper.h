// The general path of GrainSystem::step for systems with rigid clusters of spheres (docs/MODEL.md
// §2.1–2.4, issue 17). A system of spheres only never comes here (GrainSystem's sphere path,
// unchanged); with at least one cluster every grain is a body of this path (a sphere is a body
// with one member at its centre and the scalar inverse inertia).
//
// Per step(dt): n_sub = max(n_min, ceil(sub_step_factor v_max dt / r_min)) with r_min the
// smallest member radius and v_max = max_i |v_i| + |w_i| R_i + |F_i| dt / m_i (R_i the
// bounding radius: the fastest member point), h = dt / n_sub; per sub-step [t, t + h]:
//   1. obstacles moved to t; member spheres' world positions x_b + R(q_b) o_k; detection over
//      the members (ContactDetection on a member array, never permuted, pairs within one body
//      skipped; obstacles as for spheres) when the grains changed or the Verlet rule asks;
//      rows warm-started from the previous rows with the same (body id, member) pair (or (body
//      id, member, obstacle primitive));
//   2. free velocities: v^f = v + h F / m; spheres w^f = w + h T ii, clusters
//      free_rotation(q, w, T, I, h) (rigid_rotation.h: torque impulse + gyroscopic motion);
//   3. rows (cluster_contacts.h): contact point, normal, levers, the full Delassus block in the
//      contact frame, the law of the material pair as on the sphere path (u* = -g/h for an
//      open gap; an overlap beyond slop tol pushed out at (overlap - slop tol)/h; Newton
//      restitution for a contact closing within the step; Coulomb mu; rolling resistance
//      mu_r R*, R* = r_a r_b / (r_a + r_b) of the two members), impulses rescaled by h/h_prev;
//   4. solve_general_queue; budget out: the rows' impulses restored and the sub-step split
//      in two halves with tol/2 (at most max_splits times), then accepted with a warning;
//   5. x += h v^{n+1}; spheres q = advance_orientation(q, w, h); clusters q^{n+1} =
//      advance_orientation(q, w^{n+1}, h) and w = end_angular_velocity(...) (the momentum after
//      the contacts carried by the rotation).
// Overlap correction: velocity mode only (NscdSettings::overlap_correction is read as
// "velocity" on this path: the position corrector exists for spheres; see
// GrainSystem::overlap_mode_used). NscdSettings::solver, sort_by_cell, relax, queue_order,
// n_regions, min_rows_parallel do not apply (one serial FIFO queue, rows in detection order).
// Detection, the row update, free velocities and integration run in OpenMP loops from 2,048
// rows or bodies (n_threads), as on the sphere path: per row or body, so the answer does not
// depend on the thread count. 3D only.
#pragma once

#include <tuple>
#include <vector>

#include "contact_nscd/cluster_contacts.h"
#include "contact_nscd/cluster_shape.h"
#include "contact_nscd/contact_detection.h"
#include "contact_nscd/contact_law.h"
#include "contact_nscd/grains.h"
#include "contact_nscd/obstacles.h"
#include "contact_nscd/rigid_rotation.h"

namespace sortflow::nscd {

struct NscdSettings;
struct StepDiagnostics;
struct ContactRecord;

/// What the general path reads and advances (GrainSystem's state).
struct ClusterWorld {
  Grains& grains;
  Obstacles& obstacles;
  const ContactLawTable& laws;
  const NscdSettings& settings;
  const std::vector<ClusterShape>& shapes;
  double& t;
  double& h_prev;
  StepDiagnostics& diag;
};

class ClusterStepper {
 public:
  /// One step of dt (s): diag is reset and filled as GrainSystem::step does.
  void step(double dt, ClusterWorld& world);
  /// Sub-steps step(dt) would take now; v_obstacles (m/s): the finite obstacles' largest
  /// speed, counted as a grain's.
  static int n_substeps_for(double dt, const Grains& grains,
                            const std::vector<ClusterShape>& shapes, const NscdSettings& settings,
                            double v_obstacles = 0.0);
  /// The rows of the last sub-step with P_n > 0 (ids from `grains`).
  std::vector<ContactRecord> contact_network(const Grains& grains, double h_prev) const;
  const std::vector<GeneralRow>& rows() const { return rows_; }
  /// Checkpoints (contact_nscd/nscd_checkpoint.cpp): members, detection and rows.
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

 private:
  using Key = std::tuple<Index, int, Index, Index>;
  /// update_rows' per-row constants: the impulses' rescaling h/h_prev, the held overlap
  /// (slop tol, m).
  struct RowUpdate {
    double h, scale, slop;
  };
  void substep(ClusterWorld& w, double h, double tol, int depth);
  /// The member array (members_, member_body_, member_index_) from the grains.
  void make_members(const Grains& g, const std::vector<ClusterShape>& shapes);
  void place_members(const Grains& g, const std::vector<ClusterShape>& shapes);
  /// Obstacles to t, the members placed, detection rebuilt when the grains changed or the
  /// Verlet rule asks.
  void detect(ClusterWorld& w, double h);
  void rebuild(ClusterWorld& w);
  /// rebuild: the row of candidate c without its geometry; false for two members of one body.
  bool row_of(const Candidate& c, const Obstacles& obs, GeneralRow& row) const;
  /// rebuild: the old row with the key of row r, or -1 (same_grains: among the old rows of its
  /// body a, by bodies and members; otherwise a binary search in sorted_old_, by grain ids).
  Index old_row_of(Index r, bool same_grains) const;
  void free_velocity(ClusterWorld& w, double h);
  /// The rows' geometry, blocks (those that may press) and law terms for the sub-step of h;
  /// with `save`, their impulses before (p_save_, m_save_: a split restores them).
  void update_rows(ClusterWorld& w, double h, double tol, bool save);
  /// update_rows: contact point, normal and frame, gap, levers, u_b and validity of row c;
  /// returns the material of b.
  int row_geometry(GeneralRow& c, const ClusterWorld& w, double h) const;
  /// update_rows: the law's terms of a valid row c (mu, u*, rolling resistance) and its
  /// rescaled warm start.
  void set_law_terms(GeneralRow& c, const PairLaw& law, const Grains& g,
                     const RowUpdate& u) const;
  Key key_of(const GeneralRow& r, const Grains& g) const;
  SolveResult solve(const ClusterWorld& w, double h, double tol);
  void finish_and_integrate(ClusterWorld& w, double h);
  static double v_max(const Grains& g, double dt);

  Grains members_{3};
  std::vector<Index> member_body_;
  std::vector<int> member_index_;
  std::vector<Index> member_start_;  ///< grain i's members: member_start_[i] .. [i + 1] - 1
  ContactDetection detection_;
  std::uint64_t revision_seen_ = ~std::uint64_t(0);
  double alert_ = 0.0;
  std::vector<Candidate> candidates_;
  std::vector<GeneralRow> rows_, old_rows_;
  std::vector<Key> row_keys_, old_keys_;  ///< per row: (id a, member a, id b | -1 - kind,
                                          ///< member b | prim), at its build
  std::vector<std::pair<Key, Index>> sorted_old_;  ///< old keys sorted (grains changed)
  std::vector<Index> offsets_, body_rows_, old_offsets_, old_body_rows_;  ///< rows of a body
  std::vector<Index> obstacle_rows_;  ///< rows with an obstacle, in row order
  std::vector<GeneralBody> bodies_;
  std::vector<FreeRotation> free_;
  std::vector<Vec3> p_save_, m_save_;  ///< rows' P, M before the sub-step (splitting)
  GeneralWork work_;
};

}  // namespace sortflow::nscd
