// The data a FluidSolver is built from and the small structs it exchanges with its callers
// (the fluid-only runner, the coupling module, the tests).
//
// Equations (docs/MODEL.md §1), unknowns u = φ u_f (superficial velocity, m/s) and p (Pa):
//
//     ∂φ/∂t + ∇·u = s_m
//     ρ ∂u/∂t + ∇·(ρ u⊗u/φ) = ∇·(2 μ φ D(u/φ)) − φ ∇p + φ ρ g + f − γ u/φ + s_u
//
// f (N/m³) is the caller's nodal volume force, γ (kg m⁻³ s⁻¹) its nodal implicit drag
// coefficient: the drag a grain exerts, γ (v_p − u/φ), is passed as f = γ v_p and γ, so that
// the u-dependent part is implicit (docs/MODEL.md §3.3). s_m and s_u are optional analytic sources
// (manufactured-solution tests).
//
// Geometry (FluidProblem::geometry): `planar` (2D or 3D, the equations above) or `axisymmetric`
// (2D mesh only, swirl-free): the mesh lies in the meridian half-plane with x the symmetry
// AXIS and y = r >= 0 the RADIUS (a node at y < 0 is an input error), u = (u_x, u_r), and every
// volume and boundary integral carries the weight r (the residual is that of the full
// revolution divided by 2π); ∇·u = ∂u_x/∂x + (1/r)∂(r u_r)/∂r and the viscous term has the
// hoop part 2μ u_r/r² (2μ D:D(w) with D_θθ = u_r/r). Axis (r = 0): the r-weight makes every
// boundary term vanish there, so any kind may be given to the axis group (`slip` is the natural
// one); u_r = 0 is imposed strongly at the axis nodes (their r-momentum row becomes u_r = 0).
// Fluxes and forces (FluidSolver::boundary_fluxes) are those of the full revolution, 2π ∫ r dΓ;
// the net radial force is zero by symmetry. Axisymmetric runs have φ ≡ 1 and no drag (no grains)
// and gravity along the axis only. The turbulence helper (k–ε) uses the same convention.
//
// Eddy viscosity (docs/MODEL.md §1.3, RANS): with a nodal ν_T (FluidSolver::set_eddy_viscosity),
// μ is replaced by μ_eff = μ + ρ ν_T in the viscous term, the Nitsche terms (C μ_eff / h_n), the
// boundary traction and τ's viscous part (ν_eff = μ_eff/ρ); ν_T is frozen during a step (no
// Jacobian entry). μ_eff is constant per cell, the cell mean of the P1 interpolant of ν_T
// (which is what ∫_K μ_eff D(u):∇w gives exactly for P1 u and φ ≡ 1).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "core/expression.h"
#include "core/types.h"
#include "fluid_fem/time_table.h"

