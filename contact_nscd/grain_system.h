// GrainSystem: grains, obstacles and contact laws advanced in time by Moreau–Jean
// non-smooth contact dynamics (docs/MODEL.md §2.1–2.3). This is the API the coupling drives.
//
// One call step(dt) (dt: the caller's step, e.g. the fluid step, s):
//   n_sub = max(n_min, ceil(8 v_max dt / r_min)),  h = dt / n_sub
//   (v_max = max_i |v_i| + |F_i| dt / m_i, and at least the speed of a moving plate, wall or
//   cylinder, so neither moves more than ~r_min/8 per sub-step),
// then per sub-step [t, t+h], θ = 1 (velocity level, implicit in the contact impulses):
//   1. obstacles moved to t; candidates rebuilt if the Verlet rule asks (ContactDetection);
//   2. free velocity   v^f = v^n + h M^-1 F_ext  (F_ext = grains().force/torque, held fixed
//                      over the sub-steps; the caller puts gravity and the fluid force there);
//   3. contact rows: gap g, normal, Delassus block, law of the material pair, target normal
//      velocity u* = -g/h (inelastic) or, with restitution e and a contact closing within
//      the step (g + h U_n^f <= 0), u* = max(-g/h, -e U_n^-) with U_n^- the velocity at t;
//      warm start P = P_prev h/h_prev;
//   4. solve v^{n+1} = v^f + M^-1 Σ H_c^T P_c with the chosen solver ("queue" by default);
//      if the budget runs out: restore, split h in two halves with tol/2 (at most max_splits
//      times), then accept with a warning;
//   5. x^{n+1} = x^n + h v^{n+1} (+ dx of the position correction, overlap_correction =
//      "position"); q^{n+1} = exp(h w^{n+1}) q^n.
// Rigid clusters (docs/MODEL.md §2.4, 3D only): add_shape registers a ClusterShape,
// add_cluster inserts a grain of that shape. A system with at least one cluster steps on the
// general path (cluster_stepper.h: member-sphere detection, rows with full 3×3 Delassus
// blocks, the general queue solve, the rigid-body rotation of rigid_rotation.h); a system of
// spheres only takes the sphere path described here, unchanged. The general path has the
// velocity overlap mode only: overlap_mode_used() says which mode a step uses ("position"
// asked for a cluster system acts as "velocity"); rows() is the sphere path's (empty for a
// cluster system: contact_network() covers both).
// Grain indices may change during step() (sort by cell; see Grains::index_of); forces are
// permuted with the grains. Insertion/removal between steps is detected (Grains::revision)
// and contacts are re-matched by grain id, so warm starts survive.
//
// Settings (unit, default, range):
//   n_min               minimum sub-steps per step (-, 1, >= 1)
//   sub_step_factor     the 8 of the rule (-, 8, > 0)
//   tol                 interpenetration tolerance (m, 1e-6, > 0)
//   max_pops_per_contact work budget per sub-step (-, 400, > 0; GS: sweeps). A deposition in a
//                       box ~10 grains deep needs 50-150 pops per contact per sub-step while
//                       layers land (bench_contact_deposit); a split keeps du_tol = tol/h, so
//                       it rarely rescues such a step and a budget of 100 made the deposition
//                       ~3x slower (splits and warnings) than 400
//   max_splits          step splittings before accepting with a warning (-, 3, >= 0)
//   alert               alert distance of detection (m, 0 = 0.25 r_min, >= 0)
//   solver              "queue" | "gauss_seidel" (registry contact_solvers())
//   sort_by_cell        reorder grains by cell at each rebuild (true)
//   n_threads           OpenMP threads (0: OpenMP default): detection, rows, free velocities,
//                       integration and diagnostics run in parallel, the queue solve serially
//                       unless min_rows_parallel says otherwise
//   min_rows_parallel   the region-parallel queue solve (n_regions slabs of grains) from
//                       this many rows (default: never; case key
//                       parallel_solve = "regions": kParallelSolveRows, nscd_keys.h). The
//                       22,000-grain bench pile on 2 threads, position mode (the correction by
//                       regions too), 2 regions: 4.6 s per simulated second, 1.7x the same
//                       trajectory on one thread; in velocity
//                       mode it does not come to rest in the regions' visiting order (4.2 pops
//                       per row). The answer depends on the number of regions (the visiting
//                       order does), never on the threads or on timing
//                       (docs/PERFORMANCE.md contact_pile; test_contact_pile covers it)
//   n_regions           regions of that solve (0: one per OpenMP thread, 1: none, >= 2: that
//                       many whatever the thread count, several to a thread if need be; case key
//                       `regions`, default 2, so that a case gives the same answer on any
//                       machine and in a sweep's jobs)
//   relax               over-relaxation omega of the normal impulse in the serial queue solver
//                       (-, 1, [1, 2); the region-parallel queue uses 1); same fixed point, fewer
//                       pops at tight tolerances (test_contact_pile: -45 % at tol 1e-13; the
//                       22,000-grain bench at 1e-6 with bottom_up: -9 % to -21 %, at 1e-5: +-10 %).
//                       With friction, convergence for omega > 1 is not guaranteed: opt-in
//   slop                held overlap as a fraction s of tol (-, 0, [0, 0.9]): an overlap below
//                       s tol is held (u* = 0) instead of pushed out at gap/h, a deeper one is
//                       pushed back to s tol, and the solve's tolerance is (1 - s) tol, so the
//                       end-of-step interpenetration stays <= tol. Removes the push-out kicks
//                       that keep a resting pile busy (the velocity-level push-out stays in
//                       the grains as kinetic energy)
//   requeue             requeue threshold as a fraction of the solve's tolerance (-, 1,
//                       [0.05, 1]); the acceptance (check pass) stays at the tolerance. With
//                       slop 0.5 and requeue 0.2, the 22,000-grain pile of bench_contact_pile
//                       (22 layers) comes to rest at tol 1e-5 (KE 1e-2 -> 6e-6 J) and its
//                       settled steps cost 1.0 pop per row instead of 10.8; a deep pile needs the
//                       small requeue (0.6 settles a 10 x 10 column but not 19 x 19 or 33 x 33
//                       grains wide): docs/PERFORMANCE.md contact_pile. The grains runner uses
//                       0.5 and 0.2 by default; the library, coupled and jig runners 0 and 1
//   check_friction      the queue's check pass also requires the Coulomb law to hold to tol/h
//                       (ContactProblem::check_friction), not only the normal law (true). Without
//                       it the slip a pop leaves below the requeue threshold is never corrected:
//                       at tol 1e-5 none of three 22,000-grain bench piles (seeds 1-3) came to
//                       rest, with it two did (docs/PERFORMANCE.md contact_pile)
//   overlap_correction  where the overlaps the tolerance leaves are removed: "velocity"
//                       (default) pushes an overlap beyond the slop out in the velocity solve
//                       (u* = (overlap - s tol)/h), so the push-out stays in the grains as a
//                       velocity ~ tol/h; "position" only holds overlaps there (u* = 0) and, after
//                       the solve, moves the grains so that every overlap beyond
//                       L = tol - 2 tol_c is brought back to s tol while the others may deepen up
//                       to L (PositionCorrector, accuracy tol_c = 0.1 (1 - s) tol; the velocities
//                       are not changed). End-of-step overlaps stay <= tol either way. On the
//                       22,000-grain bench pile at tol 1e-5 (slop 0.5, requeue 0.2) "position" kept
//                       the settled pile near rest for all three lattice seeds (1.12-1.28 pops per
//                       row), "velocity" rests two of them (1.01-1.02) and not the third (4.2): a
//                       settled step costs about the same whatever the trajectory
//                       (docs/PERFORMANCE.md contact_pile). The grains runner uses "position",
//                       the coupled and jig runners "velocity" (their validations were run with it)
//   queue_order         initial queue order: "rows" (cell order, default), "bottom_up" (deepest
//                       rows along the mean external force first), "top_down"; computed at each
//                       rebuild. The order matters for coming to rest: the 22,000-grain bench
//                       pile rests in row order (1.0 pop per row), not with the rows visited
//                       as two interleaved streams (0, n/2, 1, n/2 + 1, ...: 3.6 pops per row)
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "contact_nscd/cluster_shape.h"
#include "contact_nscd/contact_detection.h"
#include "contact_nscd/contact_law.h"
#include "contact_nscd/contact_problem.h"
#include "contact_nscd/grains.h"
#include "contact_nscd/obstacles.h"
#include "contact_nscd/position_correction.h"
#include "contact_nscd/queue_solver.h"

