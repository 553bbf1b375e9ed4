// KEpsilon: the standard k–ε model (Launder & Spalding 1974) as its own transport module,
// independent of the momentum kernels: P1 SUPG-stabilised transport of k and ε on the fluid's
// mesh, for a frozen (given) nodal velocity, solved after the momentum step (segregated,
// Picard), returning the nodal eddy viscosity ν_T = C_μ k²/ε for the next momentum solve.
//
// Equations (φ = 1, air; u the superficial = mean velocity; ν = μ/ρ):
//
//   ∂k/∂t + u·∇k = ∇·((ν + ν_T/σ_k) ∇k) + P_k − ε + ε_a
//   ∂ε/∂t + u·∇ε = ∇·((ν + ν_T/σ_ε) ∇ε) + C₁ (ε/k) P_k − C₂ ε²/k + C₂ ε_a²/k_a
//                  [+ C₃ χ ε²/k]                                  (Pope's correction, option)
//
//   P_k = ν_T 2 D:D,   D = (∇u + ∇uᵀ)/2 (axisymmetric: D_θθ = u_r/r included),
//   χ  = ω_ij ω_jk s_ki with ω = (k/ε)(∇u − ∇uᵀ)/2, s = (k/ε) D (Pope 1978), i.e.
//        χ = (k/ε)³ tr(Ω Ω D), Ω = (∇u − ∇uᵀ)/2; in an axisymmetric jet without swirl
//        χ = ¼ (k/ε)³ (∂u_x/∂r − ∂u_r/∂x)² u_r/r; in a planar 2D flow χ = 0 identically.
//        Bounded, |χ| ≤ χ_max (option pope_chi_max, 1): a stated limiter for the jet's edge.
//   Constants: C_μ = 0.09, C₁ = 1.44, C₂ = 1.92, σ_k = 1.0, σ_ε = 1.3, C₃ = 0.79.
//
// ε_a, k_a: ambient values (m³/s³, m²/s²). The terms +ε_a and +C₂ε_a²/k_a are the ambient
// "sustaining" terms of Spalart & Rumsey (AIAA J. 45, 2007): still air at (k_a, ε_a) is an
// exact equilibrium instead of decaying to zero. They are the model's stated floor (the
// free-stream turbulence of the room), not a clipping; they also make the steady problem
// strictly positive. Set sustain_ambient = false to drop them (then dt must be finite).
//
// Axisymmetric (options.axisymmetric): the 2D mesh lies in the (x, r) half-plane, x the axis,
// y = r ≥ 0, u = (u_x, u_r); every integral is weighted by r; the axis needs no condition
// (the r weight makes its flux vanish).
//
// Time discretisation: backward Euler, linearised (Picard): coefficients ν_T, ε/k and the
// sources from the lagged state (kᵐ, εᵐ) (m = the previous iterate, = time level n for one
// iteration per step), sinks implicit — −(εᵐ/kᵐ) kⁿ⁺¹ and −C₂ (εᵐ/kᵐ) εⁿ⁺¹ — and sources
// explicit and ≥ 0. A source of either sign (Pope's term, a manufactured source) is split:
// its positive part explicit, its negative part s⁻ as the implicit sink −(s⁻/φᵐ) φⁿ⁺¹. A
// steady problem is pseudo-time stepping (solve_steady), or dt = ∞ (a Picard iteration).
//
// Space: P1 on triangles / tetrahedra, degree-2 quadrature. Two discretisations per scalar φ
// ∈ {k, ε} and step, built in one pass over the cells:
//   H (high order): Galerkin (consistent mass and reaction) + SUPG on the full strong residual
//     r = (φ − φⁿ)/Δt + u·∇φ − ∇Γ·∇φ [− (Γ/r) ∂_r φ axisym] + γ φ − s  (Γ Δφ = 0 for P1),
//     τ = [(2/Δt)² + (2|u|/h)² + (4Γ/h²)² + γ²]^(-1/2), h = (4|K|/π)^½ or (6|K|/π)^⅓;
//   L (low order, monotone): lumped mass and reaction, Galerkin convection–diffusion with
//     element-wise discrete upwinding (Kuzmin 2001): d_ij = max(0, a_ij, a_ji) added to the
//     off-diagonals and subtracted from the diagonal, so that A_L is a Z-matrix with zero
//     row sums plus a positive diagonal (m_i/Δt + ∫γN_i): a non-singular M-matrix.
// Positivity (proof sketch): the right-hand side of L is b_i = m_i φⁿ_i/Δt + ∫ s⁺ N_i (+ the
// backflow and Dirichlet data) > 0, and A_L⁻¹ ≥ 0 with no zero row, so φ_L > 0 at every node.
// The Krylov solution is finished by one Jacobi sweep from its positive part, which gives
// φ_L,i ≥ b_i / a_ii > 0 at every node exactly, whatever the solver tolerance. The new value
// is φ_i = max(φ_H,i, θ φ_L,i), θ = bound_fraction (½): the second-order SUPG value wherever
// it is not below θ times the monotone value (everywhere on a resolved smooth field — the
// manufactured-solution tests count the bounded nodes: none), the bound elsewhere (a steep
// front's undershoot, typically the ambient side of a jet's edge, where the SUPG wiggles of a
// large jump exceed the tiny ambient value). So k, ε > 0 at every node after every step, and
// ν_T is finite. The bound is continuous in φ_H, so a pseudo-time iteration can converge with
// bounded nodes (tested to 1e-10); switching such nodes to φ_L instead made a limit cycle.
//
// Boundaries, by physical group (every group of the mesh needs one):
//   inflow   Dirichlet k = 1.5 (I U)², ε = C_μ^¾ k^{3/2} / ℓ (I intensity, ℓ length scale,
//            U the reference velocity or, if not given, the group's bulk normal speed
//            |∫u·n|/|Γ| of the current velocity), k at least k_a; or given k, ε values.
//            A node the group shares with a wall group (a nozzle's lip) is not an inflow node:
//            there u = 0, and the exit's k, ε imposed at the corner where the entrained air
//            turns into the jet kept the steady nozzle-jet loop cycling (docs/MODEL.md §1.3);
//   wall     zero flux for k and ε (∂_n k = ∂_n ε = 0). Stated treatment for a free jet
//            issuing from a plate: the plate sees only the slow entrainment flow, whose
//            boundary layer neither feeds nor limits the jet; no wall functions (a
//            wall-bounded flow would need them: not modelled);
//   symmetry zero flux (slip planes, the axis of an axisymmetric mesh);
//   open     zero diffusive flux; where u·n < 0 (backflow) the inflowing k, ε are the ambient
//            values: + ∫ (u·n)⁻ (φ − φ_a) w (lumped).
//
// Parallel: the mesh and all nodal fields are replicated on every rank; rank r owns the node
// range of PetscSystem's layout and assembles the cells whose lowest node it owns; k, ε, ν_T
// are gathered on every rank after each solve (ScalarSystem, options prefix `turbulence_`).
//
// Units: k m²/s², ε m²/s³, ν_T m²/s, Δt s. References: B.E. Launder & D.B. Spalding,
// CMAME 3 (1974); S.B. Pope, AIAA J. 16 (1978); P.R. Spalart & C.L. Rumsey, AIAA J. 45
// (2007); D. Kuzmin, J. Comput. Phys. 171 (2001); A.N. Brooks & T.J.R. Hughes, CMAME 32 (1982).
#pragma once

