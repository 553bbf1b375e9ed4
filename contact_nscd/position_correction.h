// Split position correction (pseudo-velocities) of the overlaps the velocity solve leaves.
//
// The contact solve is accurate to tol: at the end of a sub-step a contact may overlap by up to
// tol. Pushing such an overlap out in the velocity solve (u* = overlap/h) leaves that push-out
// in the grains as kinetic energy, a velocity ~ tol/h that a resting pile then dissipates in
// the next contacts it closes, and at a coarse tolerance (tol/h ~ g h) the pile never comes to
// rest ("boils"). The split scheme (the split impulse of Catto's rigid-body solvers, the
// pseudo-velocities of Cirak & West 2005) removes overlaps in the positions instead: the
// velocity solve only holds them (u* = 0 for an overlapping contact) and, after it, this
// correction moves the grains by displacements dx that bring every overlap back to the slop,
// and then forgets them (the velocities are not changed).
//
// Problem (per row c, with the gap g_c predicted at the end of the sub-step from the solved
// velocities, g_c = g_c(t) + h U_n): find dx with, for every row,
//   d_c = (dx_a - dx_b) . n_c >= d*_c,   lambda_c >= 0,   lambda_c (d_c - d*_c) = 0,
//   d*_c = -g_c - s   (g_c < -L: an overlap beyond the limit L is brought back to the slop s),
//   d*_c = -g_c - L   (otherwise: the row may approach until it overlaps by L),
//   dx_i = (1/m_i) sum_c (+-) lambda_c n_c        (frictionless, so no rotation),
// the normal part of the contact problem on displacements. Letting the other rows deepen up
// to L is what keeps the correction local: in a pile at rest most loaded contacts overlap by
// about s, and with d* = -g_c for them each correction pushed a whole column of grains up to
// the free surface (the 3,000-grain pile of bench_contact_pile: ~2,000 pops per sub-step for
// two rows corrected, against ~50 with the limit). It is solved by the same queue of exact
// local solves as the velocity problem: only the rows beyond L start queued; a pop whose change
// exceeds requeue * tol requeues the rows of its bodies, and when the queue is empty the rows
// of the bodies moved are checked (converged when none violates by more than tol). So a pile
// at rest costs nothing here, and a few overlaps cost the rows around them.
//
// Parameters (PositionProblem): slop s (m, >= 0), limit L (m, > s; GrainSystem: tol - 2 tol_c),
// tol (m, > 0, the accuracy tol_c; GrainSystem 0.1 (1 - slop) tol, so the end-of-step overlap
// stays <= L + tol_c < tol), requeue (-, (0, 1]), max_pops_per_contact (budget as pops per row
// of the problem, > 0).
#pragma once

#include <span>
#include <vector>

#include "contact_nscd/contact_problem.h"
#include "contact_nscd/row_fifo.h"

namespace sortflow::nscd {

struct PositionProblem {
  std::span<const ContactRow> rows;  ///< a, b, n and inv_w_nn are read
  /// In: the predicted end-of-sub-step gap per row (m; rows with gap >= 1e300 are inactive);
  /// out: the rows of the moved bodies get their gaps after the correction.
  std::span<double> gap;
  std::span<const double> inv_mass;
  std::span<const Index> body_offsets, body_rows;  ///< body -> rows (CSR)
  double slop = 0.0;    ///< overlap a corrected row is brought back to (m)
  double limit = 1e-6;  ///< overlap beyond which a row is corrected; others may deepen to it (m)
  double tol = 1e-7;    ///< accuracy of the corrected gaps (m)
  double requeue = 1.0;
  double max_pops_per_contact = 400.0;
  /// Optional spatial regions (RowRegions: a row's region in [0, n_regions), -1 for a row
  /// joining two regions); with n_regions >= 2 the regions' queues drain in parallel, the
  /// interface rows between the parallel phases (the same fixed point, another visiting order).
  std::span<const int> region_of_row;
  int n_regions = 1;
};

struct PositionResult {
  long pops = 0;
  Index n_seeds = 0;  ///< rows queued at the start (overlap beyond slop + tol)
  SolveStatus status = SolveStatus::converged;
};

class PositionCorrector {
 public:
  /// Solve p; afterwards displacement(i) is body i's dx (m) and moved() the bodies with a
  /// nonzero one (each once), and p.gap holds the corrected gaps.
  PositionResult solve(const PositionProblem& p);
  const Vec3& displacement(Index i) const { return dx_[i]; }
  const std::vector<Index>& moved() const { return moved_; }

 private:
  /// A queue of rows and the lists its pops fill: the serial solve's, or a region's and the
  /// serial phases' (the last one) in solve_regions; on cache lines of its own (its head, count
  /// and pops are written at every pop).
  struct alignas(128) RowQueue {
    RowFifo q;
    /// bodies moved in this solve, bodies moved since the last check, rows popped with a
    /// change, interface rows the region's pops touched (queued by the serial phase)
    std::vector<Index> moved, touched, seen, pend;
    long pops = 0;
    void reset(Index n_rows);
  };
  /// The arrays of the previous solve forgotten (dx, flags), sized for p.
  void reset(const PositionProblem& p);
  PositionResult solve_serial(const PositionProblem& p);
  PositionResult solve_regions(const PositionProblem& p);
  /// One pop of row r into w (shared by the serial and the region solves): the local solve,
  /// the moves of its bodies and, when the change exceeds requeue * tol, requeue(s) for every
  /// other row s of its bodies not queued.
  template <class Requeue>
  void pop(const PositionProblem& p, Index r, RowQueue& w, Requeue&& requeue);
  /// The check pass over the rows of the bodies in w.touched: requeue(s) for every active row s
  /// not queued that violates its law by more than tol.
  template <class Requeue>
  void check(const PositionProblem& p, RowQueue& w, Requeue&& requeue);
  /// Body i moved by d in w's pop (the lists of w updated).
  [[gnu::always_inline]] inline void move(Index i, const Vec3& d, RowQueue& w);
  /// solve_regions: s into its group's queue (a region's, or the interface queue).
  void queue_row(const PositionProblem& p, Index s);
  /// solve_regions: s requeued by the pop or the check of region w: an interface row into
  /// w.pend (the serial phase queues it), a region row into its queue.
  void queue_from_region(const PositionProblem& p, RowQueue& w, Index s);
  /// solve_regions: the regions' queues drained in parallel and the interface queue serially,
  /// until all are empty; false when the budget ran out.
  bool drain_regions(const PositionProblem& p, long budget);
  /// solve_regions: the check pass, the regions' touched bodies in parallel, then the serial
  /// phases'.
  void check_regions(const PositionProblem& p);
  /// solve_regions: the interface rows the regions' pops touched into the interface queue.
  void queue_pending();
  bool queues_empty() const;
  /// After a solve: w's popped rows forgotten (lambda, flags), its moved bodies into moved_.
  void forget(RowQueue& w);
  /// The end-of-sub-step gaps of the rows of the moved bodies (each row once).
  void update_gaps(const PositionProblem& p);
  /// Leave the queue flags clear (a budget stop leaves rows queued).
  void clear_queue(RowQueue& w);

  std::vector<RowQueue> regions_;  ///< solve_regions: per region, then the serial phases'
  RowQueue serial_;                ///< the serial solve's
  std::vector<Vec3> dx_;
  std::vector<double> lambda_;  ///< per row, zero outside a solve
  std::vector<char> queued_, moved_flag_, row_seen_;
  std::vector<Index> moved_, gap_rows_;
};

}  // namespace sortflow::nscd