namespace sortflow::nscd {

struct NscdSettings {
  int n_min = 1;
  double sub_step_factor = 8.0;
  double tol = 1e-6;
  double max_pops_per_contact = 400.0;
  int max_splits = 3;
  double alert = 0.0;
  std::string solver = "queue";
  bool sort_by_cell = true;
  int n_threads = 0;
  Index min_rows_parallel = std::numeric_limits<Index>::max();
  int n_regions = 0;
  double relax = 1.0;
  double requeue = 1.0;
  double slop = 0.0;
  bool check_friction = true;
  std::string queue_order = "rows";
  std::string overlap_correction = "velocity";
};

/// The regions the region-parallel solve makes with `threads` OpenMP threads (s.n_regions,
/// or one per thread when it is 0; below 2: no regions).
inline int region_count(const NscdSettings& s, int threads) {
  return s.n_regions > 0 ? s.n_regions : threads;
}

/// The sub-steps of a step of dt (s): n_sub = max(n_min, ceil(sub_step_factor v_max dt /
/// r_min)), at most 1e6; n_min (at least 1) when r_min <= 0. v_max (m/s): the fastest grain
/// point (GrainSystem: |v| + |F| dt / m; the general path adds |w| R); r_min (m): the smallest
/// grain (member) radius. Both paths of GrainSystem::step use it.
int substep_count(double dt, double v_max, double r_min, const NscdSettings& s);

class ClusterStepper;

/// Per-step diagnostics (accumulated over the sub-steps of the last step()).

struct StepDiagnostics {
  Index n_grains = 0;
  Index n_candidates = 0;  ///< rows of the last sub-step
  Index n_contacts = 0;    ///< rows with P_n > 0 at the last sub-step
  long pops = 0;           ///< local solves, all sub-steps
  long sweeps = 0;         ///< solver sweeps, all sub-steps (GS sweeps; queue: check passes, or
                           ///< rounds of parallel region phase + serial interface phase)
  long checked = 0;        ///< rows the queue's check passes evaluated, all sub-steps
  double pops_per_contact = 0.0;    ///< pops / (rows * solves)
  double max_interpenetration = 0;  ///< max over rows of -(g + h U_n) at step end (m)
  long position_pops = 0;           ///< local solves of the position correction, all sub-steps
  long position_rows = 0;  ///< rows queued at the start of the position corrections (overlap
                           ///< beyond the limit L), all sub-steps
  int n_substeps = 0;      ///< accepted sub-steps (after splitting)
  int n_splits = 0;        ///< budget failures that split a sub-step
  int n_warnings = 0;      ///< sub-steps accepted with the budget exhausted
  long n_rebuilds = 0;     ///< detection rebuilds during the step
  SolveStatus status = SolveStatus::converged;  ///< budget_exhausted if any warning
  std::vector<Vec3> group_force;                ///< mean contact force on each obstacle group (N)
  // wall time of the phases during the step (s)
  double time_detection = 0, time_rows = 0, time_solve = 0, time_integrate = 0;
  /// CPU time of the calling thread in the solve phase (s): with one thread, the solve's cost
  /// without the time the thread spent descheduled on a loaded machine
  double cpu_time_solve = 0;
};

/// One contact for output (the contact network).
struct ContactRecord {
  Index id_a = -1, id_b = -1;  ///< grain ids (id_b = -1: obstacle)
  int group = -1;              ///< obstacle group (id_b = -1)
  Vec3 point, normal;          ///< contact point, normal from b to a
  double normal_force = 0;     ///< P_n / h (N)
  Vec3 force;                  ///< P / h on a (N)
};

class GrainSystem {
 public:
  explicit GrainSystem(int dim, NscdSettings settings = {});
  ~GrainSystem();
  GrainSystem(GrainSystem&&) noexcept;
  GrainSystem& operator=(GrainSystem&&) noexcept;
  int dim() const { return dim_; }
  Grains& grains() { return grains_; }
  const Grains& grains() const { return grains_; }
  Obstacles& obstacles() { return obstacles_; }
  const Obstacles& obstacles() const { return obstacles_; }
  ContactLawTable& laws() { return laws_; }
  const NscdSettings& settings() const { return settings_; }
  NscdSettings& settings() { return settings_; }

