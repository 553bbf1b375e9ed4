// Shared helpers of the fluid_fem tests: PETSc start-up (a Catch2 listener), boundary
// conditions in one line, and error norms against an exact solution.
//
// Include this in exactly one .cpp per test executable (it registers the listener).
#pragma once

#define CATCH_CONFIG_EXTERNAL_INTERFACES
#include <petscsys.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "fluid_fem/fluid_solver.h"
#include "fluid_fem/quadrature.h"

namespace fluid_test {

struct PetscListener : Catch::TestEventListenerBase {
  using TestEventListenerBase::TestEventListenerBase;
  void testRunStarting(Catch::TestRunInfo const&) override { PetscInitializeNoArguments(); }
  void testRunEnded(Catch::TestRunStats const&) override { PetscFinalize(); }
};

inline int rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

using sortflow::Expression;
using sortflow::Vec3;
using namespace sortflow::fluid;

inline Expression expr(const std::string& text) {
  return Expression(text, "test", sortflow::SourcePos{"test", 0});
}

inline BoundaryCondition wall(const std::string& g, double C, VectorExpression v = {}) {
  BoundaryCondition b;
  b.group = g;
  b.kind = BoundaryKind::wall;
  b.penalty = C;
  b.wall_velocity = std::move(v);
  return b;
}
inline BoundaryCondition slip(const std::string& g, double C = 100.0) {
  BoundaryCondition b;
  b.group = g;
  b.kind = BoundaryKind::slip;
  b.penalty = C;
  return b;
}
inline BoundaryCondition pressure(const std::string& g, const std::string& p) {
  BoundaryCondition b;
  b.group = g;
  b.kind = BoundaryKind::pressure;
  b.pressure = expr(p);
  return b;
}
inline BoundaryCondition inflow(const std::string& g, const std::string& un, double C = 100.0) {
  BoundaryCondition b;
  b.group = g;
  b.kind = BoundaryKind::inflow;
  b.penalty = C;
  b.normal_velocity = expr(un);
  return b;
}
inline BoundaryCondition inflow_fn(const std::string& g, std::function<Vec3(const Vec3&, double)> f,
                                   double C = 100.0) {
  BoundaryCondition b;
  b.group = g;
  b.kind = BoundaryKind::inflow;
  b.penalty = C;
  b.velocity_function = std::move(f);
  return b;
}

inline std::vector<std::string> box_groups(int dim) {
  if (dim == 2) return {"left", "right", "bottom", "top"};
  return {"left", "right", "bottom", "top", "front", "back"};
}

/// Errors of the discrete solution against exact fields.
struct Errors {
  double u_l2 = 0, u_h1 = 0, p_l2 = 0;
};

using VecFn = std::function<Vec3(const Vec3&)>;
using ScalarFn = std::function<double(const Vec3&)>;

/// ‖u − u_h‖, |u − u_h|_H1 (∇u by central differences), ‖p − p_h‖ with both pressures
/// shifted to zero mean. Degree-4 (2D) / degree-3 (3D) quadrature. `weight`: an optional
/// weight of the norms (the radius r for the axisymmetric geometry).
inline Errors errors(const FluidSolver& s, const VecFn& u, const ScalarFn& p,
                     const ScalarFn& weight = nullptr) {
  const auto& m = s.mesh();
  const int d = m.dim(), nb = d + 1;
  const auto rule = simplex_rule(d, 4);
  Errors e;
  double pm_ex = 0, pm_h = 0, vol = 0;
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t c = 0; c < m.n_cells(); ++c) {
      const auto* cn = m.cell(static_cast<sortflow::Index>(c));
      const double V = m.cell_volume(static_cast<sortflow::Index>(c));
      // gradient of the discrete velocity (constant)
      Eigen::Matrix3d Gh = Eigen::Matrix3d::Zero();
      {
        Eigen::Matrix3d J = Eigen::Matrix3d::Identity();
        for (int a = 1; a < nb; ++a) J.col(a - 1).head(d) = (m.node(cn[a]) - m.node(cn[0])).head(d);
        Eigen::MatrixXd Ji = J.topLeftCorner(d, d).inverse();  // rows: ∇λ_1..∇λ_d
        for (int a = 0; a < nb; ++a) {
          Eigen::Vector3d ga = Eigen::Vector3d::Zero();
          for (int k = 0; k < d; ++k) ga[k] = a == 0 ? -Ji.col(k).sum() : Ji(a - 1, k);
          Gh += s.velocity(cn[a]) * ga.transpose();
        }
      }
      for (const auto& q : rule) {
        Vec3 x = Vec3::Zero();
        for (int a = 0; a < nb; ++a) x += q.bary[a] * m.node(cn[a]);
        const auto smp = s.sample(static_cast<sortflow::Index>(c), q.bary);
        const double w = q.weight * V * (weight ? weight(x) : 1.0);
        if (pass == 0) {
          pm_ex += w * p(x);
          pm_h += w * smp.p;
          vol += w;
          continue;
        }
        e.u_l2 += w * (u(x) - smp.u).squaredNorm();
        const double pe = (p(x) - pm_ex) - (smp.p - pm_h);
        e.p_l2 += w * pe * pe;
        const double hfd = 1e-5;
        for (int k = 0; k < d; ++k) {
          Vec3 dx = Vec3::Zero();
          dx[k] = hfd;
          const Vec3 gu = (u(x + dx) - u(x - dx)) / (2 * hfd);
          e.u_h1 += w * (gu - Gh.col(k)).squaredNorm();
        }
      }
      if (pass == 0 && c + 1 == m.n_cells()) {
        pm_ex /= vol;
        pm_h /= vol;
      }
    }
  e.u_l2 = std::sqrt(e.u_l2);
  e.u_h1 = std::sqrt(e.u_h1);
  e.p_l2 = std::sqrt(e.p_l2);
  return e;
}

/// Observed rate between two successive meshes (h halves).
inline double rate(double e_coarse, double e_fine) {
  return std::log2(e_coarse / e_fine);
}

}  // namespace fluid_test

using FluidPetscListener = fluid_test::PetscListener;
CATCH_REGISTER_LISTENER(FluidPetscListener)
