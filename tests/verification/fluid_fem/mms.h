// Manufactured solutions for the fluid_fem convergence tests: the momentum source
// s_u = ρ∇·(u⊗u/φ) − ∇·(2μφD(u/φ)) + φ∇p of given smooth (u, p, φ), steady, computed by
// central differences (step 1e-4: error ~1e-8, far below the discretisation errors).
#pragma once

#include <functional>

#include "core/types.h"

namespace fluid_test {

struct Manufactured {
  std::function<sortflow::Vec3(const sortflow::Vec3&)> u;  ///< superficial velocity
  std::function<double(const sortflow::Vec3&)> p, phi;
  double rho = 1.0, mu = 0.05;
  int dim = 2;

  sortflow::Vec3 source(const sortflow::Vec3& x) const {
    using sortflow::Vec3;
    const double h = 1e-4;
    auto vel = [&](const Vec3& y) -> Vec3 { return u(y) / phi(y); };
    // T_ij = 2μφ D_ij(u/φ) at y
    auto T = [&](const Vec3& y) {
      Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
      for (int j = 0; j < dim; ++j) {
        Vec3 e = Vec3::Zero();
        e[j] = h;
        G.col(j) = (vel(y + e) - vel(y - e)) / (2 * h);
      }
      return Eigen::Matrix3d(mu * phi(y) * (G + G.transpose()));
    };
    Vec3 s = Vec3::Zero();
    for (int j = 0; j < dim; ++j) {
      Vec3 e = Vec3::Zero();
      e[j] = h;
      const Vec3 up = u(x + e), um = u(x - e);
      // ∂_j (ρ u_i u_j / φ)
      s += rho * (up * up[j] / phi(x + e) - um * um[j] / phi(x - e)) / (2 * h);
      // −∂_j T_ij
      s -= (T(x + e).col(j) - T(x - e).col(j)) / (2 * h);
      // φ ∂_j p
      s[j] += phi(x) * (p(x + e) - p(x - e)) / (2 * h);
    }
    if (dim == 2) s[2] = 0.0;
    return s;
  }
};

}  // namespace fluid_test