  /// Advance by dt (s) with the external forces in grains().force / torque.
  void step(double dt);
  /// Sub-steps step(dt) would take now.
  int n_substeps_for(double dt) const;
  double time() const { return t_; }
  void set_time(double t) { t_ = t; }
  const StepDiagnostics& diagnostics() const { return diag_; }

  /// Contact rows of the last sub-step (impulses of that sub-step) and their sub-step.
  const std::vector<ContactRow>& rows() const { return rows_; }
  double last_h() const { return h_prev_; }
  std::vector<ContactRecord> contact_network() const;

  /// Register a shape; returns its index (for add_cluster and Grains::shape).
  int add_shape(ClusterShape shape);
  const std::vector<ClusterShape>& shapes() const { return shapes_; }
  /// Insert a cluster of shape `shape` (index from add_shape) at centre of mass x (m) with
  /// orientation q (body -> world), density (kg/m^3, > 0), material, velocity v (m/s) and
  /// angular velocity w (rad/s, world); returns its id. std::invalid_argument in 2D, for an
  /// unknown shape or a density <= 0.
  Index add_cluster(const Vec3& x, const Eigen::Quaterniond& q, int shape, double density,
                    int material, const Vec3& v = Vec3::Zero(), const Vec3& w = Vec3::Zero());
  bool has_clusters() const { return grains_.n_clusters() > 0; }
  /// Every member sphere in the world: centre x (m), radius r (m), body_index (the grain's
  /// current index); a sphere grain is one member. For output and porosity.
  void member_spheres(std::vector<Vec3>& x, std::vector<double>& r,
                      std::vector<Index>& body_index) const;
  /// The overlap correction a step uses now: settings().overlap_correction for spheres only,
  /// "velocity" for a system with clusters (the position corrector is for spheres).
  std::string overlap_mode_used() const {
    return has_clusters() ? std::string("velocity") : settings_.overlap_correction;
  }