namespace sortflow::fluid {

/// Fluid properties. density ρ > 0 (kg/m³), viscosity μ > 0 (Pa s), gravity g (m/s², z = 0 in 2D).
struct FluidProperties {
  double density = 1000.0;
  double viscosity = 1e-3;
  Vec3 gravity = Vec3::Zero();
};

/// Boundary kinds of docs/MODEL.md §1.1, all imposed weakly.
enum class BoundaryKind {
  wall,      ///< u·n = 0 through the continuity flux, u = φ v_w by Nitsche (C μ / h_n)
  slip,      ///< u·n = 0 (continuity flux and a Nitsche normal penalty), no tangential stress
  inflow,    ///< normal flux imposed in continuity, full velocity weakly (Nitsche)
  pressure,  ///< (2μφD(u/φ) − φ p) n = −φ p_ref n (do-nothing), free in/outflow
};
const char* to_string(BoundaryKind kind);

/// A vector field given as three expressions of (x, y, z, t) (2D: the third is ignored).
using VectorExpression = std::vector<Expression>;

/// How a `wall` splits its Nitsche penalty between the normal and the tangential part
/// (docs/MODEL.md §1.1), both scaled by μ/h_n:
///   paper      the jig paper's form: C (u − u_Γ)·w + C ((u − u_Γ)·n)(w·n), i.e. the tangential
///              part held with C_t = C and the normal part with C_n = 2C (the default);
///   isotropic  C (u − u_Γ)·w alone: C_t = C_n = C (sortflow's form before issue 22).
enum class WallPenaltyForm { paper, isotropic };
const char* to_string(WallPenaltyForm form);

/// The coefficients (C_t, C_n) of the Nitsche penalty μ/h_n [C_t (I − n⊗n) + C_n n⊗n].
struct NitscheCoefficients {
  double tangential = 0.0, normal = 0.0;
};

/// The condition on one physical group. Units: velocities m/s, pressure Pa, C dimensionless.
struct BoundaryCondition {
  std::string group;  ///< gmsh physical-group name
  BoundaryKind kind = BoundaryKind::wall;
  /// wall, slip, inflow: Nitsche coefficient C in C μ / h_n (tangential part), > 0; default 100.
  double penalty = 100.0;
  /// Coefficient C_n for the normal part, > 0; < 0 (the default) means: wall, 2·penalty with
  /// the paper form, penalty with the isotropic form; slip and inflow, penalty.
  double normal_penalty = -1.0;
  /// wall: how the penalty is split when normal_penalty is not given; default paper (C_n = 2C).
  WallPenaltyForm penalty_form = WallPenaltyForm::paper;
  /// wall, inflow: add the symmetric (adjoint-consistent) Nitsche term −∫(u − u_Γ)·2μD(w)n.
  bool symmetric = false;
  /// wall: physical wall velocity v_w (tangential for a belt); imposed superficial u = φ v_w.
  VectorExpression wall_velocity;
  /// inflow: normal superficial velocity INTO the domain, u·n = −u_in (may change sign in time).
  Expression normal_velocity;
  /// inflow: if non-empty, u_in(t) from this table (spatially uniform), replacing normal_velocity.
  TimeTable normal_velocity_table;
  /// inflow: tangential superficial velocity (its normal part is removed); default 0.
  VectorExpression tangential_velocity;
  /// inflow: if set, the full superficial velocity vector u_Γ(x, t) (overrides the two above).
  std::function<Vec3(const Vec3&, double)> velocity_function;
  /// pressure: p_ref(x, y, z, t).
  Expression pressure;
};

/// (C_t, C_n) of a wall, slip or inflow condition: C_t = penalty; C_n = normal_penalty if it is
/// set (>= 0), else 2·penalty for a wall of the paper form, else penalty.
NitscheCoefficients nitsche_coefficients(const BoundaryCondition& bc);

enum class TimeScheme { backward_euler, bdf2 };

/// Planar (2D/3D) or axisymmetric (2D, x the axis, y = r >= 0; see the file comment).
enum class FlowGeometry { planar, axisymmetric };

/// The turbulence closure of docs/MODEL.md §1.3, chosen by name ([fluid] turbulence). The solver
/// itself only sees ν_T (set_eddy_viscosity); the runner fills it: `uniform` from the expression
/// FluidProblem::eddy_viscosity at the nodes, `k_epsilon` from the k–ε transport module.
enum class Turbulence { none, uniform, k_epsilon };
const char* to_string(Turbulence t);

/// The element length h in τ and τ_c.
enum class ElementSize {
  /// Diameter of the disk/ball of the cell's area/volume: (4|K|/π)^½, (6|K|/π)^⅓. Default:
  /// insensitive to the cell shape (the longest edge of a Kuhn tetrahedron is √3 times its
  /// grid spacing), and it keeps the O(τ μ Δu) inconsistency of P1 PSPG small.
  equivalent_diameter,
  longest_edge,  ///< Mesh::cell_diameter
};

/// Stabilisation switches (docs/MODEL.md §1: PSPG + SUPG + LSIC, τ with the drag term on request).
struct Stabilisation {
  bool pspg = true;
  bool supg = true;
  bool lsic = true;
  bool drag_in_tau = false;  ///< include (γ/(ρφ))² in τ
  ElementSize element_size = ElementSize::equivalent_diameter;
};

/// Newton options. Converged when ‖R‖₂ ≤ max(atol, rtol ‖R₀‖₂).
struct NewtonOptions {
  bool one_step =
      false;  ///< exactly one Newton iteration per time step (linearised implicit Euler)
  int max_iterations = 15;
  double rtol = 1e-8;
  double atol = 1e-10;
  bool line_search = true;      ///< backtracking (λ = 1, ½, ¼, ...) when ‖R‖ grows
  int max_step_reductions = 4;  ///< on failure the step is split in halves, at most this deep
};

/// Everything a FluidSolver needs besides the mesh.
struct FluidProblem {
  FluidProperties properties;
  std::vector<BoundaryCondition> boundaries;  ///< one per physical group of the mesh
  TimeScheme scheme = TimeScheme::backward_euler;
  FlowGeometry geometry = FlowGeometry::planar;
  Turbulence turbulence = Turbulence::none;
  /// `uniform`: ν_T(x, y, z, t) in m²/s (≥ 0), evaluated at the nodes.
  Expression eddy_viscosity;
  Stabilisation stabilisation;
  NewtonOptions newton;
  /// PETSc options (e.g. "-ksp_type gmres -pc_type asm"), inserted with prefix `fluid_` unless
  /// they already carry it; command-line options of the same name take precedence.
  std::string petsc_options;
  /// Closed domain (no pressure boundary): pin p at one node during the solve, then shift p
  /// to zero mean. Automatic by default.
  enum class MeanPressure { automatic, on, off } mean_pressure = MeanPressure::automatic;
  /// Optional analytic sources s_u(x, t) (N/m³) and s_m(x, t) (1/s), for verification.
  std::function<Vec3(const Vec3&, double)> momentum_source;
  std::function<double(const Vec3&, double)> mass_source;
};

/// The fields the coupling supplies, all nodal (size n_nodes). Empty vectors mean the
/// defaults: φ ≡ 1, φ_old = φ, f = 0, γ = 0.
struct CouplingFields {
  std::vector<double> porosity;          ///< φⁿ⁺¹ at the end of the coming step, in (0, 1]
  std::vector<double> porosity_old;      ///< φⁿ; ∂φ/∂t = (φⁿ⁺¹ − φⁿ)/Δt
  std::vector<Vec3> volume_force;        ///< f, N/m³
  std::vector<double> drag_coefficient;  ///< γ ≥ 0, kg m⁻³ s⁻¹
};

/// What one step did.
struct StepReport {
  bool converged = false;
  int newton_iterations = 0;
  int ksp_iterations = 0;
  int step_reductions = 0;  ///< depth of the step splitting that was needed (0: none)
  double residual0 = 0.0, residual = 0.0;
  double assembly_seconds = 0.0, solve_seconds = 0.0;
};

/// Fluid fields at a point (interpolated from the P1 nodal values).
struct PointSample {
  Vec3 u = Vec3::Zero();  ///< superficial velocity
  double p = 0.0;
  Vec3 grad_p = Vec3::Zero();  ///< constant per cell
  double phi = 1.0;
};

/// Per physical group: volume flux and fluid force on the boundary.
struct BoundaryFlux {
  std::string group;
  /// ∫ u_n dΓ (m³/s; m²/s in 2D planar; axisymmetric: 2π ∫ u_n r dΓ, m³/s): the flux the
  /// continuity equation uses
  double flux = 0.0;
  double velocity_flux = 0.0;  ///< ∫ u·n dΓ with the discrete u (differs on weak walls)
  /// force of the fluid on the boundary, ∫ −(2μ_eff φD(u/φ) − φ p) n dΓ (N; N/m in 2D planar;
  /// axisymmetric: the full revolution, (2π ∫ t_x r dΓ, 0, 0))
  Vec3 force = Vec3::Zero();
  double area = 0.0;  ///< |Γ| (axisymmetric: 2π ∫ r dΓ, m²)
};

}  // namespace sortflow::fluid
