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
  /// if set, the effective viscosity μ + ρν_T(x) replaces μ (an eddy viscosity)
  std::function<double(const sortflow::Vec3&)> mu_eff;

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
      return Eigen::Matrix3d((mu_eff ? mu_eff(y) : mu) * phi(y) * (G + G.transpose()));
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

/// Axisymmetric (swirl-free) manufactured solution: x the axis, y = r. u = (u_x, u_r), φ ≡ 1;
/// the momentum source of the cylindrical operators
///   s_x = ρ[∂_x(u_x u_x) + (1/r)∂_r(r u_r u_x)] − [∂_x T_xx + (1/r)∂_r(r T_rx)] + ∂_x p
///   s_r = ρ[∂_x(u_x u_r) + (1/r)∂_r(r u_r u_r)] − [∂_x T_xr + (1/r)∂_r(r T_rr) − T_θθ/r] + ∂_r p
/// with T = μ(∇u + ∇uᵀ) in-plane and T_θθ = 2μ u_r/r, and the mass source
/// s_m = ∂_x u_x + (1/r)∂_r(r u_r); central differences, step 1e-4 (valid for r > 2e-4).
struct AxisymmetricManufactured {
  std::function<sortflow::Vec3(const sortflow::Vec3&)> u;
  std::function<double(const sortflow::Vec3&)> p;
  double rho = 1.0, mu = 0.05;
  /// if set, the effective viscosity μ + ρν_T(x) replaces μ (an eddy viscosity)
  std::function<double(const sortflow::Vec3&)> mu_eff;

  sortflow::Vec3 source(const sortflow::Vec3& x) const {
    using sortflow::Vec3;
    const double h = 1e-4;
    const Vec3 ex(h, 0, 0), er(0, h, 0);
    auto T = [&](const Vec3& y) {  // in-plane 2μD(u)
      Eigen::Matrix2d G;
      G.col(0) = ((u(y + ex) - u(y - ex)) / (2 * h)).head<2>();
      G.col(1) = ((u(y + er) - u(y - er)) / (2 * h)).head<2>();
      return Eigen::Matrix2d((mu_eff ? mu_eff(y) : mu) * (G + G.transpose()));
    };
    const double r = x[1];
    const Vec3 ua = u(x);
    Vec3 s = Vec3::Zero();
    for (int i = 0; i < 2; ++i) {
      // convection: ∂_x(u_x u_i) + (1/r)∂_r(r u_r u_i)
      const Vec3 uxp = u(x + ex), uxm = u(x - ex), urp = u(x + er), urm = u(x - er);
      s[i] += rho * ((uxp[0] * uxp[i] - uxm[0] * uxm[i]) / (2 * h) +
                     ((r + h) * urp[1] * urp[i] - (r - h) * urm[1] * urm[i]) / (2 * h * r));
      // viscous: ∂_x T_xi + (1/r)∂_r(r T_ri)
      s[i] -= (T(x + ex)(0, i) - T(x - ex)(0, i)) / (2 * h) +
              ((r + h) * T(x + er)(1, i) - (r - h) * T(x - er)(1, i)) / (2 * h * r);
    }
    s[1] += 2.0 * (mu_eff ? mu_eff(x) : mu) * ua[1] / (r * r);  // − (−T_θθ/r)
    s[0] += (p(x + ex) - p(x - ex)) / (2 * h);
    s[1] += (p(x + er) - p(x - er)) / (2 * h);
    return s;
  }
  double mass_source(const sortflow::Vec3& x) const {
    const double h = 1e-4, r = x[1];
    const sortflow::Vec3 ex(h, 0, 0), er(0, h, 0);
    return (u(x + ex)[0] - u(x - ex)[0]) / (2 * h) +
           ((r + h) * u(x + er)[1] - (r - h) * u(x - er)[1]) / (2 * h * r);
  }
};

}  // namespace fluid_test