#include <mpi.h>

#include <array>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/checkpoint.h"
#include "core/mesh.h"
#include "core/types.h"

namespace sortflow::fluid {

class ScalarSystem;

/// Model constants (Launder & Spalding 1974; C₃ from Pope 1978).
struct KEpsilonConstants {
  double c_mu = 0.09, c1 = 1.44, c2 = 1.92, sigma_k = 1.0, sigma_epsilon = 1.3;
  double c3 = 0.79;  ///< Pope's round-jet correction
};

enum class KEpsilonBoundaryKind { inflow, wall, symmetry, open };
const char* to_string(KEpsilonBoundaryKind kind);

/// The k–ε condition on one physical group.
struct KEpsilonBoundary {
  std::string group;
  KEpsilonBoundaryKind kind = KEpsilonBoundaryKind::wall;
  /// inflow: turbulence intensity I = u'/U, in (0, 1]; default 5 %.
  double intensity = 0.05;
  /// inflow: length scale ℓ (m), > 0 (e.g. 0.07 × the exit diameter).
  double length_scale = 0.0;
  /// inflow: U (m/s) for k = 1.5 (I U)²; ≤ 0: the group's bulk normal speed from u.
  double reference_velocity = 0.0;
  /// inflow: given k (m²/s²) and ε (m²/s³), used instead of I, ℓ when both are > 0.
  double k = 0.0, epsilon = 0.0;
  /// inflow (tests): k, ε at a point, overriding everything above.
  std::function<std::array<double, 2>(const Vec3&)> values;
};

/// Everything a KEpsilon needs besides the mesh.
struct KEpsilonOptions {
  double density = 1.2;       ///< ρ, kg/m³ (> 0)
  double viscosity = 1.8e-5;  ///< μ, Pa s (> 0)
  bool axisymmetric = false;  ///< 2D mesh in the (x, r) half-plane, y = r ≥ 0
  bool pope_correction = false;
  /// |χ| ≤ pope_chi_max (> 0) in Pope's term. In the jet |χ| is O(0.1) (¼ (S k/ε)² (k/ε) u_r/r
  /// with S k/ε ≈ 4, u_r/r ≈ 0.03 S); at the jet's edge, where k/ε is the ambient time scale
  /// (1 s by default, 10⁴ times the jet's), χ would reach 10¹² and swamp the ε equation.
  double pope_chi_max = 1.0;
  KEpsilonConstants constants;
  /// Ambient k_a (m²/s²) and ε_a (m²/s³), > 0: backflow values at open boundaries, initial
  /// state, inflow floor and the sustaining terms. Defaults: ν_T,a = C_μ k_a²/ε_a = 9e-8 m²/s
  /// (0.6 % of air's ν), time scale k_a/ε_a = 1 s.
  double ambient_k = 1e-6, ambient_epsilon = 1e-6;
  bool sustain_ambient = true;
  /// θ in φ = max(φ_H, θ φ_L), in (0, 1).
  double bound_fraction = 0.5;
  /// Local pseudo-time step (steady runs; 0: off, the global Δt everywhere): the mass terms use
  /// 1/Δt_loc = max(1/Δt, ε/(c k)) at each quadrature point (lagged k, ε), c = this value > 0,
  /// so that no node takes a pseudo-step longer than c turbulence time scales k/ε. τ keeps the
  /// global Δt, so the steady SUPG equations are the same; at a bounded node the accepted θφ_L
  /// is not L's own fixed point, so there the steady field depends slightly on c and Δt
  /// (measured on the nozzle jet: 0.1–0.4 % on the axis between c = 1 and 2, docs/MODEL.md §1.3).
  double local_time_scale = 0.0;
  std::vector<KEpsilonBoundary> boundaries;  ///< one per physical group of the mesh
  /// PETSc options for the scalar solves (prefix turbulence_ added).
  std::string petsc_options;
  /// Optional analytic sources s(x) added to the k and ε equations (verification).
  std::function<double(const Vec3&)> k_source, epsilon_source;
};

/// What one step did.
struct KEpsilonReport {
  bool converged = true;   ///< every linear solve converged
  int ksp_iterations = 0;  ///< summed over the four solves
  double change_k = 0.0;   ///< ‖kⁿ⁺¹ − kⁿ‖₂ / ‖kⁿ⁺¹‖₂ (nodal)
  double change_epsilon = 0.0;
  long n_bounded_k = 0;  ///< nodes that took θ φ_L instead of φ_H
  long n_bounded_epsilon = 0;
  double min_k = 0.0, min_epsilon = 0.0;
  double max_nu_t = 0.0;
  int n_steps = 0;  ///< solve_steady: pseudo-time steps taken
  double seconds = 0.0;
};

/// Velocity-gradient invariants at a point: strain_squared = 2 D:D (P_k = ν_T · it) and
/// pope = tr(Ω Ω D) (Pope's χ = (k/ε)³ · it). G_ij = ∂u_i/∂x_j, its top-left d×d block used;
/// 2D axisymmetric: hoop = u_r/r, the D_θθ component (0 otherwise).
struct VelocityInvariants {
  double strain_squared = 0.0, pope = 0.0;
};
VelocityInvariants velocity_invariants(const Mat3& G, int dim, double hoop = 0.0);

class KEpsilon {
 public:
  /// Throws InputError if a mesh group has no condition, a condition names no mesh group, or
  /// a value is out of range. Initial state: k_a, ε_a everywhere. PETSc is started if needed.
  KEpsilon(const Mesh& mesh, KEpsilonOptions options, MPI_Comm comm = MPI_COMM_WORLD);
  ~KEpsilon();
  KEpsilon(const KEpsilon&) = delete;
  KEpsilon& operator=(const KEpsilon&) = delete;