  /// Checkpoints (core/checkpoint.h, contact_nscd/nscd_checkpoint.cpp): the grains, time, the
  /// contact rows with their impulses (warm starts), the detection's Verlet state and the
  /// general path's, everything a continued step() reads, so that a system built again from
  /// the same case (shapes, laws, obstacles; kinematic drivers are functions of time) and
  /// restored steps bit for bit as the saved one would have.
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

 private:
  struct RowRef {
    std::uint64_t key;
    ContactKind kind;
    Index prim;
    int group;   ///< obstacle group, -1 for grain pairs
    double gap;  ///< at the start of the sub-step (m)
    bool valid;  ///< false: feature not reported (inactive row)
  };
  /// A row's geometry at the start of the sub-step (update_rows): gap (m), the material of b,
  /// the Delassus entries W_nn, W_tt (1/kg).
  struct RowGeometry {
    double gap;
    int mat_b;
    double w_nn, w_tt;
  };
  /// Update_rows' per-row constants: the impulses' rescaling h/h_prev, the held overlap
  /// (slop tol, m), whether deeper overlaps are pushed out in the velocity solve, the
  /// velocities at the start of the sub-step.
  struct RowUpdate {
    double h, scale, slop;
    bool push_out;
    const Vec3 *v0, *w0;
  };
  void prepare();
  void substep(double h, double tol, int depth);
  void rebuild();
  /// rebuild: the previous build's rows, rolling rows, refs and adjacency kept (swapped into
  /// old_*) for the warm start, and old_index_of_id_ (grain id -> old index) when the grains
  /// are the same as at that build; returns whether they are.
  bool keep_previous_rows();
  /// rebuild: a row and its RowRef per candidate, warm-started with the impulses of the old row
  /// of the same key.
  void make_rows(bool same_grains);
  /// make_rows: the old row with key `key` of the grain with id `id_a`, or -1 (same_grains: the
  /// old rows of its old index; otherwise a binary search in `sorted_old`, the old keys sorted).
  [[gnu::always_inline]] inline Index old_row_of(
      std::uint64_t key, Index id_a, bool same_grains,
      const std::vector<std::pair<std::uint64_t, Index>>& sorted_old) const;
  void compute_queue_order();
  /// rebuild: the spatial regions of the region-parallel solve (regions_), when asked.
  void compute_regions();
  void free_velocity(double h);
  void update_rows(double h, double tol, bool save);
  /// update_rows: normal, lever arms and u_b of row c (of grain pair or obstacle), ref.valid.
  /// (The per-row helpers are inlined: called, they made update_rows ~12 % slower.)
  [[gnu::always_inline]] inline RowGeometry grain_pair_geometry(ContactRow& c) const;
  [[gnu::always_inline]] inline RowGeometry obstacle_geometry(ContactRow& c, RowRef& ref,
                                                              double h) const;
  /// update_rows: the law's terms of a valid row (mu, rolling resistance, u*) and its rescaled
  /// warm start.
  [[gnu::always_inline]] inline void set_law_terms(ContactRow& c, RollingRow* rr,
                                                   const PairLaw& law, double gap,
                                                   const RowUpdate& u) const;
  /// Whether a law of the table has rolling resistance (the rows then have rolling_ rows).
  bool has_rolling() const;
  SolveResult solve(double h, double tol);
  /// Contact count and end-of-sub-step gaps (end_gap_); returns the largest overlap (m).
  double finish_substep(double h);
  /// overlap_correction = "position": corrects the overlaps beyond the limit (end_gap_
  /// updated); returns the largest overlap after it (pen: the one before).
  double correct_positions(double tol, double pen);
  bool corrects_positions() const { return settings_.overlap_correction == "position"; }
  void integrate(double h);
  double v_max(double dt) const;

