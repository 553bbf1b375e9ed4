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

using Fifo = RowFifo;

/// Prefetch the row four pops ahead and the bodies of the row two pops ahead.
inline void prefetch_ahead(const Fifo& f, const ContactRow* rows, const BodyState* bs) {
  if (f.count > 4) {
    const ContactRow* r2 = rows + f.peek(4);
    __builtin_prefetch(r2, 1);
    __builtin_prefetch(reinterpret_cast<const char*>(r2) + 64, 1);
  }
  if (f.count > 2) {
    const ContactRow& r1 = rows[f.peek(2)];
    __builtin_prefetch(bs + r1.a, 1);
    if (r1.b >= 0) __builtin_prefetch(bs + r1.b, 1);
  }
}

}  // namespace

namespace {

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
  /// The check pass over the rows of the touched bodies: calls push(s) for every row s not
  /// queued whose violation (of the normal law; with `friction`, of both local laws) may
  /// exceed (bound) and does exceed du_tol.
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
      for (Index s = 0; s < n_rows; ++s) {
        if (in_q(s)) continue;
        const double ds = drift_of(s);
        if (ds - stamp[s] <= du_tol) continue;
        ++checked;
        const double viol = violation(rows[s], bs);
        if (viol > du_tol)
          push(s);
        else
          stamp[s] = ds - viol;
      }
      return;
    }
    for (Index body : touched_list) {
      touched[body] = 0;
      for (Index k = off[body], e = off[body + 1]; k < e; ++k) {
        const Index s = adj[k];
        if (in_q(s)) continue;
        const double ds = drift_of(s);
        if (ds - stamp[s] <= du_tol) continue;  // cannot violate by more than du_tol
        ++checked;
        const double viol = violation(rows[s], bs);
        if (viol > du_tol)
          push(s);
        else
          stamp[s] = ds - viol;
      }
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

/// solve_exceeds on row r of p, with its rolling resistance if the problem has any.
inline PopResult solve_row_exceeds(const ContactProblem& p, Index r, BodyState* bs, double du_tol2,
                                   double relax, double& dpn, double& dpt2) {
  ContactRow& c = p.rows[r];
  return p.rolling ? solve_exceeds<true>(c, rolling_row(p, r), bs, du_tol2, relax, dpn, dpt2)
                   : solve_exceeds<false>(c, nullptr, bs, du_tol2, relax, dpn, dpt2);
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
  work.queue.resize(n + 1);  // one slot more than rows: see push_unqueued
  work.queued.assign(n, 1);
  Index* q = work.queue.data();
  char* in_q = work.queued.data();
  TouchedList& touched_list = work.touched_list;
  const Index* order = p.order.size() == static_cast<std::size_t>(n) ? p.order.data() : nullptr;
  const double relax = p.relax;
  DriftBook book = start_book(work, n, n_bodies, (relax - 1.0) / relax, relax != 1.0,
                              !Rolling && checks_friction(p));
  // the ring buffer of the rows requeued (all rows start queued: the first sweep visits them in
  // the initial order, and the rows its pops requeue line up behind them, as in one FIFO)
  std::size_t head = 0, count = 0;
  const std::size_t cap = static_cast<std::size_t>(n) + 1;
  const long budget = static_cast<long>(p.max_pops_per_contact * n);
  const double du_tol = p.tol / p.h;
  const double du_tol2 = du_tol * du_tol * p.requeue * p.requeue;
  auto push = [&](Index s) {
    in_q[s] = 1;
    std::size_t tail = head + count;
    if (tail >= cap) tail -= cap;
    q[tail] = s;
    ++count;
  };
  // push(s) unless s is queued, without a branch on it (in a fluidised bed it is not
  // predictable: the neighbour loops below were ~1/5 of the drain): the tail slot is always
  // written and taken only when s was not queued (count <= n, so the slot is free: the ring
  // has n + 1).
  auto push_unqueued = [&](Index s) __attribute__((always_inline)) {
    std::size_t tail = head + count;
    if (tail >= cap) tail -= cap;
    q[tail] = s;
    count += !in_q[s];
    in_q[s] = 1;
  };
  auto prefetch_bodies = [&](const ContactRow& c) {
    __builtin_prefetch(bs + c.a, 1);
    if (c.b >= 0) __builtin_prefetch(bs + c.b, 1);
  };
  // one pop of row r; r stays marked while its neighbours are pushed, so it is not pushed again
  auto pop = [&](Index r) __attribute__((always_inline)) {
    ++res.pops;
    ContactRow& c = rows[r];
    double dpn, dpt2;
    RollingRow* rr = Rolling ? p.rolling_rows.data() + r : nullptr;
    const PopResult pr = solve_exceeds<Rolling>(c, rr, bs, du_tol2, relax, dpn, dpt2);
    if (pr == PopResult::exceeded) {
      for (Index k = off[c.a], e = off[c.a + 1]; k < e; ++k) push_unqueued(adj[k]);
      if (c.b >= 0)
        for (Index k = off[c.b], e = off[c.b + 1]; k < e; ++k) push_unqueued(adj[k]);
      book.exceeded(r, c, dpn);
    } else if (pr == PopResult::below) {
      book.below(r, c, bs, dpn, dpt2, touched_list);
    } else {
      book.unchanged(r, c, dpn, touched_list);
    }
    in_q[r] = 0;
  };
  // the first sweep, in the initial order; rows are read in sequence (the bodies of the row two
  // pops ahead are prefetched)
  constexpr Index kBodyAhead = 2;
  const Index n_first = static_cast<Index>(std::min<long>(n, budget));
  for (Index k = 0; k < n_first; ++k) {
    if (k + kBodyAhead < n) prefetch_bodies(rows[order ? order[k + kBodyAhead] : k + kBodyAhead]);
    pop(order ? order[k] : k);
  }
  if (n_first < n) {
    res.status = SolveStatus::budget_exhausted;
    return res;
  }
  for (;;) {
    if (count == 0) {
      // Empty queue: small changes of several neighbours may add up to an overlap beyond tol;
      // requeue the violators among the rows of the touched bodies.
      ++res.sweeps;
      book.check(
          touched_list, rows, bs, off, adj, du_tol, [&](Index s) { return in_q[s] != 0; }, push, n,
          n_bodies);
      if (count == 0) break;
    }
    if (res.pops >= budget) {
      res.status = SolveStatus::budget_exhausted;
      break;
    }
    const Index r = q[head];
    head = head + 1 == cap ? 0 : head + 1;
    --count;
    // prefetch a few pops ahead: the row kRowAhead pops ahead, and the bodies of the row
    // kBodyAhead pops ahead (its line was prefetched kRowAhead - kBodyAhead pops ago)
    constexpr std::size_t kRowAhead = 4;
    if (count > kRowAhead) {
      std::size_t k2 = head + kRowAhead;
      if (k2 >= cap) k2 -= cap;
      const ContactRow* r2 = rows + q[k2];
      __builtin_prefetch(r2, 1);
      __builtin_prefetch(reinterpret_cast<const char*>(r2) + 64, 1);
    }
    if (count > static_cast<std::size_t>(kBodyAhead)) {
      std::size_t k1 = head + kBodyAhead;
      if (k1 >= cap) k1 -= cap;
      prefetch_bodies(rows[q[k1]]);
    }
    pop(r);
  }
  res.checked = book.checked;
  return res;
}

}  // namespace

