// Element and boundary-facet kernels of the stabilised P1–P1 VANS discretisation
// (docs/MODEL.md §1), residual and exact Jacobian, for triangles (D = 2) and tetrahedra (D = 3).
//
// Element unknowns: u_{a,i} (node a, component i) and p_a; globally they are interlaced per
// node, [u_0..u_{D-1}, p] (block size D+1). Test functions (w, q) = (N_a e_i, N_a).
// With P1, every Galerkin term reduces to a few quadrature sums per cell (∫N_aN_b(ρα + γ/φ),
// ∫N_b/φ, ∫N_b u/φ, ∫φN_a), then to outer products with the constant gradients; the
// stabilisation Jacobian is a sum of rank-one updates. Cells with uniform φ, no drag and no
// analytic sources (the water above and beside a grain bed, every cell of a fluid-only case)
// take cell_kernel_uniform: closed-form integrals, output in the interlaced global order;
// their boundary facets take facet_kernel_uniform, likewise.
//
// Cell terms (degree-2 quadrature unless stated):
//   momentum  ∫ ρ ū_t·w − ∫ ρ (u⊗u/φ):∇w + ∫ 2μφ D(u/φ):∇w + ∫ φ ∇p·w + ∫ γ u/φ·w
//             − ∫ (φ ρ g + f + s_u)·w
//   continuity ∫ q ∂φ/∂t − ∫ ∇q·u − ∫ q s_m
//   SUPG       Σ_K |K| τ (u_f·∇w)·r            (at the centroid)
//   PSPG       Σ_K |K| (τ/ρ) ∇q·r              (at the centroid)
//   LSIC       Σ_K |K| ρ τ_c (∇·w)(∇·u + ∂φ/∂t − s_m)
// with ū_t = α u − b the BDF time derivative (α = 1/Δt, b = uⁿ/Δt for backward Euler),
// u_f = u/φ, the strong residual (viscous part dropped for P1)
//   r = ρ ū_t + ρ[(∇u) u_f + u_f ∇·u − u_f (u_f·∇φ)] + φ∇p − φρg − f + γ u_f − s_u,
//   τ = [(2/Δt)² + (2|u_f|/h)² + (4ν/h²)² + (γ/(ρφ))²]^(-1/2)  (drag term optional),
//   τ_c = (h|u_f|/2) min(1, Re_h/3),  Re_h = |u_f| h / (2ν),
// where h is the element length of Stabilisation::element_size (default: the diameter of the
// ball of the cell's volume, (6|K|/π)^⅓ in 3D, (4|K|/π)^½ in 2D). τ and τ_c are
// differentiated too: the Jacobian is exact (tests/verification/fluid_fem Taylor test).
//
// Facet terms (n outward, h_n = D |K| / |F| the cell height over the facet, Π the penalty
// μ/h_n [C_t (I − n⊗n) + C_n n⊗n], u_Γ the imposed superficial velocity):
//   wall/inflow  −∫ w·(2μφD(u/φ)n) + ∫ Π(u − u_Γ)·w [− ∫ (u − u_Γ)·2μD(w)n] (symmetric option)
//                 + ∫ q u_Γ·n (inflow; 0 on walls) + ∫ ρ[(u_Γ·n)⁺ u + (u_Γ·n)⁻ u_Γ]/φ·w
//   slip          −∫ (w·n)(n·2μφD(u/φ)n) + ∫ μ C_n/h_n (u·n)(w·n)
//   pressure      ∫ φ (p_ref − p) w·n + ∫ q u·n + ∫ ρ (u·n)⁺ u/φ·w  (zero backflow momentum)
//
// Axisymmetric geometry (2D mesh, x the axis, y = r; fluid_problem.h), φ ≡ 1, γ = 0:
// cell_kernel_axisymmetric, every integral weighted by r (degree-4 rule, 6 points: the
// integrands are of degree 3 with the weight, the hoop term is rational):
//   momentum  ∫ [ρ ū_t·w − ρ (u⊗u):∇w + 2μ D(u):∇w + 2μ u_r w_r / r² + ∇p·w − (ρg + f + s_u)·w] r
//   continuity ∫ [q ∂φ/∂t − ∇q·u − q s_m] r   (= ∫ q [∂_x u_x + (1/r)∂_r(r u_r)] r − ∫_Γ q u·n r)
//   SUPG, PSPG, LSIC as above with the one-point weight |K| r_c at the centroid, the strong
//   residual with the axisymmetric operators that are non-zero for P1 u:
//     r = ρ ū_t + ρ[(∇u) u + u ∇·u] + ∇p − ρg − f − s_u − [2μ D(u) e_r / r − 2μ u_r/r² e_r]
//   (∇·u = ∂_x u_x + ∂_r u_r + u_r/r; the kept viscous terms are σ_ir/r − δ_ir σ_θθ/r of the
//   cylindrical ∇·σ, the second derivatives vanish for P1), and LSIC's ∇·w = ∂_x w_x + ∂_r w_r
//   + w_r/r. The Jacobian is exact, by forward-mode automatic differentiation of the same code
//   (Eigen's AutoDiffScalar, 9 directions: the cell's dofs). The facet terms are facet_kernel's
//   with the weight r at the facet quadrature points (FacetData::axisymmetric): no hoop term
//   enters a boundary integral (σ n has no θ component for n in the meridian plane).
// References: Tezduyar (1992), Brooks & Hughes (1982); Nitsche (1971); Constant et al. (2018).
#pragma once