  int dim_;
  NscdSettings settings_;
  Grains grains_;
  Obstacles obstacles_;
  ContactLawTable laws_;
  ContactDetection detection_;
  std::unique_ptr<ContactSolver> solver_;
  std::string solver_name_;
  double t_ = 0.0, h_prev_ = 0.0, alert_ = 0.0;
  std::uint64_t revision_seen_ = ~std::uint64_t(0);
  std::vector<Candidate> candidates_;
  std::vector<ContactRow> rows_;
  std::vector<RollingRow> rolling_;  ///< per row, when a law has rolling resistance (else empty)
  std::vector<RowRef> refs_;
  std::vector<Index> body_offsets_, body_rows_;
  // previous build's rows, refs and adjacency (warm-start matching), and grain id -> old index
  std::vector<ContactRow> old_rows_;
  std::vector<RollingRow> old_rolling_;
  std::vector<RowRef> old_refs_;
  std::vector<Index> old_offsets_, old_body_rows_, old_index_of_id_;
  RowRegions regions_;
  std::vector<Index> queue_order_;     ///< initial queue order (empty: row order)
  std::vector<Vec3> v0_, w0_;          ///< velocities at the start of the sub-step
  std::vector<Vec3> p_save_, m_save_;  ///< rows' P, M before update_rows (step splitting;
                                       ///< M with rolling resistance only)
  std::vector<Index> obstacle_rows_;   ///< rows with an obstacle (b < 0), in row order
  std::vector<double> end_gap_;        ///< per row: gap at the end of the sub-step (m)
  PositionCorrector corrector_;
  StepDiagnostics diag_;
  double step_dt_ = 0.0;
  std::vector<ClusterShape> shapes_;
  std::unique_ptr<ClusterStepper> cluster_;  ///< the general path (created on first use)
};

}  // namespace sortflow::nscd
