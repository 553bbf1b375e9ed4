// FluidSolver: the stabilised P1–P1 VANS solver of docs/MODEL.md §1 on a triangle or tetrahedron
// mesh (see vans_kernels.h for the weak form), with Newton's method on the exact Jacobian,
// backward Euler or BDF2 in time, weak boundary conditions by physical-group name, and
// PETSc (prefix `fluid_`) for the linear systems.
//
// Use (the coupling module and the fluid-only runner do exactly this):
//
//   FluidSolver fluid(mesh, problem);            // MPI_COMM_WORLD by default
//   fluid.set_coupling(fields);                  // φⁿ⁺¹, φⁿ, f, γ (nodal), optional
//   fluid.set_eddy_viscosity(nu_t);              // RANS: nodal ν_T (m²/s), optional
//   StepReport r = fluid.step(dt);               // advances time by dt
//   fluid.velocity(i), fluid.pressure(i);        // nodal u = φ u_f and p
//   fluid.sample(cell, bary);                    // u, p, ∇p, φ at a point
//
// Time stepping. Each step solves R(uⁿ⁺¹, pⁿ⁺¹) = 0 by Newton (full convergence, or one
// iteration per step with NewtonOptions::one_step). BDF2 is used when the previous step had
// the same Δt (else backward Euler). ∂φ/∂t = (φⁿ⁺¹ − φⁿ)/Δt in both schemes. If Newton or the
// linear solver fails, the step is redone as two half steps (backward Euler, φ interpolated
// linearly), recursively up to NewtonOptions::max_step_reductions; then it throws RunError.
//
// Closed domains (no `pressure` group): the pressure is pinned at node 0 during the solve,
// which replaces one redundant continuity equation, then shifted to zero mean.
//
// Axisymmetric geometry (FluidProblem::geometry, fluid_problem.h): x the axis, y = r ≥ 0; the
// u_r dofs of the axis nodes (|y| ≤ 1e-12 × the mesh size) are pinned to 0 like the closed
// domain's pressure dof, and set_state zeroes them.
//
// Parallel: the mesh is replicated on every rank, cells are assembled by the rank owning
// their lowest node (PetscSystem), and the solution is gathered on every rank after each
// linear solve, so all accessors are valid on every rank.
#pragma once

#include <mpi.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/checkpoint.h"
#include "core/mesh.h"
#include "fluid_fem/fluid_problem.h"

namespace sortflow::fluid {

class PetscSystem;

/// One entry of the Newton history.
struct NewtonRecord {
  long step = 0;
  int iteration = 0;
  double residual = 0.0;
  int ksp_iterations = 0;
  double line_search = 1.0;
};

class FluidSolver {
 public:
  /// Throws InputError if a mesh boundary group has no condition or a condition names a
  /// group the mesh does not have. PETSc must be initialised.
  FluidSolver(const Mesh& mesh, FluidProblem problem, MPI_Comm comm = MPI_COMM_WORLD);
  ~FluidSolver();
  FluidSolver(const FluidSolver&) = delete;
  FluidSolver& operator=(const FluidSolver&) = delete;

  // ---- inputs from the caller ----
  /// Set φ, φ_old, f, γ for the coming step (empty vectors: defaults).
  void set_coupling(const CouplingFields& fields);
  void set_porosity(const std::vector<double>& phi, const std::vector<double>& phi_old);
  void set_volume_force(const std::vector<Vec3>& f);
  void set_drag_coefficient(const std::vector<double>& gamma);
  /// Initial condition (superficial velocity and pressure per node).
  void set_state(const std::vector<Vec3>& u, const std::vector<double>& p);
  /// The eddy viscosity ν_T (m²/s, ≥ 0) per node for the coming steps (docs/MODEL.md §1.3):
  /// μ_eff = μ + ρ ν_T per cell (the cell mean of ν_T's P1 interpolant) in the viscous, Nitsche
  /// and traction terms and in τ; frozen during a step. Empty: laminar (the default; the
  /// laminar assembly is then exactly that of a solver without turbulence). The k–ε module
  /// calls it between steps; with FluidProblem::turbulence = uniform the solver sets it itself
  /// from FluidProblem::eddy_viscosity at the nodes (at construction, and at the new time level
  /// of every step if the expression is not a constant). Throws std::invalid_argument on a
  /// wrong size or a negative or non-finite value.
  void set_eddy_viscosity(std::vector<double> nu_t);
  const std::vector<double>& eddy_viscosity() const { return nu_t_; }
  bool axisymmetric() const { return axisymmetric_; }
  void set_time(double t) { time_ = t; }

  // ---- solving ----
  /// Advance by dt (> 0).
  StepReport step(double dt);
  /// Solve the steady problem (no time derivative) by Newton from the current state.
  StepReport solve_steady();

