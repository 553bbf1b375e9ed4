// Initial grain configurations (seeded, deterministic: the same seed gives the same grains).
//
// lattice_fill: grain centres on a cubic (square) lattice of spacing s inside [lo, hi]
//   (a centre at least r_max from every face), layer by layer from the bottom along `up`
//   (axis index), each centre moved by a uniform random jitter in [-j, j]^d, radii uniform in
//   [r_min, r_max]; at most n_max grains (0: fill the box). Non-overlap needs
//   s - 2 j >= 2 r_max (checked: throws std::invalid_argument).
// random_fill: random sequential addition of non-overlapping grains (radii uniform in
//   [r_min, r_max]) in [lo, hi], up to n_max grains or `attempts` consecutive failures.
#pragma once

#include <cstdint>
#include <vector>

#include "core/types.h"

namespace sortflow::nscd {

struct FillSpec {
  int dim = 3;
  Vec3 lo = Vec3::Zero(), hi = Vec3::Ones();
  double r_min = 0.005, r_max = 0.005;  ///< m, 0 < r_min <= r_max
  double spacing = 0.0105;              ///< lattice spacing (m)
  double jitter = 0.0;                  ///< m, >= 0
  long n_max = 0;                       ///< 0: as many as fit
  int up = 1;                           ///< vertical axis (filled bottom-up)
  std::uint64_t seed = 1;
  long attempts = 10000;  ///< random_fill: consecutive failures before stopping
};

struct FilledGrains {
  std::vector<Vec3> x;
  std::vector<double> radius;
};

FilledGrains lattice_fill(const FillSpec& spec);
FilledGrains random_fill(const FillSpec& spec);

}  // namespace sortflow::nscd