  /// Nodal k, ε (> 0 everywhere, else std::invalid_argument).
  void set_state(const std::vector<double>& k, const std::vector<double>& epsilon);

  /// Advance k, ε by dt (> 0; ∞: one steady Picard iteration) with the nodal velocity u
  /// (m/s, n_nodes entries, the same on every rank). `picard` ≥ 1 re-linearisations per step
  /// (1: linearised implicit Euler).
  KEpsilonReport step(const std::vector<Vec3>& u, double dt, int picard = 1);
  /// Checkpoints (core/checkpoint.h): what the next step() reads besides its arguments, k, ε
  /// (time level n; the lagged and old levels, the inflow values and the scratch solutions are
  /// set anew from them and u at the start of every step), ν_T, time and step count. A model
  /// built again from the same mesh and options and restored steps bit for bit as the saved
  /// one (the PETSc solvers keep nothing between steps: each solve sets its operator and
  /// builds its preconditioner). restore_state: InputError naming the checkpoint if its node
  /// count differs.
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

  /// Pseudo-time steps of dt with a frozen u until max(change_k, change_epsilon) ≤ tolerance
  /// (the stated steady residual: the relative nodal change per pseudo-step), at most
  /// max_steps; the report's `converged` says whether the tolerance was met.
  KEpsilonReport solve_steady(const std::vector<Vec3>& u, double dt, double tolerance,
                              int max_steps);

