// Loops that go parallel only above a size (OpenMP, static schedule).
//
// `#pragma omp parallel for if (n > limit)` still enters libgomp when the condition is false: it
// starts a team of one thread, about 1500 instructions and an aligned allocation per loop. A
// small system's sub-step runs eight such loops (about a tenth of its cost for the belt
// sorter's 45 grains); these run the plain loop in the calling thread instead. Same iterations,
// same arithmetic: the answers do not change.
#pragma once

#include <algorithm>

#include "core/types.h"

namespace sortflow::nscd {

/// fn(i) for i in [0, n): an OpenMP parallel loop when n > limit, else a plain loop.
template <class Fn>
void parallel_for(Index n, Index limit, Fn&& fn) {
  if (n > limit) {
#pragma omp parallel for schedule(static)
    for (Index i = 0; i < n; ++i) fn(i);
  } else {
    for (Index i = 0; i < n; ++i) fn(i);
  }
}

/// The largest of f(i) over [0, n) and `init` (max is exact: any order gives the same value).
template <class Fn>
double parallel_max(Index n, Index limit, double init, Fn&& f) {
  double m = init;
  if (n > limit) {
#pragma omp parallel for reduction(max : m) schedule(static)
    for (Index i = 0; i < n; ++i) m = std::max(m, f(i));
  } else {
    for (Index i = 0; i < n; ++i) m = std::max(m, f(i));
  }
  return m;
}

}  // namespace sortflow::nscd
