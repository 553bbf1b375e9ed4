// The queue-based Gauss–Seidel contact solver (docs/MODEL.md §2.2), and the plain Gauss–Seidel
// sweep it is compared against.
//
// QueueSolver: all rows start in a FIFO queue (warm-started from the previous step's
// impulses). Pop a row, solve its local problem exactly (solve_contact); if the velocity
// change dU it caused satisfies |dU| h > tol (an interpenetration / slip length), push every
// other row sharing a movable body (a grain) with it, unless already queued. When the queue
// is empty, one check pass requeues every row whose normal law is violated by more than
// tol/h (small changes of several neighbours add up) and, with ContactProblem::check_friction,
// every row whose Coulomb law is (the change its local solve would make to the tangential
// relative velocity exceeds tol/h); converged when that pass finds none, so the end-of-step
// interpenetration is below tol. The check evaluates only rows whose violation may exceed
// tol/h: a bound from the velocity changes their bodies received since the row was last exact
// (see drain_queue), less the normal margin U_n - u* of an open row without impulse (it stays
// exact until its bodies have moved by that much); when most bodies moved it is one
// sequential sweep over the rows. A pop of a row that carries no impulse and stays open
// changes nothing and costs its relative velocity only. ContactProblem::requeue < 1 requeues on
// changes above requeue * tol/h while accepting at tol/h (deep piles come to rest). The work budget
// is max_pops_per_contact * n_rows pops; when it runs out the status is budget_exhausted (the
// caller splits the step). Rows whose bodies did not move are never revisited, so the work
// goes where the pile moves.
//
// With two or more OpenMP threads and a problem split into `n_regions` spatial regions
// (a row belongs to the region of its grains; a row joining grains of two regions is an
// interface row; a grain-obstacle row belongs to the grain's region), the regions drain
// their own queues in parallel and the interface rows are drained serially between parallel
// phases: every row is solved with the latest velocities of its bodies, so the fixed point is
// the same as the serial solver's (rows are just visited in another order). The packing, the
// warm start and the check pass run by region in parallel too (the interface rows after
// them); a region's drain keeps its queue and counters in thread locals (shared cache lines
// made each pop ~4x dearer). GrainSystem uses it when asked (NscdSettings::min_rows_parallel):
// the 22,000-grain pile on 2 threads settles 1.5x faster than with the serial queue; in the
// velocity overlap mode it does not come to rest in this visiting order.
//
// Implementation: the solve works on a packed copy of the bodies (BodyState: v, w, 1/m, 1/I
// in one cache line, copied in and out once per solve). Since every row starts queued, the
// first pass is a plain sweep over the rows in the initial order (the rows it requeues line up
// in a ring buffer behind it, the same visiting order as one FIFO), reading the 128-byte rows
// in sequence and prefetching the bodies of the row two pops ahead; the requeued rows are then
// drained with the row four pops ahead and the bodies of the row two pops ahead prefetched,
// so the inner loop waits on memory less. Options
// (ContactProblem): `relax` over-relaxes the normal impulse (same fixed point), `order` gives
// the initial queue order (GrainSystem: "bottom_up" along the mean external force).
//
// GaussSeidelSolver: sweep all rows in order until a sweep's largest |dU| h <= tol or the
// budget (sweeps <= max_pops_per_contact) is exhausted.
//
// Parameters (ContactProblem): h (s, > 0), tol (m, > 0, e.g. 1e-6 for mm grains),
// max_pops_per_contact (> 0, default 100).
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include "contact_nscd/contact_problem.h"
#include "core/registry.h"

namespace sortflow::nscd {

/// Spatial regions for the parallel queue: region of each row in [0, n_regions), or -1 for
/// interface rows.
struct RowRegions {
  std::vector<int> region_of_row;
  int n_regions = 1;
};

/// A contact solver chosen by name ("queue", "gauss_seidel") through `contact_solvers()`.
class ContactSolver {
 public:
  virtual ~ContactSolver() = default;
  /// `regions` may be null (serial).
  virtual SolveResult solve(const ContactProblem& p, const RowRegions* regions) = 0;
};
using ContactSolverFactory = std::function<std::unique_ptr<ContactSolver>()>;
Registry<ContactSolverFactory>& contact_solvers();

/// The two bodies of a row (b < 0: obstacle), and the factors of its violation bound in the
/// check pass with friction (see DriftBook in queue_solver.cpp), rounded up.
struct BodyPair {
  Index a, b;
  float lever = 0;  ///< max(ra, rb) (m)
  float kfac = 1;   ///< 1 + mu W_tt / W_nn
};

/// A body's drift in the check pass (see DriftBook in queue_solver.cpp): summed |dv| and, with
/// the friction check, summed |dw| of the pops below the requeue threshold.
struct BodyDrift {
  double v = 0, w = 0;
};

/// A list of distinct bodies with room for all of them, so that adding a body if it is new is
/// branch-free (DriftBook::touch).
struct TouchedList {
  std::vector<Index> buf;
  Index n = 0;
  void reset(Index n_bodies) {
    if (buf.size() < static_cast<std::size_t>(n_bodies) + 1) buf.resize(n_bodies + 1);
    n = 0;
  }
  Index size() const { return n; }
  const Index* begin() const { return buf.data(); }
  const Index* end() const { return buf.data() + n; }
  void clear() { n = 0; }
};

/// Work arrays of the queue solver, kept between solves (no allocation per sub-step).
struct QueueWork {
  std::vector<Index> queue;                      ///< ring buffer of row indices
  std::vector<char> queued;                      ///< row is in the queue
  std::vector<char> touched;                     ///< body changed by a pop below the tolerance
  TouchedList touched_list;                      ///< those bodies
  std::vector<TouchedList> region_touched;       ///< per region and the interface (region queue)
  std::vector<Index> group_offsets, group_rows;  ///< region queue: rows of each region and the
                                                 ///< interface rows (last group), CSR
  std::vector<BodyDrift> drift;   ///< per body: summed |dv|, |dw| of the pops below tol
  std::vector<double> stamp;      ///< per row: drift of its bodies when it was last exact
  std::vector<BodyPair> pairs;    ///< per row: its bodies (a compact copy for the check pass,
                                  ///< written at the row's pops)
  std::vector<BodyState> bodies;  ///< packed v, w, 1/m, 1/I (copied in and out per solve)
};

class QueueSolver : public ContactSolver {
 public:
  SolveResult solve(const ContactProblem& p, const RowRegions* regions) override {
    return regions && regions->n_regions > 1
               ? solve_regions(p, regions->region_of_row, regions->n_regions)
               : solve(p);
  }
  SolveResult solve(const ContactProblem& p);
  SolveResult solve_regions(const ContactProblem& p, const std::vector<int>& region_of_row,
                            int n_regions);

 private:
  QueueWork work_;
};

class GaussSeidelSolver : public ContactSolver {
 public:
  SolveResult solve(const ContactProblem& p, const RowRegions*) override { return solve(p); }
  SolveResult solve(const ContactProblem& p);
};

/// Apply every row's P and M to the body velocities (warm start).
void apply_warm_start(const ContactProblem& p);

}  // namespace sortflow::nscd
