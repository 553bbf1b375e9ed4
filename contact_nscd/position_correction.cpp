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

/// The local solve of a row of start gap g and multiplier lam: the new multiplier (the serial
/// and the region solves share it).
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

}  // namespace

PositionResult PositionCorrector::solve(const PositionProblem& p) {
  PositionResult res;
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
  if (p.n_regions > 1 && p.region_of_row.size() == p.rows.size() && n > 0)
    return solve_regions(p);
  if (n == 0) return res;

  const ContactRow* rows = p.rows.data();
  // targets from the gaps of the start (the gaps are updated only at the end)
  double* gap = p.gap.data();
  const double* g = gap;
  const double* im = p.inv_mass.data();
  const Index* off = p.body_offsets.data();
  const Index* adj = p.body_rows.data();
  Vec3* dx = dx_.data();
  RowFifo& q = queue_;
  q.reset(n);
  auto push = [&](Index s) {
    queued_[s] = 1;
    q.push(s);
  };
  for (Index r = 0; r < n; ++r)
    if (g[r] < -p.limit) push(r);
  res.n_seeds = static_cast<Index>(q.count);
  if (q.empty()) return res;

  // bodies moved since the last check pass (moved_flag_ bit 2), and the rows popped (lambda)
  std::vector<Index>& touched = checked_;
  touched.clear();
  rows_seen_.clear();
  auto move = [&](Index i, const Vec3& d) {
    dx[i] += d;
    if (!(moved_flag_[i] & 1)) moved_.push_back(i);
    if (!(moved_flag_[i] & 2)) touched.push_back(i);
    moved_flag_[i] |= 3;
  };
  const double requeue_len = p.requeue * p.tol;
  const long budget = static_cast<long>(p.max_pops_per_contact * n);
  for (;;) {
    while (!q.empty()) {
      if (res.pops >= budget) {
        res.status = SolveStatus::budget_exhausted;
        break;
      }
      const Index r = q.pop();
      queued_[r] = 0;
      ++res.pops;
      const ContactRow& c = rows[r];
      const double lam = lambda_[r];
      const double lam1 = solved_lambda(p, c, g[r], lam, dx);
      const double dl = lam1 - lam;
      if (dl == 0.0) continue;
      if (!row_seen_[r]) {
        row_seen_[r] = 1;
        rows_seen_.push_back(r);
      }
      lambda_[r] = lam1;
      move(c.a, (im[c.a] * dl) * c.n);
      if (c.b >= 0) move(c.b, (-im[c.b] * dl) * c.n);
      if (std::abs(dl) / c.inv_w_nn > requeue_len)
        for (Index body : {c.a, c.b}) {
          if (body < 0) continue;
          for (Index k = off[body]; k < off[body + 1]; ++k)
            if (adj[k] != r && !queued_[adj[k]]) push(adj[k]);
        }
    }
    if (res.status == SolveStatus::budget_exhausted) break;
    // check pass: the rows of the bodies moved since the last one
    for (Index i : touched) {
      moved_flag_[i] &= ~2;
      for (Index k = off[i]; k < off[i + 1]; ++k) {
        const Index s = adj[k];
        if (queued_[s] || g[s] >= kInactive) continue;
        if (violates(p, rows[s], g[s], lambda_[s], dx)) push(s);
      }
    }
    touched.clear();
    if (q.empty()) break;
  }
  // end-of-sub-step gaps of the rows of the moved bodies; forget lambda and the flags
  for (Index r : rows_seen_) {
    lambda_[r] = 0.0;
    row_seen_[r] = 0;
  }
  rows_seen_.clear();
  update_gaps(p);
  for (Index i : touched) moved_flag_[i] &= ~2;
  touched.clear();
  // leave the queue flags clear (a budget stop leaves rows queued)
  while (!q.empty()) queued_[q.pop()] = 0;
  return res;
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
      rows_seen_.push_back(s);
      gap[s] += separation(p.rows[s], dx_.data());
    }
  }
  for (Index r : rows_seen_) row_seen_[r] = 0;
  rows_seen_.clear();
}