  const std::vector<double>& k() const { return k_; }
  const std::vector<double>& epsilon() const { return eps_; }
  /// Nodal ν_T = C_μ k²/ε (m²/s), for FluidSolver::set_eddy_viscosity.
  const std::vector<double>& nu_t() const { return nu_t_; }
  const KEpsilonOptions& options() const { return opt_; }
  const Mesh& mesh() const { return mesh_; }
  double time() const { return time_; }
  long n_steps() const { return n_steps_; }
  /// Inflow k, ε of I, U, ℓ: k = 1.5 (I U)², ε = C_μ^¾ k^{3/2} / ℓ.
  static std::array<double, 2> inflow_values(double intensity, double velocity, double length_scale,
                                             double c_mu = 0.09);
  std::string solver_description() const;

 private:
  struct Geometry;
  struct Equation;
  void solve_equation(const Equation& eq, const std::vector<Vec3>& u, double inv_dt,
                      std::vector<double>& phi, KEpsilonReport& report, long& n_bounded);
  void update_dirichlet(const std::vector<Vec3>& u);
  void update_nu_t();

  const Mesh& mesh_;
  KEpsilonOptions opt_;
  MPI_Comm comm_;
  std::unique_ptr<Geometry> geo_;
  std::unique_ptr<ScalarSystem> high_, low_;
  std::vector<double> k_, eps_, nu_t_;
  std::vector<double> k_lag_, eps_lag_, k_old_, eps_old_;  ///< coefficients, time level n
  std::vector<double> phi_h_, phi_l_;                      ///< scratch solutions
  double time_ = 0.0;
  long n_steps_ = 0;
};

}  // namespace sortflow::fluid
