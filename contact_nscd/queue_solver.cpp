#include "contact_nscd/queue_solver.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "contact_nscd/row_fifo.h"

namespace sortflow::nscd {

Registry<ContactSolverFactory>& contact_solvers() {
  static Registry<ContactSolverFactory> r = [] {
    Registry<ContactSolverFactory> reg("contact solver");
    reg.add("queue", [] { return std::unique_ptr<ContactSolver>(new QueueSolver); });
    reg.add("gauss_seidel", [] { return std::unique_ptr<ContactSolver>(new GaussSeidelSolver); });
    return reg;
  }();
  return r;
}

void apply_warm_start(const ContactProblem& p) {
  Vec3* v = p.v.data();
  Vec3* w = p.w.data();
  for (std::size_t r = 0; r < p.rows.size(); ++r) {
    const RollingRow* rr = rolling_row(p, r);
    apply_impulse(p.rows[r], p.rows[r].P, rr ? rr->M : Vec3::Zero(), v, w, p.inv_mass.data(),
                  p.inv_inertia.data());
  }
}

namespace {

/// Copy v, w, 1/m, 1/I into the packed body states (and back).
void pack_bodies(const ContactProblem& p, std::vector<BodyState>& bs) {
  const Index n = static_cast<Index>(p.v.size());
  bs.resize(n);
  for (Index i = 0; i < n; ++i) bs[i] = BodyState{p.v[i], p.w[i], p.inv_mass[i], p.inv_inertia[i]};
}
void unpack_bodies(const ContactProblem& p, const std::vector<BodyState>& bs) {
  const Index n = static_cast<Index>(p.v.size());
  for (Index i = 0; i < n; ++i) {
    p.v[i] = bs[i].v;
    p.w[i] = bs[i].w;
  }
}
/// Whether the check pass checks the Coulomb law too (not with rolling resistance).
inline bool checks_friction(const ContactProblem& p) {
  return p.check_friction && !p.rolling;
}

/// A row's body pair with the factors of its friction-check bound (rounded up).
[[gnu::always_inline]] inline BodyPair pair_of(const ContactRow& c, bool friction) {
  if (!friction) return BodyPair{c.a, c.b};
  constexpr double up = 1.0 + 1e-6;
  return BodyPair{c.a, c.b, static_cast<float>(up * std::max(c.ra, c.rb)),
                  static_cast<float>(up * (1.0 + c.mu * c.inv_w_nn / c.inv_w_tt))};
}

/// apply_warm_start on packed bodies. `Rolling` = false: no rolling torques (the rolling rows
/// are not read). Rows come grouped by body a (the detection's order): a's changes are summed
/// over its run of rows and added once, so consecutive rows do not wait on each other's stores
/// to the same body. The run switch is branch-free (the run lengths vary: a branch on it was
/// mispredicted once per run): every row adds the sum so far times 0 or 1 to the previous
/// row's a (adding zeros leaves it unchanged, so the sums are those of a branch).
template <bool Rolling>
void warm_start_packed(const ContactProblem& p, BodyState* bs) {
  if (p.rows.empty()) return;
  Index cur = p.rows[0].a;
  Vec3 dv = Vec3::Zero(), dw = Vec3::Zero();  // summed P and -(ra n x P - M) of cur's rows
  const RollingRow* rr = p.rolling_rows.data();
  for (const ContactRow& c : p.rows) {
    const Vec3& M = Rolling ? (rr++)->M : c.P;  // (unused without rolling)
    int next = c.a != cur;
    asm("" : "+r"(next));  // keep it a value: GCC turns the select into a branch otherwise
    const double give = next, keep = 1.0 - give;
    BodyState& A = bs[cur];
    A.v += A.im * (give * dv);
    A.w += A.ii * (give * dw);
    dv *= keep;
    dw *= keep;
    cur = c.a;
    const Vec3 nxp = c.n.cross(c.P);
    dv += c.P;
    if (Rolling)
      dw += M - c.ra * nxp;
    else
      dw -= c.ra * nxp;
    if (c.b >= 0) {
      BodyState& B = bs[c.b];
      B.v -= B.im * c.P;
      if (Rolling)
        B.w -= B.ii * (M + c.rb * nxp);
      else
        B.w -= B.ii * (c.rb * nxp);
    }
  }
  BodyState& A = bs[cur];
  A.v += A.im * dv;
  A.w += A.ii * dw;
}

/// The warm start (when asked) on the packed bodies.
void warm_start(const ContactProblem& p, QueueWork& work) {
  if (!p.warm_start) return;
  if (p.rolling)
    warm_start_packed<true>(p, work.bodies.data());
  else
    warm_start_packed<false>(p, work.bodies.data());
}

/// Prefetch the bodies of row c.
[[gnu::always_inline]] inline void prefetch_bodies(const ContactRow& c, const BodyState* bs) {
  __builtin_prefetch(bs + c.a, 1);
  if (c.b >= 0) __builtin_prefetch(bs + c.b, 1);
}

/// How many pops ahead of the queue's head a drain prefetches a row's two lines, and the bodies
/// of a row (whose line was prefetched kRowAhead - kBodyAhead pops before).
constexpr std::size_t kRowAhead = 4, kBodyAhead = 2;

/// Prefetch, after a pop from a queue (ring, head, count), the row kRowAhead pops ahead and the
/// bodies of the row kBodyAhead pops ahead, so the inner loop waits on memory less. ([[likely]]:
/// without it GCC moved the prefetches out of the serial drain's loop, +2 jumps per pop.)
[[gnu::always_inline]] inline void prefetch_ahead(const RowRing& ring, std::size_t head,
                                                  std::size_t count, const ContactRow* rows,
                                                  const BodyState* bs) {
  if (count > kRowAhead) [[likely]] {
    const ContactRow* r2 = rows + ring.peek(head, kRowAhead);
    __builtin_prefetch(r2, 1);
    __builtin_prefetch(reinterpret_cast<const char*>(r2) + 64, 1);
  }
  if (count > kBodyAhead) [[likely]]
    prefetch_bodies(rows[ring.peek(head, kBodyAhead)], bs);
}

/// The drift bookkeeping of the check pass (see drain_queue): per body the summed |dv| of the
/// pops below the requeue threshold, per row the drift of its bodies when its violation was
/// last known, and the bodies touched since the last check.
struct DriftBook {
  BodyDrift* drift;  ///< per body: summed |dv| and (friction check only) |dw|
  double* stamp;
  char* touched;
  BodyPair* pairs;        ///< rows' bodies: the check reads 16 bytes per row, not a row's line
  double relax_residual;  ///< (omega - 1)/omega: a row's violation left by its own pop
  /// unchanged() marks the bodies touched (the check then sees what it saw when those pops
  /// counted as changes below the threshold): over-relaxed, whose convergence at tol 1e-13
  /// (test_contact_pile) depends on it. (The region-parallel queue needed it too while its
  /// check walked the touched bodies only; it now sweeps every interface row.)
  bool mark_unchanged;
  /// Check the Coulomb law too (ContactProblem::check_friction): the tangential relative
  /// velocity of a row s depends on the spins, and its local solve's tangential change on the
  /// normal one through the cone (Lipschitz constant mu W_tt / W_nn), so the bound is
  /// kfac_s (dv_a + dv_b) + lever_s (dw_a + dw_b) with dw = sum of |dP| r / I.
  bool friction;
  long checked = 0;  ///< rows evaluated by check()

