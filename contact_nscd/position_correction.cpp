#include "contact_nscd/position_correction.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

namespace sortflow::nscd {

namespace {

constexpr double kInactive = 1e300;

/// d*: the least normal separation change a row asks of the correction (m).
inline double target_of(double g, double slop, double limit) {
  return g < -limit ? -g - slop : -g - limit;
}

/// d = (dx_a - dx_b) . n of a row.
inline double separation(const ContactRow& c, const Vec3* dx) {
  const Vec3 d = c.b >= 0 ? Vec3(dx[c.a] - dx[c.b]) : dx[c.a];
  return d.dot(c.n);
}

/// The local solve of a row of start gap g and multiplier lam: the new multiplier.
inline double solved_lambda(const PositionProblem& p, const ContactRow& c, double g, double lam,
                            const Vec3* dx) {
  return std::max(0.0, lam + (target_of(g, p.slop, p.limit) - separation(c, dx)) * c.inv_w_nn);
}

/// Whether the check pass requeues an active row: its separation short of its target by
/// more than tol, or a pushing row (lam > 0) beyond it by more than tol.
inline bool violates(const PositionProblem& p, const ContactRow& c, double g, double lam,
                     const Vec3* dx) {
  const double viol = target_of(g, p.slop, p.limit) - separation(c, dx);
  return viol > p.tol || (lam > 0.0 && -viol > p.tol);
}

/// The budget of a solve: max_pops_per_contact pops per row.
inline long budget_of(const PositionProblem& p) {
  return static_cast<long>(p.max_pops_per_contact * static_cast<double>(p.rows.size()));
}

}  // namespace

void PositionCorrector::RowQueue::reset(Index n_rows) {
  q.reset(n_rows);
  moved.clear();
  touched.clear();
  seen.clear();
  pend.clear();
  pops = 0;
}

PositionResult PositionCorrector::solve(const PositionProblem& p) {
  reset(p);
  const bool by_regions =
      p.n_regions > 1 && p.region_of_row.size() == p.rows.size() && !p.rows.empty();
  return by_regions ? solve_regions(p) : solve_serial(p);
}

void PositionCorrector::reset(const PositionProblem& p) {
  const Index n = static_cast<Index>(p.rows.size());
  const Index n_bodies = static_cast<Index>(p.inv_mass.size());
  // the previous solve's displacements are forgotten; the other arrays are zero between solves
  for (Index i : moved_) {
    dx_[i].setZero();
    moved_flag_[i] = 0;
  }
  moved_.clear();
  dx_.resize(n_bodies, Vec3::Zero());
  moved_flag_.resize(n_bodies, 0);
  lambda_.resize(n, 0.0);
  queued_.resize(n, 0);
  row_seen_.resize(n, 0);
}

PositionResult PositionCorrector::solve_serial(const PositionProblem& p) {
  PositionResult res;
  const Index n = static_cast<Index>(p.rows.size());
  if (n == 0) return res;
  RowQueue& w = serial_;
  w.reset(n);
  auto push = [&](Index s) {
    queued_[s] = 1;
    w.q.push(s);
  };
  // targets from the gaps of the start (the gaps are updated only at the end)
  for (Index r = 0; r < n; ++r)
    if (p.gap[r] < -p.limit) push(r);
  res.n_seeds = static_cast<Index>(w.q.count);
  if (w.q.empty()) return res;
  const long budget = budget_of(p);
  for (;;) {
    while (!w.q.empty() && w.pops < budget) pop(p, w.q.pop(), w, push);
    if (!w.q.empty()) {
      res.status = SolveStatus::budget_exhausted;
      break;
    }
    check(p, w, push);  // the rows of the bodies moved since the last check
    if (w.q.empty()) break;
  }
  res.pops = w.pops;
  forget(w);
  update_gaps(p);
  clear_queue(w);
  return res;
}

template <class Requeue>
void PositionCorrector::pop(const PositionProblem& p, Index r, RowQueue& w, Requeue&& requeue) {
  queued_[r] = 0;
  ++w.pops;
  const ContactRow& c = p.rows[r];
  const double* im = p.inv_mass.data();
  const double lam = lambda_[r];
  const double lam1 = solved_lambda(p, c, p.gap[r], lam, dx_.data());
  const double dl = lam1 - lam;
  if (dl == 0.0) return;
  if (!row_seen_[r]) {
    row_seen_[r] = 1;
    w.seen.push_back(r);
  }
  lambda_[r] = lam1;
  move(c.a, (im[c.a] * dl) * c.n, w);
  if (c.b >= 0) move(c.b, (-im[c.b] * dl) * c.n, w);
  if (std::abs(dl) / c.inv_w_nn > p.requeue * p.tol) {
    const Index* off = p.body_offsets.data();
    const Index* adj = p.body_rows.data();
    for (Index body : {c.a, c.b}) {
      if (body < 0) continue;
      for (Index k = off[body]; k < off[body + 1]; ++k)
        if (adj[k] != r && !queued_[adj[k]]) requeue(adj[k]);
    }
  }
}

void PositionCorrector::move(Index i, const Vec3& d, RowQueue& w) {
  dx_[i] += d;
  // moved_flag_ bit 1: moved in this solve; bit 2: moved since the last check pass
  if (!(moved_flag_[i] & 1)) w.moved.push_back(i);
  if (!(moved_flag_[i] & 2)) w.touched.push_back(i);
  moved_flag_[i] |= 3;
}

template <class Requeue>
void PositionCorrector::check(const PositionProblem& p, RowQueue& w, Requeue&& requeue) {
  const Index* off = p.body_offsets.data();
  const Index* adj = p.body_rows.data();
  for (Index i : w.touched) {
    moved_flag_[i] &= ~2;
    for (Index k = off[i]; k < off[i + 1]; ++k) {
      const Index s = adj[k];
      if (queued_[s] || p.gap[s] >= kInactive) continue;
      if (violates(p, p.rows[s], p.gap[s], lambda_[s], dx_.data())) requeue(s);
    }
  }
  w.touched.clear();
}

void PositionCorrector::forget(RowQueue& w) {
  for (Index r : w.seen) {
    lambda_[r] = 0.0;
    row_seen_[r] = 0;
  }
  w.seen.clear();
  moved_.insert(moved_.end(), w.moved.begin(), w.moved.end());
  w.moved.clear();
  for (Index i : w.touched) moved_flag_[i] &= ~2;
  w.touched.clear();
  w.pend.clear();
}

void PositionCorrector::update_gaps(const PositionProblem& p) {
  const Index* off = p.body_offsets.data();
  const Index* adj = p.body_rows.data();
  double* gap = p.gap.data();
  for (Index i : moved_) {
    for (Index k = off[i]; k < off[i + 1]; ++k) {
      const Index s = adj[k];
      if (row_seen_[s] || gap[s] >= kInactive) continue;
      row_seen_[s] = 1;
      gap_rows_.push_back(s);
      gap[s] += separation(p.rows[s], dx_.data());
    }
  }
  for (Index r : gap_rows_) row_seen_[r] = 0;
  gap_rows_.clear();
}

void PositionCorrector::clear_queue(RowQueue& w) {
  while (!w.q.empty()) queued_[w.q.pop()] = 0;
}

PositionResult PositionCorrector::solve_regions(const PositionProblem& p) {
  PositionResult res;
  const Index n = static_cast<Index>(p.rows.size());
  // (solve() has reset the arrays of the previous solve)
  regions_.resize(p.n_regions + 1);
  for (RowQueue& w : regions_) w.reset(n);
  for (Index r = 0; r < n; ++r)
    if (p.gap[r] < -p.limit) queue_row(p, r);
  for (const RowQueue& w : regions_) res.n_seeds += static_cast<Index>(w.q.count);
  if (res.n_seeds == 0) return res;
  // (A region's rows move only its own grains, so the parallel phases write dx, the flags and
  // lambda of disjoint bodies and rows; each thread's lists are its RowQueue.)
  const long budget = budget_of(p);
  bool exhausted = false;
  for (;;) {
    if (!drain_regions(p, budget)) {
      exhausted = true;
      break;
    }
    check_regions(p);
    if (queues_empty()) break;
  }
  for (const RowQueue& w : regions_) res.pops += w.pops;
  if (exhausted) res.status = SolveStatus::budget_exhausted;
  for (RowQueue& w : regions_) forget(w);
  update_gaps(p);
  for (RowQueue& w : regions_) clear_queue(w);
  return res;
}

void PositionCorrector::queue_row(const PositionProblem& p, Index s) {
  const int k = p.region_of_row[s];
  queued_[s] = 1;
  regions_[k < 0 ? p.n_regions : k].q.push(s);
}

void PositionCorrector::queue_from_region(const PositionProblem& p, RowQueue& w, Index s) {
  if (p.region_of_row[s] < 0)
    w.pend.push_back(s);
  else
    queue_row(p, s);
}

bool PositionCorrector::drain_regions(const PositionProblem& p, long budget) {
  const int nr = p.n_regions;
  const int n_threads = std::min(nr, omp_get_max_threads());
  while (!queues_empty()) {
#pragma omp parallel for schedule(static, 1) num_threads(n_threads)
    for (int k = 0; k < nr; ++k) {
      RowQueue& w = regions_[k];
      auto requeue = [&](Index s) { queue_from_region(p, w, s); };
      while (!w.q.empty() && w.pops < budget) pop(p, w.q.pop(), w, requeue);
    }
    bool left = false;  // a region's queue left: its budget ran out
    for (int k = 0; k < nr; ++k) left = left || !regions_[k].q.empty();
    queue_pending();
    if (left) return false;
    RowQueue& iface = regions_[nr];
    auto requeue = [&](Index s) { queue_row(p, s); };
    while (!iface.q.empty()) {
      if (iface.pops >= budget) return false;
      pop(p, iface.q.pop(), iface, requeue);
    }
  }
  return true;
}

void PositionCorrector::check_regions(const PositionProblem& p) {
  const int nr = p.n_regions;
  const int n_threads = std::min(nr, omp_get_max_threads());
#pragma omp parallel for schedule(static, 1) num_threads(n_threads)
  for (int k = 0; k < nr; ++k) {
    RowQueue& w = regions_[k];
    check(p, w, [&](Index s) { queue_from_region(p, w, s); });
  }
  check(p, regions_[nr], [&](Index s) { queue_row(p, s); });
  queue_pending();
}

void PositionCorrector::queue_pending() {
  RowQueue& iface = regions_.back();
  for (std::size_t k = 0; k + 1 < regions_.size(); ++k) {
    for (Index s : regions_[k].pend)
      if (!queued_[s]) {
        queued_[s] = 1;
        iface.q.push(s);
      }
    regions_[k].pend.clear();
  }
}

bool PositionCorrector::queues_empty() const {
  for (const RowQueue& w : regions_)
    if (!w.q.empty()) return false;
  return true;
}

}  // namespace sortflow::nscd