  // ---- outputs ----
  int dim() const { return dim_; }
  double time() const { return time_; }
  long n_steps() const { return n_steps_; }
  const Mesh& mesh() const { return mesh_; }
  const FluidProblem& problem() const { return problem_; }
  Vec3 velocity(Index node) const;
  double pressure(Index node) const;
  std::vector<Vec3> velocities() const;
  std::vector<double> pressures() const;
  const std::vector<double>& porosity() const { return phi_; }
  /// Fields at a point of cell `cell` with barycentric coordinates λ_0..λ_d.
  PointSample sample(Index cell, const std::array<double, 4>& bary) const;
  /// Flux and force per boundary group (all ranks, reduced).
  std::vector<BoundaryFlux> boundary_fluxes() const;
  /// ∫ ∂φ/∂t dΩ + Σ_groups ∫ u_n dΓ: zero to solver tolerance (continuity tested with q = 1).
  double mass_balance() const;
  /// ‖∇·u + ∂φ/∂t‖ in L2(Ω) (the pointwise divergence error of the discrete field).
  double divergence_l2() const;
  const std::vector<NewtonRecord>& newton_history() const { return history_; }
  /// Total number of unknowns and the linear solver in use.
  long n_dofs() const;
  std::string solver_description() const;
  double assembly_seconds() const { return assembly_seconds_; }
  long n_assemblies() const { return n_assemblies_; }

  // ---- for verification (Taylor test, MPI test) ----
  /// The steady/time-step residual at the current state with time-level data of `dt`
  /// (dt = 0: steady), gathered on every rank; also assembles the Jacobian.
  std::vector<double> residual(double dt);
  /// J v with the Jacobian assembled by the last residual() call.
  std::vector<double> jacobian_times(const std::vector<double>& v);
  /// The raw state vector [u_0, (v_0), (w_0), p_0, u_1, ...] (n_nodes·(d+1)).
  const std::vector<double>& state() const { return x_; }
  /// Checkpoints (core/checkpoint.h, fluid_fem/fluid_checkpoint.cpp): the solution and its
  /// history levels (BDF2), φ and the coupling fields, ν_T, time, step and the Newton record;
  /// a solver built again from the same case and restored steps bit for bit as the saved one.
  /// The PETSc objects are not saved: saving marks the kept preconditioner stale, so that the
  /// next solve builds it anew in the saved run as in the restarted one.
  void save_state(CheckpointWriter& ck, const std::string& prefix);
  void restore_state(const CheckpointReader& ck, const std::string& prefix);
  void set_raw_state(const std::vector<double>& x) { x_ = x; }

 private:
  struct Geometry;
  struct TimeLevel {
    double alpha = 0.0, inv_dt = 0.0;
  };
  void build_geometry();
  void prepare_time_level(double dt, bool bdf2);
  /// Assembles R (and J) at the current state; returns ‖R‖₂. One Assembly<D> a call.
  double assemble(bool jacobian);
  template <int D>
  class Assembly;
  bool newton(StepReport& report);
  bool advance(double dt, int depth, StepReport& report);
  void shift_mean_pressure();
  template <int D>
  void fluxes_impl(std::vector<BoundaryFlux>& out) const;
  /// μ_eff of cell c: μ, or μ + ρ × the mean of ν_T at its nodes.
  double cell_viscosity(Index c) const;
  void check_axisymmetric();
  /// turbulence = uniform: ν_T := FluidProblem::eddy_viscosity at the nodes at time t
  /// (InputError naming fluid.eddy_viscosity on a negative or non-finite value).
  void set_uniform_eddy_viscosity(double t);

  const Mesh& mesh_;
  FluidProblem problem_;
  MPI_Comm comm_;
  int dim_, bs_;
  std::unique_ptr<Geometry> geo_;
  std::unique_ptr<PetscSystem> sys_;
  std::vector<char> row_zeroed_;              ///< assembly scratch: matrix block rows zeroed yet
  std::vector<double> x_, x_n_, x_nm1_;       ///< state, previous, the one before
  std::vector<double> phi_, phi_n_, phidot_;  ///< φⁿ⁺¹, φⁿ, ∂φ/∂t of the current step
  std::vector<double> hist_;                  ///< BDF history b (n_nodes·d)
  std::vector<Vec3> force_;
  std::vector<double> gamma_;
  std::vector<double> nu_t_;  ///< nodal ν_T, empty: laminar
  bool axisymmetric_ = false;
  std::vector<Index> axis_nodes_;  ///< axisymmetric: nodes on r = 0 (u_r pinned)
  TimeLevel level_;
  double time_ = 0.0, dt_prev_ = 0.0;
  long n_steps_ = 0;
  bool closed_ = false;
  std::vector<long> pinned_;
  std::vector<NewtonRecord> history_;
  double assembly_seconds_ = 0.0;
  long n_assemblies_ = 0;
};

}  // namespace sortflow::fluid