#include <Eigen/Core>
#include <array>
#include <functional>

#include "core/types.h"
#include "fluid_fem/fluid_problem.h"

namespace sortflow::fluid {

/// Parameters shared by all elements of one assembly.
struct KernelParams {
  double rho = 1.0, mu = 1.0;
  Vec3 gravity = Vec3::Zero();
  double alpha = 0.0;   ///< coefficient of u in ū_t (0: steady)
  double inv_dt = 0.0;  ///< 1/Δt for τ and ∂φ/∂t (0: steady)
  double time = 0.0;    ///< t of the new level (sources, boundary data)
  Stabilisation stab;
  const std::function<Vec3(const Vec3&, double)>* momentum_source = nullptr;
  const std::function<double(const Vec3&, double)>* mass_source = nullptr;
};

/// The gathered data of one cell.
template <int D>
struct CellData {
  static constexpr int NB = D + 1;
  Eigen::Matrix<double, D, NB> grad;  ///< ∇N_a (constant on the cell), column a
  double volume = 0.0, h = 0.0;
  Eigen::Matrix<double, D, NB> u, hist, f;  ///< nodal u, BDF history b, volume force f
  Eigen::Matrix<double, NB, 1> p, phi, phidot, gamma;
  std::array<Vec3, NB> x;  ///< node coordinates (sources, diagnostics)
};

/// Element residual and Jacobian, split into velocity (a·D + i) and pressure (a) blocks so
/// that the kernels can use outer products on the velocity block.
template <int D>
struct ElemSystem {
  static constexpr int NB = D + 1, NU = D * (D + 1);
  Eigen::Matrix<double, NU, 1> ru;
  Eigen::Matrix<double, NB, 1> rp;
  Eigen::Matrix<double, NU, NU, Eigen::RowMajor> uu;
  Eigen::Matrix<double, NU, NB, Eigen::RowMajor> up;
  Eigen::Matrix<double, NB, NU, Eigen::RowMajor> pu;
  Eigen::Matrix<double, NB, NB, Eigen::RowMajor> pp;
  void zero(bool jacobian) {
    ru.setZero();
    rp.setZero();
    if (!jacobian) return;
    uu.setZero();
    up.setZero();
    pu.setZero();
    pp.setZero();
  }
  /// Residual of node a, component c (c = D: continuity).
  double& R(int a, int c) { return c < D ? ru[a * D + c] : rp[a]; }
  /// ∂R(a, c)/∂x(b, k), components c, k = D meaning p.
  double& K(int a, int c, int b, int k) {
    if (c < D) return k < D ? uu(a * D + c, b * D + k) : up(a * D + c, b);
    return k < D ? pu(a, b * D + k) : pp(a, b);
  }
};

/// Residual (and Jacobian if `jacobian`) of the cell terms; `out` is overwritten.
template <int D>
void cell_kernel(const CellData<D>& c, const KernelParams& k, ElemSystem<D>& out, bool jacobian);

/// Per-cell geometry, computed once per mesh: ∇N_a (constant on the cell) at grad[a·D + i],
/// then |K| (m³, m² in 2D) and h (m, Stabilisation::element_size).
template <int D>
struct CellGeometry {
  static constexpr int NB = D + 1;
  double grad[D * NB];
  double volume, h;
};

/// Nodal data of one cell for the uniform-porosity kernel (φ the same at every node of the
/// cell, no drag γ, no analytic sources). u, hist (BDF history b), f: [a][i].
template <int D>
struct UniformCellState {
  static constexpr int NB = D + 1;
  double u[NB][D], hist[NB][D], f[NB][D];
  double p[NB], phidot[NB];
  double phi;
};

/// An element residual and Jacobian in the interlaced (block) order of the global system:
/// local dof a·(D+1) + c, c = D the pressure. K is stored block by block, node block (a, b)
/// at block(a, b) = K + (a·(D+1) + b)·BS², each BS×BS block column-major (entry (c, k) at
/// k·BS + c), the layout of a PETSc BAIJ block, so that the scatter adds it contiguously.
template <int D>
struct alignas(64) ElemBlock {
  static constexpr int NB = D + 1, BS = D + 1, N = (D + 1) * (D + 1);
  double r[N];
  double K[N * N];
  double* block(int a, int b) { return K + (a * NB + b) * BS * BS; }
  const double* block(int a, int b) const { return K + (a * NB + b) * BS * BS; }
  /// ∂r(a, c)/∂x(b, k)
  double& at(int a, int c, int b, int k) { return block(a, b)[k * BS + c]; }
};

/// Cell terms for a cell with uniform φ, no γ and no analytic sources: the same residual and
/// exact Jacobian as cell_kernel (the Galerkin integrands are then polynomials of degree ≤ 2,
/// integrated in closed form, ∫N_aN_b = |K|(1 + δ_ab)/((D+1)(D+2)), which is what the
/// degree-2 rule gives up to round-off), written directly in the interlaced order.
template <int D>
void cell_kernel_uniform(const CellGeometry<D>& g, const UniformCellState<D>& c,
                         const KernelParams& k, ElemBlock<D>& out, bool jacobian);

/// Copy an ElemSystem into the interlaced order (the general path and the facets).
template <int D>
void interlace(const ElemSystem<D>& in, ElemBlock<D>& out, bool jacobian);

/// What a boundary facet imposes, resolved to numbers by the caller.
struct FacetCondition {
  BoundaryKind kind = BoundaryKind::wall;
  double c_t = 0.0, c_n = 0.0;  ///< tangential / normal Nitsche coefficients
  bool symmetric = false;
  Vec3 normal = Vec3::Zero();
  double h_n = 1.0;
  /// Imposed values at the facet quadrature points: wall: v_w, inflow: u_Γ, pressure: p_ref.
  std::array<Vec3, 3> value{};
  std::array<double, 3> p_ref{};
};

/// Facet geometry: which local nodes of the cell lie on the facet (D of them).
template <int D>
struct FacetData {
  std::array<int, D> local{};  ///< local node indices in the cell
  double measure = 0.0;
  /// axisymmetric: the facet quadrature weights carry the radius r of their point
  bool axisymmetric = false;
  std::array<double, 3> radius{};
};

/// Facet quadrature points in facet barycentrics (D of them); shared by caller and kernel.
const std::vector<std::array<double, 3>>& facet_points(int D);
const std::vector<double>& facet_weights(int D);

/// Adds the facet terms to `out` (Jacobian too if `jacobian`).
template <int D>
void facet_kernel(const CellData<D>& c, const FacetData<D>& f, const FacetCondition& bc,
                  const KernelParams& k, ElemSystem<D>& out, bool jacobian);

/// Adds the facet terms of facet_kernel to `out` (in the interlaced order) for a cell with
/// uniform φ (∇φ = 0; γ plays no part on facets): the same residual and Jacobian up to
/// round-off. The terms that are polynomial on the facet are integrated in closed form,
/// ∫_F N_a = |F|/D, ∫_F N_aN_b = |F|(1 + δ_ab)/(D(D+1)) (what the degree-2 facet rule gives),
/// the others at the facet quadrature points as in facet_kernel: the imposed u_Γ, p_ref
/// (given there) and the upwinded (u·n)⁺, (u_Γ·n)± terms. Only the facet's rows are touched,
/// except the symmetric Nitsche term, which tests every node.
template <int D>
void facet_kernel_uniform(const CellGeometry<D>& g, const UniformCellState<D>& c,
                          const FacetData<D>& f, const FacetCondition& bc, const KernelParams& k,
                          ElemBlock<D>& out, bool jacobian);

/// Axisymmetric cell terms (see the file comment), φ ≡ 1 and γ = 0 on the cell (c.phi, c.gamma
/// are not read); `out` is overwritten, in the interlaced order. c.x holds (x, r, 0) per node.
void cell_kernel_axisymmetric(const CellData<2>& c, const KernelParams& k, ElemBlock<2>& out,
                              bool jacobian);

/// Traction (2μφD(u/φ) − φp) n at the facet quadrature points and their weights·|F|, for
/// the boundary-force diagnostic; also u·n.
template <int D>
void facet_traction(const CellData<D>& c, const FacetData<D>& f, const Vec3& n, double mu,
                    Vec3& force, double& velocity_flux);

}  // namespace sortflow::fluid