namespace {

/// One region's drain in the parallel phase of solve_regions: pops the region's queue f until
/// it is empty or `pops` reaches `budget`; a pop above the requeue threshold queues the region
/// rows of its bodies in f and appends their interface rows not queued to `pend` (the serial
/// phase queues them). Everything a pop writes (the queue's head and count, the counters) is a
/// local: side by side in the solver's vectors, the threads' heads, counts and sizes share
/// cache lines, and writing them at every pop cost ~4x the pop (a 3,000-grain pile on 2
/// threads: 171 ns per pop against 47 serial).
template <bool Rolling>
void drain_region(const ContactProblem& p, BodyState* bs, const int* reg, char* queued,
                  DriftBook& book_ref, RowFifo& f, TouchedList& tl, std::vector<Index>& pend,
                  long& pops, long budget, double du_tol2) {
  DriftBook book = book_ref;
  ContactRow* rows = p.rows.data();
  const Index* off = p.body_offsets.data();
  const Index* adj = p.body_rows.data();
  Index* qb = f.buf.data();
  const std::size_t cap = f.buf.size();
  std::size_t head = f.head, count = f.count;
  long pk = pops;
  // a region row is pushed unless queued without a branch on it (as drain_queue's
  // push_unqueued; the region's ring has one slot more than its rows)
  auto push_rows_of = [&](Index body) {
    for (Index k = off[body], e = off[body + 1]; k < e; ++k) {
      const Index s = adj[k];
      if (reg[s] < 0) {  // interface row (few): deferred to the serial phase
        if (!queued[s]) pend.push_back(s);
        continue;
      }
      std::size_t tail = head + count;
      if (tail >= cap) tail -= cap;
      qb[tail] = s;
      count += !queued[s];
      queued[s] = 1;
    }
  };
  while (count > 0 && pk < budget) {
    // prefetch: the row four pops ahead, the bodies of the row two pops ahead
    if (count > 4) {
      std::size_t k2 = head + 4;
      if (k2 >= cap) k2 -= cap;
      const ContactRow* r2 = rows + qb[k2];
      __builtin_prefetch(r2, 1);
      __builtin_prefetch(reinterpret_cast<const char*>(r2) + 64, 1);
    }
    if (count > 2) {
      std::size_t k1 = head + 2;
      if (k1 >= cap) k1 -= cap;
      const ContactRow& r1 = rows[qb[k1]];
      __builtin_prefetch(bs + r1.a, 1);
      if (r1.b >= 0) __builtin_prefetch(bs + r1.b, 1);
    }
    const Index r = qb[head];
    head = head + 1 == cap ? 0 : head + 1;
    --count;
    ++pk;
    ContactRow& c = rows[r];
    double dpn, dpt2;
    RollingRow* rr = Rolling ? p.rolling_rows.data() + r : nullptr;
    // no over-relaxation in the region queue (see solve_regions)
    const PopResult pr = solve_exceeds<Rolling>(c, rr, bs, du_tol2, 1.0, dpn, dpt2);
    if (pr == PopResult::exceeded) {
      // r stays marked while its neighbours are pushed, so it is not pushed again
      push_rows_of(c.a);
      if (c.b >= 0) push_rows_of(c.b);
      book.exceeded(r, c, dpn);
    } else if (pr == PopResult::below) {
      book.below(r, c, bs, dpn, dpt2, tl);
    } else {
      book.unchanged(r, c, dpn, tl);
    }
    queued[r] = 0;
  }
  f.head = head;
  f.count = count;
  pops = pk;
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
  const Index n = static_cast<Index>(p.rows.size());
  if (n_regions <= 1 || n == 0) return solve(p);
  SolveResult res;
  const Index n_bodies = static_cast<Index>(p.v.size());
  const int n_threads = std::min(n_regions, omp_get_max_threads());
  const int* reg = region_of_row.data();
  // the rows of each region and the interface rows (group n_regions), in the initial order
  std::vector<Index>& group_off = work_.group_offsets;
  std::vector<Index>& group = work_.group_rows;
  group_off.assign(n_regions + 2, 0);
  for (Index r = 0; r < n; ++r) ++group_off[(reg[r] < 0 ? n_regions : reg[r]) + 1];
  for (int k = 0; k <= n_regions; ++k) group_off[k + 1] += group_off[k];
  group.resize(n);
  {
    std::vector<Index> fill(group_off.begin(), group_off.end() - 1);
    const bool ordered = p.order.size() == static_cast<std::size_t>(n);
    for (Index k = 0; k < n; ++k) {
      const Index r = ordered ? p.order[k] : k;
      group[fill[reg[r] < 0 ? n_regions : reg[r]]++] = r;
    }
  }
  auto group_begin = [&](int k) { return group.data() + group_off[k]; };
  auto group_size = [&](int k) { return group_off[k + 1] - group_off[k]; };

  work_.bodies.resize(n_bodies);
  BodyState* bs = work_.bodies.data();
#pragma omp parallel for schedule(static) num_threads(n_threads)
  for (Index i = 0; i < n_bodies; ++i)
    bs[i] = BodyState{p.v[i], p.w[i], p.inv_mass[i], p.inv_inertia[i]};
  // the warm start: a region's rows move only its own grains (in parallel), then the
  // interface rows
  auto warm_group = [&](int k) {
    if (!p.warm_start) return;
    const Index* list = group_begin(k);
    for (Index j = 0, e = group_size(k); j < e; ++j) {
      const ContactRow& c = p.rows[list[j]];
      const RollingRow* rr = rolling_row(p, list[j]);
      const Vec3 nxp = c.n.cross(c.P);
      const Vec3 M = rr ? rr->M : Vec3::Zero();
      BodyState& A = bs[c.a];
      A.v += A.im * c.P;
      A.w += A.ii * (M - c.ra * nxp);
      if (c.b >= 0) {
        BodyState& B = bs[c.b];
        B.v -= B.im * c.P;
        B.w -= B.ii * (M + c.rb * nxp);
      }
    }
  };
#pragma omp parallel for schedule(static, 1) num_threads(n_threads)
  for (int k = 0; k < n_regions; ++k) warm_group(k);
  warm_group(n_regions);

  ContactRow* rows = p.rows.data();
  const Index* off = p.body_offsets.data();
  const Index* adj = p.body_rows.data();
  const double du_tol = p.tol / p.h;
  const double du_tol2 = du_tol * du_tol * p.requeue * p.requeue;
  // the check pass of drain_queue, with a touched list per region (a region's rows only move
  // its own grains, so the parallel phase writes drift and touched flags without races)
  DriftBook book = start_book(work_, n, n_bodies, 0.0, false, checks_friction(p));
  std::vector<TouchedList>& touched_lists = work_.region_touched;
  touched_lists.resize(n_regions + 1);
  for (TouchedList& tl : touched_lists) tl.reset(n_bodies);
  work_.queued.assign(n, 1);
  char* queued = work_.queued.data();

  std::vector<Fifo> q(n_regions + 1);  // q[n_regions]: interface rows
  for (int k = 0; k <= n_regions; ++k) {
    q[k].reset(group_size(k) + 1);  // + 1: drain_region's branch-free push
    for (Index j = 0, e = group_size(k); j < e; ++j) q[k].push(group_begin(k)[j]);
  }
  // No over-relaxation here: with friction the relaxed iteration is not guaranteed to converge
  // for every visiting order, and with omega = 1.5 this interleaving of regions and interface
  // did not converge within the budget at tol 1e-13 (test_contact_pile); omega = 1 did.
  const double relax = 1.0;
  std::vector<std::vector<Index>> pending(n_regions);  // interface rows touched by a region
  std::vector<long> pops(n_regions + 1, 0);
  // each queue (regions, interface) may use the whole budget of the problem: the interface
  // queue holds few rows but is drained many times (a budget per queue's own size exhausted
  // it on test_contact_pile at tol 1e-13, where the region queue needs ~25x the pops of GS)
  const long budget = static_cast<long>(p.max_pops_per_contact * n);
  bool exhausted = false;
  // the serial phase's requeue: a row into its region's queue or the interface queue
  auto push_neighbours = [&](Index r, const ContactRow& c) {
    for (Index body : {c.a, c.b}) {
      if (body < 0) continue;
      for (Index k = off[body]; k < off[body + 1]; ++k) {
        const Index s = adj[k];
        if (s == r || queued[s]) continue;
        queued[s] = 1;
        q[reg[s] < 0 ? n_regions : reg[s]].push(s);
      }
    }
  };
  // The check of one group's rows (drain_queue's check pass): a region's rows in parallel, the
  // interface rows after them. The rows evaluated are those whose drift bound exceeds du_tol:
  // of the region's touched bodies, or, when more than a quarter of the region's share of the
  // bodies is touched (a settled pile), a sweep over all the region's rows (the same rows, in
  // row order); the interface group is always swept. Returns whether a row was pushed.
  // rows evaluated, per group (a group's check runs on one thread; the serial check of the
  // interface-touched bodies' rows counts as the interface group's)
  std::vector<long> checked(n_regions + 1, 0);
  auto check_row = [&](Index s, Fifo& f, long& n_checked) {
    if (queued[s]) return false;
    const double ds = book.drift_of(s);
    if (ds - book.stamp[s] <= du_tol) return false;
    ++n_checked;
    const double viol = book.violation(rows[s], bs);
    if (viol <= du_tol) {
      book.stamp[s] = ds - viol;
      return false;
    }
    queued[s] = 1;
    f.push(s);
    return true;
  };
  auto check_group = [&](int k, Fifo& f) {
    bool any = false;
    long n_checked = 0;  // a local: the groups' counters side by side would share a line
    TouchedList& tl = touched_lists[k];
    if (k == n_regions || 4 * static_cast<Index>(tl.size()) * n_regions > n_bodies) {
      for (Index body : tl) book.touched[body] = 0;
      tl.clear();
      const Index* list = group_begin(k);
      for (Index j = 0, e = group_size(k); j < e; ++j) any |= check_row(list[j], f, n_checked);
    } else {
      for (Index body : tl) {
        book.touched[body] = 0;
        for (Index j = off[body], e = off[body + 1]; j < e; ++j)
          if (reg[adj[j]] == k) any |= check_row(adj[j], f, n_checked);
      }
      tl.clear();
    }
    checked[k] += n_checked;
    return any;
  };
  std::vector<char> found(n_regions + 1, 0);
  while (!exhausted) {
    // rounds of (parallel region phase, serial interface phase)
    ++res.sweeps;
    // Parallel phase: each region drains its own queue (drain_region).
#pragma omp parallel for schedule(static, 1) num_threads(n_threads)
    for (int k = 0; k < n_regions; ++k) {
      Fifo f = std::move(q[k]);
      TouchedList tl = std::move(touched_lists[k]);
      std::vector<Index> pend = std::move(pending[k]);
      long pk = pops[k];
      if (p.rolling)
        drain_region<true>(p, bs, reg, queued, book, f, tl, pend, pk, budget, du_tol2);
      else
        drain_region<false>(p, bs, reg, queued, book, f, tl, pend, pk, budget, du_tol2);
      q[k] = std::move(f);
      touched_lists[k] = std::move(tl);
      pending[k] = std::move(pend);
      pops[k] = pk;
    }
    for (int k = 0; k < n_regions; ++k) {
      if (!q[k].empty()) exhausted = true;
      for (Index s : pending[k])
        if (!queued[s]) {
          queued[s] = 1;
          q[n_regions].push(s);
        }
      pending[k].clear();
    }
    // Serial phase: the interface rows, and also the regions' rows while the regions hold
    // too little work to pay for a parallel phase (the tail of a solve is many short waves
    // across the interface: a fork/join per wave cost more than the wave itself).
    constexpr std::size_t kMinParallelWork = 256;  // queued region rows
    auto region_work = [&] {
      std::size_t w = 0;
      for (int k = 0; k < n_regions; ++k) w += q[k].count;
      return w;
    };
    std::size_t work_left = region_work();
    int next_region = 0;
    while (!exhausted) {
      int src = n_regions;
      if (q[n_regions].empty()) {
        if (work_left == 0 || work_left >= kMinParallelWork) break;
        while (q[next_region].empty()) next_region = (next_region + 1) % n_regions;
        src = next_region;
      }
      Fifo& f = q[src];
      if (pops[src] >= budget) {
        exhausted = true;
        break;
      }
      prefetch_ahead(f, rows, bs);
      Index r = f.pop();
      if (src < n_regions) --work_left;
      queued[r] = 0;
      ++pops[src];
      ContactRow& c = rows[r];
      double dpn, dpt2;
      const PopResult pr = solve_row_exceeds(p, r, bs, du_tol2, relax, dpn, dpt2);
      if (pr == PopResult::exceeded) {
        push_neighbours(r, c);
        work_left = region_work();
        book.exceeded(r, c, dpn);
      } else if (pr == PopResult::below) {
        book.below(r, c, bs, dpn, dpt2, touched_lists[n_regions]);
      } else {
        book.unchanged(r, c, dpn, touched_lists[n_regions]);
      }
    }
    if (exhausted) break;
    bool any = false;
    for (int k = 0; k <= n_regions; ++k) any = any || !q[k].empty();
    if (!any) {
      // Empty queues: the check pass. First the region rows of the bodies the interface pops
      // moved (serially: those bodies belong to any region), then the regions' rows in
      // parallel (each pushes only into its own queue), then the interface rows.
      for (Index body : touched_lists[n_regions]) {
        book.touched[body] = 0;
        for (Index j = off[body], e = off[body + 1]; j < e; ++j)
          if (reg[adj[j]] >= 0) any |= check_row(adj[j], q[reg[adj[j]]], checked[n_regions]);
      }
      touched_lists[n_regions].clear();
#pragma omp parallel for schedule(static, 1) num_threads(n_threads)
      for (int k = 0; k < n_regions; ++k) {
        Fifo f = std::move(q[k]);
        found[k] = check_group(k, f);
        q[k] = std::move(f);
      }
      found[n_regions] = check_group(n_regions, q[n_regions]);
      for (char f : found) any = any || f != 0;
      if (!any) break;
    }
  }
#pragma omp parallel for schedule(static) num_threads(n_threads)
  for (Index i = 0; i < n_bodies; ++i) {
    p.v[i] = bs[i].v;
    p.w[i] = bs[i].w;
  }
  for (long x : pops) res.pops += x;
  for (long x : checked) res.checked += x;
  if (exhausted) res.status = SolveStatus::budget_exhausted;
  return res;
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