  [[gnu::always_inline]] void touch(Index body, TouchedList& touched_list) {
    // branch-free: the first touch of each body is not predictable
    touched_list.buf[touched_list.n] = body;
    touched_list.n += !touched[body];
    touched[body] = 1;
  }
  [[gnu::always_inline]] double drift_of(const BodyPair& c) const {
    if (!friction) return drift[c.a].v + (c.b >= 0 ? drift[c.b].v : 0.0);
    const BodyDrift& A = drift[c.a];
    if (c.b < 0) return c.kfac * A.v + c.lever * A.w;
    const BodyDrift& B = drift[c.b];
    return c.kfac * (A.v + B.v) + c.lever * (A.w + B.w);
  }
  [[gnu::always_inline]] double drift_of(Index r) const { return drift_of(pairs[r]); }
  /// Row r's pair, refreshed from its row at its pop (every row is popped before any check).
  [[gnu::always_inline]] BodyPair refresh(Index r, const ContactRow& c) {
    return pairs[r] = pair_of(c, friction);
  }
  /// A row's violation of the local laws checked (> 0), or, for an open row without impulse
  /// (P = 0, U_n >= u*), minus its normal margin (U_n - u*), shrunk by kMargin: the check's
  /// stamp = drift - violation then lets the drift bound skip the row until its bodies have
  /// moved by more than the margin (see unchanged()).
  [[gnu::always_inline]] double violation(const ContactRow& c, const BodyState* bs) const {
    const Vec3 u = relative_velocity(c, bs);
    const double un = u.dot(c.n);
    if (open_without_impulse(c, un)) return -kMargin * (un - c.u_target);
    return friction ? local_violation(c, u) : normal_violation_at(c, un);
  }
  /// The fraction of an open row's normal margin the bound counts (below 1: room for the
  /// rounding of the drift sums).
  static constexpr double kMargin = 1.0 - 1e-6;
  /// The violation a pop leaves on its own row: (omega - 1)/omega |dU_n| (0 without
  /// over-relaxation: no division then).
  [[gnu::always_inline]] double residual(const BodyPair& pr, const ContactRow& c,
                                         double dpn) const {
    if (relax_residual == 0.0) return 0.0;
    const double v = relax_residual * std::abs(dpn) / c.inv_w_nn;
    return friction ? pr.kfac * v : v;
  }
  /// After row r's pop that exceeded the threshold (its neighbours are all requeued).
  [[gnu::always_inline]] void exceeded(Index r, const ContactRow& c, double dpn) {
    const BodyPair pr = refresh(r, c);
    stamp[r] = drift_of(pr) - residual(pr, c, dpn);
  }
  /// After row r's pop that changed nothing (an open row without impulse, normal margin
  /// U_n - u* = margin >= 0): r is exact, its bodies did not move (with mark_unchanged, they
  /// are marked touched all the same).
  ///
  /// The margin goes into the stamp: the row stays exact as long as it stays open (P = 0
  /// again), which takes its normal relative velocity to drop by the margin; once it is
  /// closed, its normal violation is what the drop exceeds the margin by and its Coulomb
  /// violation at most mu W_tt/W_nn times that (its cone radius is mu P_n' with
  /// P_n' = (u* - U_n)/W_nn), both within the drift bound minus the margin (kfac = 1 +
  /// mu W_tt/W_nn). In a fluidised bed most candidate rows are open, and without the margin
  /// ~40 % of the check's evaluations were of such rows (quarter jig).
  [[gnu::always_inline]] void unchanged(Index r, const ContactRow& c, double margin,
                                        TouchedList& touched_list) {
    stamp[r] = drift_of(refresh(r, c)) + kMargin * margin;
    if (mark_unchanged) {
      touch(c.a, touched_list);
      if (c.b >= 0) touch(c.b, touched_list);
    }
  }
  /// After row r's pop below the threshold: the other rows of a and b see the velocity
  /// change |dP|/m. Over-relaxed (omega > 1), r is left with a violation of at most
  /// (omega - 1)/omega |dU_n| (dU_n = dP_n W_nn; also when P_n was clamped to 0).
  [[gnu::always_inline]] void below(Index r, const ContactRow& c, const BodyState* bs, double dpn,
                                    double dpt2, TouchedList& touched_list) {
    const double dp = std::sqrt(dpn * dpn + dpt2);
    // drift_of(r) after the update, summed as it sums (without reloading the drifts)
    BodyDrift& A = drift[c.a];
    A.v += bs[c.a].im * dp;
    if (friction) A.w += bs[c.a].ii * c.ra * dp;
    double sv = A.v, sw = A.w;
    touch(c.a, touched_list);
    if (c.b >= 0) {
      BodyDrift& B = drift[c.b];
      B.v += bs[c.b].im * dp;
      if (friction) B.w += bs[c.b].ii * c.rb * dp;
      sv += B.v;
      sw += B.w;
      touch(c.b, touched_list);
    }
    const BodyPair pr = refresh(r, c);
    stamp[r] = (friction ? pr.kfac * sv + pr.lever * sw : sv) - residual(pr, c, dpn);
  }
  /// Row s's check (s not queued): its violation is evaluated only when its drift bound
  /// exceeds du_tol (n_checked counts the evaluations); push(s) when the violation does, else
  /// its stamp is lowered by the violation. Returns whether s was pushed.
  template <class Push>
  [[gnu::always_inline]] bool check_row(Index s, const ContactRow* rows, const BodyState* bs,
                                        double du_tol, long& n_checked, Push&& push) {
    const double ds = drift_of(s);
    if (ds - stamp[s] <= du_tol) return false;  // cannot violate by more than du_tol
    ++n_checked;
    const double viol = violation(rows[s], bs);
    if (viol > du_tol) {
      push(s);
      return true;
    }
    stamp[s] = ds - viol;
    return false;
  }
  /// The check pass over the rows of the touched bodies: check_row for every row s not queued
  /// (calls push(s) for those whose violation of the normal law, with `friction` of both local
  /// laws, may exceed (bound) and does exceed du_tol).
  ///
  /// With n_rows > 0, !mark_unchanged and more than a quarter of the n_bodies touched (a
  /// settled pile: nearly all), one sequential sweep over the rows replaces the walk through the
  /// touched bodies' rows (which reads each row's data twice, at random): the same rows are
  /// evaluated and the same violators pushed, in row order.
  template <class InQueue, class Push>
  void check(TouchedList& touched_list, const ContactRow* rows, const BodyState* bs,
             const Index* off, const Index* adj, double du_tol, InQueue in_q, Push push,
             Index n_rows = 0, Index n_bodies = 0) {
    if (n_rows > 0 && !mark_unchanged && 4 * static_cast<Index>(touched_list.size()) > n_bodies) {
      for (Index body : touched_list) touched[body] = 0;
      touched_list.clear();
      for (Index s = 0; s < n_rows; ++s)
        if (!in_q(s)) check_row(s, rows, bs, du_tol, checked, push);
      return;
    }
    for (Index body : touched_list) {
      touched[body] = 0;
      for (Index k = off[body], e = off[body + 1]; k < e; ++k)
        if (!in_q(adj[k])) check_row(adj[k], rows, bs, du_tol, checked, push);
    }
    touched_list.clear();
  }
};

/// A fresh DriftBook over work's arrays for a solve of n_rows rows and n_bodies bodies.
DriftBook start_book(QueueWork& work, Index n_rows, Index n_bodies, double relax_residual,
                     bool mark_unchanged, bool friction) {
  work.touched.assign(n_bodies, 0);
  work.touched_list.reset(n_bodies);
  work.drift.assign(n_bodies, BodyDrift{});
  work.pairs.resize(n_rows);
  work.stamp.assign(n_rows, 0.0);
  return DriftBook{work.drift.data(), work.stamp.data(), work.touched.data(),
                   work.pairs.data(), relax_residual,    mark_unchanged,
                   friction};
}

/// What a pop did: nothing (an open contact without impulse), a change below the requeue
/// threshold, or one above it.
enum class PopResult { unchanged, below, exceeded };

/// solve_contact_packed, and whether the velocity change it caused exceeds the requeue
/// threshold (max(|dU_n|, |dU_t|)^2 > du_tol2, evaluated on the impulse change as
/// dP_n^2 > du_tol2 / W_nn^2, |dP_t|^2 > du_tol2 / W_tt^2, so only the row's first two cache
/// lines are read).
template <bool Rolling>
[[gnu::always_inline]] inline PopResult solve_exceeds(ContactRow& c, RollingRow* rr, BodyState* bs,
                                                      double du_tol2, double relax, double& dpn,
                                                      double& dpt2) {
  if (!solve_contact_packed<Rolling>(c, rr, bs, dpn, dpt2, relax)) return PopResult::unchanged;
  return dpn * dpn > du_tol2 * (c.inv_w_nn * c.inv_w_nn) ||
                 dpt2 > du_tol2 * (c.inv_w_tt * c.inv_w_tt)
             ? PopResult::exceeded
             : PopResult::below;
}

/// fn(s) for every row s of c's bodies: a's rows, then b's (c itself among them).
template <class Fn>
[[gnu::always_inline]] inline void for_rows_of_bodies(const ContactRow& c, const Index* off,
                                                      const Index* adj, Fn&& fn) {
  for (Index k = off[c.a], e = off[c.a + 1]; k < e; ++k) fn(adj[k]);
  if (c.b >= 0)
    for (Index k = off[c.b], e = off[c.b + 1]; k < e; ++k) fn(adj[k]);
}

/// The pop of every queue of the solver (the serial drain, a region's drain, the region solve's
/// serial phase): what a pop reads besides its queue, and pop() itself.
struct RowPop {
  ContactRow* rows;
  RollingRow* rolling;  ///< the rows' rolling resistance (read with Rolling only)
  BodyState* bs;
  char* queued;
  double du_tol2;  ///< the requeue threshold (solve_exceeds)
  double relax;    ///< over-relaxation of the normal impulse (1 in the region solve)

