#include "contact_nscd/queue_solver.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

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
  for (const ContactRow& c : p.rows)
    apply_impulse(c, c.P, c.M, v, w, p.inv_mass.data(), p.inv_inertia.data());
}

namespace {

/// A FIFO of row indices with capacity n (each row is in it at most once).
struct Fifo {
  std::vector<Index> buf;
  std::size_t head = 0, count = 0;
  void reset(std::size_t n) {
    buf.resize(std::max<std::size_t>(n, 1));
    head = count = 0;
  }
  void push(Index r) {
    buf[(head + count) % buf.size()] = r;
    ++count;
  }
  Index pop() {
    Index r = buf[head];
    head = (head + 1) % buf.size();
    --count;
    return r;
  }
  bool empty() const { return count == 0; }
};

}  // namespace

namespace {

/// The serial queue (see queue_solver.h); `Rolling` = false when no row has rolling resistance.
///
/// The check pass is incremental: a row is exact right after its local solve, and its normal
/// law can only become violated again through a later pop of a row sharing one of its bodies.
/// A pop that exceeds the tolerance requeues all those rows anyway; a pop below it marks its
/// bodies `touched`. So when the queue empties only the rows of touched bodies can violate
/// the normal law, and only they are checked (the same violators as a full pass, at the cost
/// of the rows near the moving part of the pile instead of all rows).
template <bool Rolling>
SolveResult drain_queue(const ContactProblem& p, QueueWork& work) {
  SolveResult res;
  const Index n = static_cast<Index>(p.rows.size());
  const Index n_bodies = static_cast<Index>(p.v.size());
  Vec3* v = p.v.data();
  Vec3* w = p.w.data();
  const double* im = p.inv_mass.data();
  const double* ii = p.inv_inertia.data();
  ContactRow* rows = p.rows.data();
  const Index* off = p.body_offsets.data();
  const Index* adj = p.body_rows.data();
  work.queue.resize(n);
  work.queued.assign(n, 1);
  work.touched.assign(n_bodies, 0);
  work.touched_list.clear();
  Index* q = work.queue.data();
  char* in_q = work.queued.data();
  char* touched = work.touched.data();
  std::vector<Index>& touched_list = work.touched_list;
  for (Index r = 0; r < n; ++r) q[r] = r;
  std::size_t head = 0, count = n;
  const std::size_t cap = static_cast<std::size_t>(n);
  const long budget = static_cast<long>(p.max_pops_per_contact * n);
  const double du_tol = p.tol / p.h;
  const double du_tol2 = du_tol * du_tol;
  auto push = [&](Index s) {
    in_q[s] = 1;
    std::size_t tail = head + count;
    if (tail >= cap) tail -= cap;
    q[tail] = s;
    ++count;
  };
  auto touch = [&](Index body) {
    if (!touched[body]) {
      touched[body] = 1;
      touched_list.push_back(body);
    }
  };
  for (;;) {
    if (count == 0) {
      // Empty queue: small changes of several neighbours may add up to an overlap beyond tol;
      // requeue the violators among the rows of the touched bodies.
      ++res.sweeps;
      for (Index body : touched_list) {
        touched[body] = 0;
        for (Index k = off[body], e = off[body + 1]; k < e; ++k) {
          const Index s = adj[k];
          if (!in_q[s] && normal_violation(rows[s], v, w) > du_tol) push(s);
        }
      }
      touched_list.clear();
      if (count == 0) break;
    }
    if (res.pops >= budget) {
      res.status = SolveStatus::budget_exhausted;
      break;
    }
    const Index r = q[head];
    head = head + 1 == cap ? 0 : head + 1;
    --count;
    if (count > 0) __builtin_prefetch(rows + q[head], 1);
    ++res.pops;
    ContactRow& c = rows[r];
    // r stays marked while its neighbours are pushed, so it is not pushed again itself
    if (solve_contact_exceeds<Rolling>(c, v, w, im, ii, du_tol2)) {
      for (Index k = off[c.a], e = off[c.a + 1]; k < e; ++k)
        if (!in_q[adj[k]]) push(adj[k]);
      if (c.b >= 0)
        for (Index k = off[c.b], e = off[c.b + 1]; k < e; ++k)
          if (!in_q[adj[k]]) push(adj[k]);
    } else {
      touch(c.a);
      if (c.b >= 0) touch(c.b);
    }
    in_q[r] = 0;
  }
  return res;
}

}  // namespace

SolveResult QueueSolver::solve(const ContactProblem& p) {
  if (p.warm_start) apply_warm_start(p);
  if (p.rows.empty()) return SolveResult{};
  return p.rolling ? drain_queue<true>(p, work_) : drain_queue<false>(p, work_);
}

