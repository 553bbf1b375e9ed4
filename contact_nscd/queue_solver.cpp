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

SolveResult QueueSolver::solve(const ContactProblem& p) {
  SolveResult res;
  const Index n = static_cast<Index>(p.rows.size());
  if (p.warm_start) apply_warm_start(p);
  if (n == 0) return res;
  Vec3* v = p.v.data();
  Vec3* w = p.w.data();
  const double* im = p.inv_mass.data();
  const double* ii = p.inv_inertia.data();
  ContactRow* rows = p.rows.data();
  const Index* off = p.body_offsets.data();
  const Index* adj = p.body_rows.data();
  queue_.resize(n);
  queued_.assign(n, 1);
  for (Index r = 0; r < n; ++r) queue_[r] = r;
  std::size_t head = 0, count = n;
  const long budget = static_cast<long>(p.max_pops_per_contact * n);
  const double du_tol = p.tol / p.h;
  const double du_tol2 = du_tol * du_tol;
  for (;;) {
    if (count == 0) {
      // Empty queue: check that no contact's end-of-step overlap exceeds tol (small changes of
      // several neighbours may add up); requeue the violators.
      for (Index r = 0; r < n; ++r)
        if (normal_violation(rows[r], v, w) > du_tol) {
          queued_[r] = 1;
          queue_[(head + count) % n] = r;
          ++count;
        }
      if (count == 0) break;
    }
    if (res.pops >= budget) {
      res.status = SolveStatus::budget_exhausted;
      break;
    }
    Index r = queue_[head];
    head = head + 1 == static_cast<std::size_t>(n) ? 0 : head + 1;
    --count;
    queued_[r] = 0;
    ++res.pops;
    ContactRow& c = rows[r];
    const double du2 = solve_contact(c, v, w, im, ii);
    if (du2 <= du_tol2) continue;
    for (Index body : {c.a, c.b}) {
      if (body < 0) continue;
      for (Index k = off[body]; k < off[body + 1]; ++k) {
        Index s = adj[k];
        if (s == r || queued_[s]) continue;
        queued_[s] = 1;
        std::size_t tail = head + count;
        if (tail >= static_cast<std::size_t>(n)) tail -= n;
        queue_[tail] = s;
        ++count;
      }
    }
  }
  return res;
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
  queued_.assign(n, 1);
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
        if (queued_[s]) continue;
        queued_[s] = 1;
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
        queued_[r] = 0;
        ++pops[k];
        ContactRow& c = rows[r];
        if (solve_contact(c, v, w, im, ii) > du_tol2) push_neighbours(r, c, f, k, &pending[k]);
      }
    }
    for (int k = 0; k < n_regions; ++k) {
      if (!q[k].empty()) exhausted = true;
      for (Index s : pending[k])
        if (!queued_[s]) {
          queued_[s] = 1;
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
      queued_[r] = 0;
      ++pops[n_regions];
      ContactRow& c = rows[r];
      if (solve_contact(c, v, w, im, ii) > du_tol2) push_neighbours(r, c, f, -1, nullptr);
    }
    bool any = false;
    for (int k = 0; k <= n_regions; ++k) any = any || !q[k].empty();
    if (!any) {
      for (Index r = 0; r < n; ++r)
        if (normal_violation(rows[r], v, w) > du_tol) {
          queued_[r] = 1;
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