  /// One pop of row r: its exact local solve and the check pass's bookkeeping (DriftBook).
  /// A change above the requeue threshold calls requeue(c) to queue the rows of its bodies; r
  /// stays marked queued meanwhile, so it is not queued again, and is unmarked after.
  template <bool Rolling, class Requeue>
  [[gnu::always_inline]] void pop(Index r, DriftBook& book, TouchedList& touched,
                                  Requeue&& requeue) const {
    ContactRow& c = rows[r];
    double dpn, dpt2;
    RollingRow* rr = Rolling ? rolling + r : nullptr;
    const PopResult pr = solve_exceeds<Rolling>(c, rr, bs, du_tol2, relax, dpn, dpt2);
    if (pr == PopResult::exceeded) {
      requeue(c);
      book.exceeded(r, c, dpn);
    } else if (pr == PopResult::below) {
      book.below(r, c, bs, dpn, dpt2, touched);
    } else {
      book.unchanged(r, c, dpn, touched);
    }
    queued[r] = 0;
  }
};

/// The first pass of the serial drain: pop(r) for the first n_first rows of the initial order
/// (`order`, or row order when null), the rows read in sequence and the bodies of the row
/// kBodyAhead pops ahead prefetched.
template <class Pop>
[[gnu::always_inline]] inline void sweep_in_order(const ContactRow* rows, const BodyState* bs,
                                                  const Index* order, Index n, Index n_first,
                                                  Pop&& pop) {
  constexpr Index ahead = static_cast<Index>(kBodyAhead);
  for (Index k = 0; k < n_first; ++k) {
    if (k + ahead < n) prefetch_bodies(rows[order ? order[k + ahead] : k + ahead], bs);
    pop(order ? order[k] : k);
  }
}

/// The serial queue (see queue_solver.h); `Rolling` = false when no row has rolling resistance.
///
/// The check pass is incremental: a row is exact right after its local solve, and its normal
/// law can only become violated again through a later pop of a row sharing one of its bodies.
/// A pop that exceeds the tolerance requeues all those rows anyway; a pop below it marks its
/// bodies `touched`. So when the queue empties only the rows of touched bodies can violate
/// the normal law, and only they are checked (the same violators as a full pass, at the cost
/// of the rows near the moving part of the pile instead of all rows).
///
/// And only those whose violation can exceed the tolerance: the normal relative velocity of a
/// sphere contact does not depend on the spins (r (w x n) . n = 0), so a pop changing a body's
/// velocity by |dv| = |dP|/m changes the normal law of its other rows by at most |dv|. Each
/// body accumulates the |dv| of the pops below the tolerance (`drift`, over the whole solve);
/// each row keeps the drift of its two bodies at the moment its violation was last known
/// (`stamp`: after its own solve, violation 0; after a check that found v <= tol, the stamp is
/// lowered by v). drift_a + drift_b - stamp bounds the row's violation, and a row whose bound
/// is within the tolerance is not evaluated. In a settled pile the pops change almost nothing
/// and the check pass costs almost nothing. With check_friction the drift also sums the spins'
/// changes and the bound covers the Coulomb law (DriftBook::friction).
template <bool Rolling>
SolveResult drain_queue(const ContactProblem& p, QueueWork& work) {
  SolveResult res;
  const Index n = static_cast<Index>(p.rows.size());
  const Index n_bodies = static_cast<Index>(p.v.size());
  BodyState* bs = work.bodies.data();
  ContactRow* rows = p.rows.data();
  const Index* off = p.body_offsets.data();
  const Index* adj = p.body_rows.data();
  work.queue.resize(n + 1);  // one slot more than rows: see RowRing::push_unqueued
  work.queued.assign(n, 1);
  char* in_q = work.queued.data();
  TouchedList& touched_list = work.touched_list;
  const Index* order = p.order.size() == static_cast<std::size_t>(n) ? p.order.data() : nullptr;
  const double relax = p.relax;
  DriftBook book = start_book(work, n, n_bodies, (relax - 1.0) / relax, relax != 1.0,
                              !Rolling && checks_friction(p));
  // the ring buffer of the rows requeued (all rows start queued: the first sweep visits them in
  // the initial order, and the rows its pops requeue line up behind them, as in one FIFO)
  const RowRing ring{work.queue.data(), static_cast<std::size_t>(n) + 1};
  std::size_t head = 0, count = 0;
  const long budget = static_cast<long>(p.max_pops_per_contact * n);
  const double du_tol = p.tol / p.h;
  const double du_tol2 = du_tol * du_tol * p.requeue * p.requeue;
  const RowPop kernel{rows, p.rolling_rows.data(), bs, in_q, du_tol2, relax};
  auto requeue = [&](const ContactRow& c) __attribute__((always_inline)) {
    for_rows_of_bodies(c, off, adj, [&](Index s) { ring.push_unqueued(head, count, s, in_q); });
  };
  auto pop = [&](Index r) __attribute__((always_inline)) {
    ++res.pops;
    kernel.pop<Rolling>(r, book, touched_list, requeue);
  };
  const Index n_first = static_cast<Index>(std::min<long>(n, budget));
  sweep_in_order(rows, bs, order, n, n_first, pop);
  if (n_first < n) {
    res.status = SolveStatus::budget_exhausted;
    return res;
  }
  auto is_queued = [&](Index s) { return in_q[s] != 0; };
  auto push = [&](Index s) {
    in_q[s] = 1;
    ring.push(head, count, s);
  };
  for (;;) {
    if (count == 0) {
      // Empty queue: small changes of several neighbours may add up to an overlap beyond tol;
      // requeue the violators among the rows of the touched bodies.
      ++res.sweeps;
      book.check(touched_list, rows, bs, off, adj, du_tol, is_queued, push, n, n_bodies);
      if (count == 0) break;
    }
    if (res.pops >= budget) {
      res.status = SolveStatus::budget_exhausted;
      break;
    }
    const Index r = ring.pop(head, count);
    prefetch_ahead(ring, head, count, rows, bs);
    pop(r);
  }
  res.checked = book.checked;
  return res;
}

/// One region's drain in the parallel phase of the region solve: pops the region's queue f
/// until it is empty or `pops` reaches `budget`; a pop above the requeue threshold queues the
/// region rows of its bodies in f and appends their interface rows not queued to `pend` (the
/// serial phase queues them). Everything a pop writes (the queue's head and count, the
/// counters, the book's copy) is a local: side by side in the solver's vectors, the threads'
/// heads, counts and sizes share cache lines, and writing them at every pop cost ~4x the pop
/// (a 3,000-grain pile on 2 threads: 171 ns per pop against 47 serial).
template <bool Rolling>
void drain_region(const ContactProblem& p, BodyState* bs, const int* reg, char* queued,
                  const DriftBook& book_ref, RowFifo& f, TouchedList& tl, std::vector<Index>& pend,
                  long& pops, long budget, double du_tol2) {
  DriftBook book = book_ref;
  ContactRow* rows = p.rows.data();
  const Index* off = p.body_offsets.data();
  const Index* adj = p.body_rows.data();
  const RowRing ring = f.ring();
  std::size_t head = f.head, count = f.count;
  long pk = pops;
  // no over-relaxation in the region solve (RegionSolve::kRelax)
  const RowPop kernel{rows, p.rolling_rows.data(), bs, queued, du_tol2, 1.0};
  // a region row is queued unless queued already, without a branch on it (the region's ring
  // has one slot more than its rows); an interface row (few) is deferred to the serial phase
  auto requeue = [&](const ContactRow& c) {
    for_rows_of_bodies(c, off, adj, [&](Index s) {
      if (reg[s] >= 0)
        ring.push_unqueued(head, count, s, queued);
      else if (!queued[s])
        pend.push_back(s);
    });
  };
  while (count > 0 && pk < budget) {
    const Index r = ring.pop(head, count);
    prefetch_ahead(ring, head, count, rows, bs);
    ++pk;
    kernel.pop<Rolling>(r, book, tl, requeue);
  }
  f.head = head;
  f.count = count;
  pops = pk;
}

/// The region-parallel queue (see queue_solver.h): one QueueSolver::solve_regions call. The
/// rows are grouped by region (group k < n_regions) with the interface rows last (group
/// n_regions); each group has its queue, its touched list (a region's rows only move its own
/// grains, so the parallel phase writes drift and touched flags without races) and its
/// counters. A round is a parallel phase (each region drains its own queue) and a serial phase
/// (the interface queue); when every queue is empty, the check pass.
class RegionSolve {
 public:
  RegionSolve(const ContactProblem& p, const std::vector<int>& region_of_row, int n_regions,
              QueueWork& work);
  template <bool Rolling>
  SolveResult run();