SolveResult QueueSolver::solve_regions(const ContactProblem& p,
                                       const std::vector<int>& region_of_row, int n_regions) {
  const Index n = static_cast<Index>(p.rows.size());
  if (n_regions <= 1 || n == 0) return solve(p);
  SolveResult res;
  if (p.warm_start) apply_warm_start(p);
  Vec3* v = p.v.data();
  Vec3* w = p.w.data();
  const double* im = p.inv_mass.data();
  const double* ii = p.inv_inertia.data();
  ContactRow* rows = p.rows.data();
  const Index* off = p.body_offsets.data();
  const Index* adj = p.body_rows.data();
  const double du_tol = p.tol / p.h;
  const double du_tol2 = du_tol * du_tol;
  const int* reg = region_of_row.data();

  std::vector<Fifo> q(n_regions + 1);  // q[n_regions]: interface rows
  std::vector<Index> size_of(n_regions + 1, 0);
  for (Index r = 0; r < n; ++r) ++size_of[reg[r] < 0 ? n_regions : reg[r]];
  for (int k = 0; k <= n_regions; ++k) q[k].reset(size_of[k]);
  work_.queued.assign(n, 1);
  for (Index r = 0; r < n; ++r) q[reg[r] < 0 ? n_regions : reg[r]].push(r);
  std::vector<std::vector<Index>> pending(n_regions);  // interface rows touched by a region
  std::vector<long> pops(n_regions + 1, 0);
  std::vector<long> budget(n_regions + 1);
  for (int k = 0; k <= n_regions; ++k)
    budget[k] = static_cast<long>(p.max_pops_per_contact * std::max<Index>(size_of[k], 1));
  bool exhausted = false;
  auto push_neighbours = [&](Index r, const ContactRow& c, Fifo& own, int own_region,
                             std::vector<Index>* iface) {
    for (Index body : {c.a, c.b}) {
      if (body < 0) continue;
      for (Index k = off[body]; k < off[body + 1]; ++k) {
        Index s = adj[k];
        if (s == r) continue;
        int rs = reg[s];
        if (iface && rs < 0) {  // region phase: defer interface rows
          iface->push_back(s);
          continue;
        }
        if (work_.queued[s]) continue;
        work_.queued[s] = 1;
        if (rs == own_region)
          own.push(s);
        else
          q[rs < 0 ? n_regions : rs].push(s);
      }
    }
  };
  while (!exhausted) {
    // Parallel phase: each region drains its own queue.
#pragma omp parallel for schedule(static, 1) num_threads(std::min(n_regions, omp_get_max_threads()))
    for (int k = 0; k < n_regions; ++k) {
      Fifo& f = q[k];
      while (!f.empty() && pops[k] < budget[k]) {
        Index r = f.pop();
        work_.queued[r] = 0;
        ++pops[k];
        ContactRow& c = rows[r];
        if (p.rolling ? solve_contact_exceeds<true>(c, v, w, im, ii, du_tol2)
                      : solve_contact_exceeds<false>(c, v, w, im, ii, du_tol2))
          push_neighbours(r, c, f, k, &pending[k]);
      }
    }
    for (int k = 0; k < n_regions; ++k) {
      if (!q[k].empty()) exhausted = true;
      for (Index s : pending[k])
        if (!work_.queued[s]) {
          work_.queued[s] = 1;
          q[n_regions].push(s);
        }
      pending[k].clear();
    }
    // Serial phase: the interface rows.
    Fifo& f = q[n_regions];
    while (!f.empty() && !exhausted) {
      if (pops[n_regions] >= budget[n_regions]) {
        exhausted = true;
        break;
      }
      Index r = f.pop();
      work_.queued[r] = 0;
      ++pops[n_regions];
      ContactRow& c = rows[r];
      if (p.rolling ? solve_contact_exceeds<true>(c, v, w, im, ii, du_tol2)
                    : solve_contact_exceeds<false>(c, v, w, im, ii, du_tol2))
        push_neighbours(r, c, f, -1, nullptr);
    }
    bool any = false;
    for (int k = 0; k <= n_regions; ++k) any = any || !q[k].empty();
    if (!any) {
      for (Index r = 0; r < n; ++r)
        if (normal_violation(rows[r], v, w) > du_tol) {
          work_.queued[r] = 1;
          q[reg[r] < 0 ? n_regions : reg[r]].push(r);
          any = true;
        }
      if (!any) break;
    }
  }
  for (long x : pops) res.pops += x;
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
    for (ContactRow& c : p.rows) worst = std::max(worst, solve_contact(c, v, w, im, ii));
    worst = std::sqrt(worst);
    ++res.sweeps;
    res.pops += n;
    res.last_change = worst * p.h;
    if (worst * p.h <= p.tol) break;
  }
  return res;
}

}  // namespace sortflow::nscd