PositionResult PositionCorrector::solve_regions(const PositionProblem& p) {
  PositionResult res;
  const Index n = static_cast<Index>(p.rows.size());
  const int nr = p.n_regions;
  const int n_threads = std::min(nr, omp_get_max_threads());
  // (solve() has reset the arrays of the previous solve)
  regions_.resize(nr + 1);
  const ContactRow* rows = p.rows.data();
  double* gap = p.gap.data();
  const double* g = gap;
  const double* im = p.inv_mass.data();
  const Index* off = p.body_offsets.data();
  const Index* adj = p.body_rows.data();
  const int* reg = p.region_of_row.data();
  Vec3* dx = dx_.data();
  char* queued = queued_.data();
  char* moved_flag = moved_flag_.data();
  auto group = [&](Index r) { return reg[r] < 0 ? nr : reg[r]; };
  for (RegionWork& w : regions_) {
    w.q.reset(n);
    w.moved.clear();
    w.touched.clear();
    w.seen.clear();
    w.pend.clear();
    w.pops = 0;
  }
  for (Index r = 0; r < n; ++r)
    if (g[r] < -p.limit) {
      queued[r] = 1;
      regions_[group(r)].q.push(r);
    }
  for (const RegionWork& w : regions_) res.n_seeds += static_cast<Index>(w.q.count);
  if (res.n_seeds == 0) return res;

  const double requeue_len = p.requeue * p.tol;
  const long budget = static_cast<long>(p.max_pops_per_contact * n);
  bool exhausted = false;
  // One pop of row r into work w; `region` >= 0: the parallel phase of that region (interface
  // neighbours go to w.pend), -1: the serial phase (neighbours into their own queues).
  auto pop = [&](Index r, RegionWork& w, int region) {
    queued[r] = 0;
    ++w.pops;
    const ContactRow& c = rows[r];
    const double lam = lambda_[r];
    const double lam1 = solved_lambda(p, c, g[r], lam, dx);
    const double dl = lam1 - lam;
    if (dl == 0.0) return;
    if (!row_seen_[r]) {
      row_seen_[r] = 1;
      w.seen.push_back(r);
    }
    lambda_[r] = lam1;
    auto move = [&](Index i, const Vec3& d) {
      dx[i] += d;
      if (!(moved_flag[i] & 1)) w.moved.push_back(i);
      if (!(moved_flag[i] & 2)) w.touched.push_back(i);
      moved_flag[i] |= 3;
    };
    move(c.a, (im[c.a] * dl) * c.n);
    if (c.b >= 0) move(c.b, (-im[c.b] * dl) * c.n);
    if (std::abs(dl) / c.inv_w_nn <= requeue_len) return;
    for (Index body : {c.a, c.b}) {
      if (body < 0) continue;
      for (Index k = off[body]; k < off[body + 1]; ++k) {
        const Index s = adj[k];
        if (s == r || queued[s]) continue;
        if (region >= 0 && reg[s] < 0) {
          w.pend.push_back(s);  // an interface row: queued by the serial phase
          continue;
        }
        queued[s] = 1;
        regions_[group(s)].q.push(s);
      }
    }
  };
  // The check of the rows of the bodies in w.touched: violators into their queues (region
  // phase: interface rows into w.pend).
  auto check = [&](RegionWork& w, int region) {
    for (Index i : w.touched) {
      moved_flag[i] &= ~2;
      for (Index k = off[i]; k < off[i + 1]; ++k) {
        const Index s = adj[k];
        if (queued[s] || g[s] >= kInactive || !violates(p, rows[s], g[s], lambda_[s], dx))
          continue;
        if (region >= 0 && reg[s] < 0) {
          w.pend.push_back(s);
          continue;
        }
        queued[s] = 1;
        regions_[group(s)].q.push(s);
      }
    }
    w.touched.clear();
  };
  auto merge_pending = [&] {
    RegionWork& iface = regions_[nr];
    for (int k = 0; k < nr; ++k) {
      for (Index s : regions_[k].pend)
        if (!queued[s]) {
          queued[s] = 1;
          iface.q.push(s);
        }
      regions_[k].pend.clear();
    }
  };
  auto all_empty = [&] {
    for (const RegionWork& w : regions_)
      if (!w.q.empty()) return false;
    return true;
  };
  // (A region's rows move only its own grains, so the parallel phases write dx, the flags and
  // lambda of disjoint bodies and rows; each thread's lists are its RegionWork.)
  for (;;) {
    while (!exhausted && !all_empty()) {
#pragma omp parallel for schedule(static, 1) num_threads(n_threads)
      for (int k = 0; k < nr; ++k) {
        RegionWork& w = regions_[k];
        while (!w.q.empty() && w.pops < budget) pop(w.q.pop(), w, k);
      }
      for (int k = 0; k < nr; ++k)
        if (!regions_[k].q.empty()) exhausted = true;
      merge_pending();
      RegionWork& iface = regions_[nr];
      while (!exhausted && !iface.q.empty()) {
        if (iface.pops >= budget) {
          exhausted = true;
          break;
        }
        pop(iface.q.pop(), iface, -1);
      }
    }
    if (exhausted) break;
    // check pass: the regions' touched bodies in parallel, then the serial phases'
#pragma omp parallel for schedule(static, 1) num_threads(n_threads)
    for (int k = 0; k < nr; ++k) check(regions_[k], k);
    check(regions_[nr], -1);
    merge_pending();
    if (all_empty()) break;
  }
  for (const RegionWork& w : regions_) res.pops += w.pops;
  if (exhausted) res.status = SolveStatus::budget_exhausted;
  // end-of-sub-step gaps of the rows of the moved bodies; forget lambda and the flags
  for (RegionWork& w : regions_) {
    for (Index r : w.seen) {
      lambda_[r] = 0.0;
      row_seen_[r] = 0;
    }
    w.seen.clear();
    moved_.insert(moved_.end(), w.moved.begin(), w.moved.end());
    w.moved.clear();
    for (Index i : w.touched) moved_flag[i] &= ~2;
    w.touched.clear();
    w.pend.clear();
  }
  update_gaps(p);
  // leave the queue flags clear (a budget stop leaves rows queued)
  for (RegionWork& w : regions_)
    while (!w.q.empty()) queued[w.q.pop()] = 0;
  return res;
}

}  // namespace sortflow::nscd