 private:
  /// No over-relaxation here: with friction the relaxed iteration is not guaranteed to converge
  /// for every visiting order, and with omega = 1.5 this interleaving of regions and interface
  /// did not converge within the budget at tol 1e-13 (test_contact_pile); omega = 1 did.
  static constexpr double kRelax = 1.0;
  /// The serial phase also pops the regions' rows while they hold fewer queued rows than this.
  static constexpr std::size_t kMinParallelWork = 256;

  int group_of(Index r) const { return reg_[r] < 0 ? n_regions_ : reg_[r]; }
  const Index* group_begin(int k) const { return work_.group_rows.data() + work_.group_offsets[k]; }
  Index group_size(int k) const { return work_.group_offsets[k + 1] - work_.group_offsets[k]; }
  void group_rows();
  void pack_and_warm_start();
  void warm_group(int k);
  void start_queues();
  template <bool Rolling>
  void parallel_phase();
  void queue_pending();
  template <bool Rolling>
  void serial_phase();
  bool check_pass();
  bool check_group(int k, RowFifo& f);
  bool check_row(Index s, RowFifo& f, long& n_checked);
  std::size_t region_work() const;
  bool queues_empty() const;
  void unpack();

  const ContactProblem& p_;
  QueueWork& work_;
  const int* reg_;
  const int n_regions_, n_threads_;
  const Index n_, n_bodies_;
  ContactRow* rows_;
  const Index *off_, *adj_;
  const double du_tol_, du_tol2_;
  /// Each queue (regions, interface) may use the whole budget of the problem: the interface
  /// queue holds few rows but is drained many times (a budget per queue's own size exhausted
  /// it on test_contact_pile at tol 1e-13, where the region queue needs ~25x the pops of GS).
  const long budget_;
  BodyState* bs_ = nullptr;
  char* queued_ = nullptr;
  DriftBook book_{};
  std::vector<TouchedList>& touched_;        ///< per group
  std::vector<RowFifo> q_;                   ///< per group
  std::vector<std::vector<Index>> pending_;  ///< per region: interface rows it touched
  std::vector<long> pops_;                   ///< per group
  /// Rows evaluated, per group (a group's check runs on one thread; the serial check of the
  /// interface-touched bodies' rows counts as the interface group's).
  std::vector<long> checked_;
  std::vector<char> found_;  ///< per group: its check pushed a row
  bool exhausted_ = false;
};

RegionSolve::RegionSolve(const ContactProblem& p, const std::vector<int>& region_of_row,
                         int n_regions, QueueWork& work)
    : p_(p),
      work_(work),
      reg_(region_of_row.data()),
      n_regions_(n_regions),
      n_threads_(std::min(n_regions, omp_get_max_threads())),
      n_(static_cast<Index>(p.rows.size())),
      n_bodies_(static_cast<Index>(p.v.size())),
      rows_(p.rows.data()),
      off_(p.body_offsets.data()),
      adj_(p.body_rows.data()),
      du_tol_(p.tol / p.h),
      du_tol2_(du_tol_ * du_tol_ * p.requeue * p.requeue),
      budget_(static_cast<long>(p.max_pops_per_contact * n_)),
      touched_(work.region_touched) {
  group_rows();
  pack_and_warm_start();
  book_ = start_book(work_, n_, n_bodies_, 0.0, false, checks_friction(p_));
  start_queues();
}

/// The rows of each region and the interface rows (group n_regions), in the initial order
/// (CSR: work_.group_offsets, work_.group_rows).
void RegionSolve::group_rows() {
  std::vector<Index>& group_off = work_.group_offsets;
  std::vector<Index>& group = work_.group_rows;
  group_off.assign(n_regions_ + 2, 0);
  for (Index r = 0; r < n_; ++r) ++group_off[group_of(r) + 1];
  for (int k = 0; k <= n_regions_; ++k) group_off[k + 1] += group_off[k];
  group.resize(n_);
  std::vector<Index> fill(group_off.begin(), group_off.end() - 1);
  const bool ordered = p_.order.size() == static_cast<std::size_t>(n_);
  for (Index k = 0; k < n_; ++k) {
    const Index r = ordered ? p_.order[k] : k;
    group[fill[group_of(r)]++] = r;
  }
}

/// The packed bodies, and the warm start: a region's rows move only its own grains (in
/// parallel), then the interface rows.
void RegionSolve::pack_and_warm_start() {
  work_.bodies.resize(n_bodies_);
  BodyState* bs = bs_ = work_.bodies.data();
  const ContactProblem& p = p_;
#pragma omp parallel for schedule(static) num_threads(n_threads_)
  for (Index i = 0; i < n_bodies_; ++i)
    bs[i] = BodyState{p.v[i], p.w[i], p.inv_mass[i], p.inv_inertia[i]};
  if (!p_.warm_start) return;
#pragma omp parallel for schedule(static, 1) num_threads(n_threads_)
  for (int k = 0; k < n_regions_; ++k) warm_group(k);
  warm_group(n_regions_);
}

/// The warm start of group k's rows (their P and M applied to their bodies).
void RegionSolve::warm_group(int k) {
  const Index* list = group_begin(k);
  for (Index j = 0, e = group_size(k); j < e; ++j) {
    const ContactRow& c = p_.rows[list[j]];
    const RollingRow* rr = rolling_row(p_, list[j]);
    const Vec3 nxp = c.n.cross(c.P);
    const Vec3 M = rr ? rr->M : Vec3::Zero();
    BodyState& A = bs_[c.a];
    A.v += A.im * c.P;
    A.w += A.ii * (M - c.ra * nxp);
    if (c.b >= 0) {
      BodyState& B = bs_[c.b];
      B.v -= B.im * c.P;
      B.w -= B.ii * (M + c.rb * nxp);
    }
  }
}

/// Every row queued in its group's queue, in the initial order; the counters at zero.
void RegionSolve::start_queues() {
  touched_.resize(n_regions_ + 1);
  for (TouchedList& tl : touched_) tl.reset(n_bodies_);
  work_.queued.assign(n_, 1);
  queued_ = work_.queued.data();
  q_.resize(n_regions_ + 1);  // q_[n_regions_]: interface rows
  for (int k = 0; k <= n_regions_; ++k) {
    q_[k].reset(group_size(k) + 1);  // + 1: drain_region's branch-free push
    for (Index j = 0, e = group_size(k); j < e; ++j) q_[k].push(group_begin(k)[j]);
  }
  pending_.resize(n_regions_);
  pops_.assign(n_regions_ + 1, 0);
  checked_.assign(n_regions_ + 1, 0);
  found_.assign(n_regions_ + 1, 0);
}

template <bool Rolling>
SolveResult RegionSolve::run() {
  SolveResult res;
  while (!exhausted_) {
    ++res.sweeps;  // rounds of (parallel region phase, serial interface phase)
    parallel_phase<Rolling>();
    queue_pending();
    serial_phase<Rolling>();
    if (exhausted_) break;
    if (queues_empty() && !check_pass()) break;
  }
  unpack();
  for (long x : pops_) res.pops += x;
  for (long x : checked_) res.checked += x;
  if (exhausted_) res.status = SolveStatus::budget_exhausted;
  return res;
}

/// Each region drains its own queue (drain_region), on thread-local copies of its queue,
/// touched list and pending rows.
template <bool Rolling>
void RegionSolve::parallel_phase() {
#pragma omp parallel for schedule(static, 1) num_threads(n_threads_)
  for (int k = 0; k < n_regions_; ++k) {
    RowFifo f = std::move(q_[k]);
    TouchedList tl = std::move(touched_[k]);
    std::vector<Index> pend = std::move(pending_[k]);
    long pk = pops_[k];
    drain_region<Rolling>(p_, bs_, reg_, queued_, book_, f, tl, pend, pk, budget_, du_tol2_);
    q_[k] = std::move(f);
    touched_[k] = std::move(tl);
    pending_[k] = std::move(pend);
    pops_[k] = pk;
  }
}

/// After the parallel phase: a region queue left non-empty has used its budget; the interface
/// rows the regions' pops touched go into the interface queue.
void RegionSolve::queue_pending() {
  for (int k = 0; k < n_regions_; ++k) {
    if (!q_[k].empty()) exhausted_ = true;
    for (Index s : pending_[k])
      if (!queued_[s]) {
        queued_[s] = 1;
        q_[n_regions_].push(s);
      }
    pending_[k].clear();
  }
}

/// The serial phase: the interface rows, and also the regions' rows while the regions hold
/// too little work to pay for a parallel phase (the tail of a solve is many short waves
/// across the interface: a fork/join per wave cost more than the wave itself).
template <bool Rolling>
void RegionSolve::serial_phase() {
  const RowPop kernel{rows_, p_.rolling_rows.data(), bs_, queued_, du_tol2_, kRelax};
  std::size_t work_left = region_work();  // queued region rows
  // the serial phase's requeue: a row into its region's queue or the interface queue
  auto requeue = [&](const ContactRow& c) {
    for_rows_of_bodies(c, off_, adj_, [&](Index s) {
      if (queued_[s]) return;
      queued_[s] = 1;
      q_[group_of(s)].push(s);
    });
    work_left = region_work();
  };
  int next_region = 0;
  while (!exhausted_) {
    int src = n_regions_;
    if (q_[n_regions_].empty()) {
      if (work_left == 0 || work_left >= kMinParallelWork) break;
      while (q_[next_region].empty()) next_region = (next_region + 1) % n_regions_;
      src = next_region;
    }
    RowFifo& f = q_[src];
    if (pops_[src] >= budget_) {
      exhausted_ = true;
      break;
    }
    const Index r = f.pop();
    prefetch_ahead(f.ring(), f.head, f.count, rows_, bs_);
    if (src < n_regions_) --work_left;
    ++pops_[src];
    kernel.pop<Rolling>(r, book_, touched_[n_regions_], requeue);
  }
}

/// Empty queues: the check pass (drain_queue's). First the region rows of the bodies the
/// interface pops moved (serially: those bodies belong to any region), then the regions' rows
/// in parallel (each pushes only into its own queue), then the interface rows. Returns whether
/// a row was pushed.
bool RegionSolve::check_pass() {
  bool any = false;
  TouchedList& serial_touched = touched_[n_regions_];
  for (Index body : serial_touched) {
    book_.touched[body] = 0;
    for (Index j = off_[body], e = off_[body + 1]; j < e; ++j)
      if (reg_[adj_[j]] >= 0) any |= check_row(adj_[j], q_[reg_[adj_[j]]], checked_[n_regions_]);
  }
  serial_touched.clear();
#pragma omp parallel for schedule(static, 1) num_threads(n_threads_)
  for (int k = 0; k < n_regions_; ++k) {
    RowFifo f = std::move(q_[k]);
    found_[k] = check_group(k, f);
    q_[k] = std::move(f);
  }
  found_[n_regions_] = check_group(n_regions_, q_[n_regions_]);
  for (char f : found_) any = any || f != 0;
  return any;
}

/// The check of group k's rows into its queue f. The rows evaluated are those whose drift
/// bound exceeds du_tol: of the region's touched bodies, or, when more than a quarter of the
/// region's share of the bodies is touched (a settled pile), a sweep over all the region's rows
/// (the same rows, in row order); the interface group is always swept. Returns whether a row
/// was pushed.
bool RegionSolve::check_group(int k, RowFifo& f) {
  bool any = false;
  long n_checked = 0;  // a local: the groups' counters side by side would share a line
  TouchedList& tl = touched_[k];
  if (k == n_regions_ || 4 * static_cast<Index>(tl.size()) * n_regions_ > n_bodies_) {
    for (Index body : tl) book_.touched[body] = 0;
    tl.clear();
    const Index* list = group_begin(k);
    for (Index j = 0, e = group_size(k); j < e; ++j) any |= check_row(list[j], f, n_checked);
  } else {
    for (Index body : tl) {
      book_.touched[body] = 0;
      for (Index j = off_[body], e = off_[body + 1]; j < e; ++j)
        if (reg_[adj_[j]] == k) any |= check_row(adj_[j], f, n_checked);
    }
    tl.clear();
  }
  checked_[k] += n_checked;
  return any;
}

/// Row s's check (DriftBook::check_row) unless queued, a violator pushed into f; whether it was.
bool RegionSolve::check_row(Index s, RowFifo& f, long& n_checked) {
  if (queued_[s]) return false;
  return book_.check_row(s, rows_, bs_, du_tol_, n_checked, [&](Index t) {
    queued_[t] = 1;
    f.push(t);
  });
}

/// Rows queued in the regions' queues.
std::size_t RegionSolve::region_work() const {
  std::size_t w = 0;
  for (int k = 0; k < n_regions_; ++k) w += q_[k].count;
  return w;
}

bool RegionSolve::queues_empty() const {
  for (const RowFifo& f : q_)
    if (!f.empty()) return false;
  return true;
}

/// The packed bodies' velocities back into p.
void RegionSolve::unpack() {
  const BodyState* bs = bs_;
  const ContactProblem& p = p_;
#pragma omp parallel for schedule(static) num_threads(n_threads_)
  for (Index i = 0; i < n_bodies_; ++i) {
    p.v[i] = bs[i].v;
    p.w[i] = bs[i].w;
  }
}

}  // namespace

SolveResult QueueSolver::solve(const ContactProblem& p) {
  if (p.rows.empty()) {
    if (p.warm_start) apply_warm_start(p);
    return SolveResult{};
  }
  pack_bodies(p, work_.bodies);
  warm_start(p, work_);
  SolveResult res = p.rolling ? drain_queue<true>(p, work_) : drain_queue<false>(p, work_);
  unpack_bodies(p, work_.bodies);
  return res;
}

SolveResult QueueSolver::solve_regions(const ContactProblem& p,
                                       const std::vector<int>& region_of_row, int n_regions) {
  if (n_regions <= 1 || p.rows.empty()) return solve(p);
  RegionSolve s(p, region_of_row, n_regions, work_);
  return p.rolling ? s.run<true>() : s.run<false>();
}

SolveResult GaussSeidelSolver::solve(const ContactProblem& p) {
  SolveResult res;
  if (p.warm_start) apply_warm_start(p);
  const Index n = static_cast<Index>(p.rows.size());
  if (n == 0) return res;
  Vec3* v = p.v.data();
  Vec3* w = p.w.data();
  const double* im = p.inv_mass.data();
  const double* ii = p.inv_inertia.data();
  const int max_sweeps = std::max(1, static_cast<int>(p.max_pops_per_contact));
  while (true) {
    if (res.sweeps >= max_sweeps) {
      res.status = SolveStatus::budget_exhausted;
      break;
    }
    double worst = 0.0;
    for (std::size_t r = 0; r < p.rows.size(); ++r)
      worst = std::max(worst, solve_contact(p.rows[r], rolling_row(p, r), v, w, im, ii));
    worst = std::sqrt(worst);
    ++res.sweeps;
    res.pops += n;
    res.last_change = worst * p.h;
    if (worst * p.h <= p.tol) break;
  }
  return res;
}

}  // namespace sortflow::nscd
