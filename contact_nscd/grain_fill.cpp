#include "contact_nscd/grain_fill.h"

#include <cmath>
#include <random>
#include <stdexcept>
#include <unordered_map>

namespace sortflow::nscd {

FilledGrains lattice_fill(const FillSpec& s) {
  if (s.spacing - 2 * s.jitter < 2 * s.r_max * (1 - 1e-12))
    throw std::invalid_argument("lattice spacing - 2 jitter must be >= the largest diameter");
  FilledGrains out;
  std::mt19937_64 rng(s.seed);
  std::uniform_real_distribution<double> jit(-s.jitter, s.jitter), rad(s.r_min, s.r_max);
  const int d = s.dim;
  long n[3] = {1, 1, 1};
  for (int k = 0; k < d; ++k) {
    double len = s.hi[k] - s.lo[k] - 2 * (s.r_max + s.jitter);
    n[k] = len < 0 ? 0 : static_cast<long>(std::floor(len / s.spacing)) + 1;
  }
  // axes: the two horizontal ones fastest, `up` slowest
  int ax[3] = {0, 1, 2};
  int m = 0;
  for (int k = 0; k < d; ++k)
    if (k != s.up) ax[m++] = k;
  ax[d - 1] = s.up;
  long total = n[0] * n[1] * (d == 3 ? n[2] : 1);
  for (long c = 0; c < total; ++c) {
    if (s.n_max > 0 && static_cast<long>(out.x.size()) >= s.n_max) break;
    long idx[3] = {0, 0, 0};
    long rest = c;
    for (int k = 0; k < d; ++k) {
      idx[ax[k]] = rest % n[ax[k]];
      rest /= n[ax[k]];
    }
    Vec3 x = Vec3::Zero();
    for (int k = 0; k < d; ++k) x[k] = s.lo[k] + s.r_max + s.jitter + idx[k] * s.spacing + jit(rng);
    out.x.push_back(x);
    out.radius.push_back(rad(rng));
  }
  return out;
}

FilledGrains random_fill(const FillSpec& s) {
  FilledGrains out;
  std::mt19937_64 rng(s.seed);
  std::uniform_real_distribution<double> rad(s.r_min, s.r_max);
  const int d = s.dim;
  const double cell = 2 * s.r_max;
  auto key = [&](const Vec3& x) {
    std::int64_t k = 0;
    for (int a = 0; a < 3; ++a)
      k = k * 2000003 + static_cast<std::int64_t>(std::floor((x[a] - s.lo[a]) / cell));
    return k;
  };
  std::unordered_multimap<std::int64_t, Index> grid;
  long fails = 0;
  while (fails < s.attempts && (s.n_max <= 0 || static_cast<long>(out.x.size()) < s.n_max)) {
    double r = rad(rng);
    Vec3 x = Vec3::Zero();
    for (int k = 0; k < d; ++k) {
      std::uniform_real_distribution<double> u(s.lo[k] + r, s.hi[k] - r);
      x[k] = u(rng);
    }
    bool ok = true;
    for (int dx = -1; dx <= 1 && ok; ++dx)
      for (int dy = -1; dy <= 1 && ok; ++dy)
        for (int dz = (d == 3 ? -1 : 0); dz <= (d == 3 ? 1 : 0) && ok; ++dz) {
          Vec3 y = x + cell * Vec3(dx, dy, dz);
          auto range = grid.equal_range(key(y));
          for (auto it = range.first; it != range.second && ok; ++it) {
            Index j = it->second;
            if ((out.x[j] - x).norm() < out.radius[j] + r) ok = false;
          }
        }
    if (!ok) {
      ++fails;
      continue;
    }
    fails = 0;
    grid.emplace(key(x), static_cast<Index>(out.x.size()));
    out.x.push_back(x);
    out.radius.push_back(r);
  }
  return out;
}

}  // namespace sortflow::nscd
