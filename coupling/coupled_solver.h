// The coupled fluid–grain step of docs/MODEL.md §3.5 (unresolved, explicit staggering, implicit
// drag). The only place that knows both fluid_fem and contact_nscd.
//
// One step(Δt):
//   1. porosity     locate the grains, φⁿ⁺¹ from their volumes (PorosityProjection);
//   2. drag field   per grain p at xₚ with the fluid state uⁿ, pⁿ:
//                     F_press = −Vₚ ∇p,  ṽₚ = vₚ + Δt (g + F_press/mₚ)   (predicted, drag-free)
//                     w̃ₚ = u/φ|ₓₚ − ṽₚ,   γ̃ₚ = γₚ/(1 + γₚ Δt/mₚ),
//                     γₚ = C_d·law(|w̃ₚ|/(1 + γₚ Δt/mₚ), φₚ, dₚ)   (fixed point, 5 passes)
//                   (γ̃: the drag evaluated with the grain's end-of-step velocity,
//                   docs/MODEL.md §3.3; ImplicitDrag, implicit_drag.h, shared with the
//                   one-way coupling),
//                   nodal γ_i = Σₚ γ̃ₚ N_i(xₚ)/V_i and f_i = Σₚ γ̃ₚ ṽₚ N_i(xₚ)/V_i, so the
//                   fluid sees −γ (u/φ − ṽ) implicitly in u;
//   3. fluid solve  (u, p)ⁿ⁺¹ with φⁿ⁺¹, ∂φ/∂t = (φⁿ⁺¹ − φⁿ)/Δt, f and γ;
//   4. grain forces from (u, p)ⁿ⁺¹: F_press = −Vₚ ∇pⁿ⁺¹, ṽₚ = vₚ + Δt (g + F_press/mₚ)
//                   recomputed with it, F_drag = γ̃ₚ (u/φ|ₓₚ − ṽₚ) with γ̃ₚ of step 2,
//                   force = mₚ g + F_press + F_drag, held fixed over the grain sub-steps
//                   (the fluid saw ṽₚ of ∇pⁿ: the two drags differ by γ̃ₚ Δt Vₚ (∇pⁿ⁺¹ − ∇pⁿ)/mₚ,
//                   and reaction_density() is minus the grains' drag);
//   5. grain step   NSCD sub-steps (GrainSystem::step);
//   then checks: a NaN in the fluid or the grains, or a failed fluid step, is a RunError
//   naming the step, the time and the cause.
// In 2D the grains are disks of area π r² with mass per unit thickness; the drag law's
// sphere coefficient is scaled by (π r²)/(4/3 π r³) so a disk settles like the sphere
// (ImplicitDrag). The shapes (per material) reach the drag law through ImplicitDrag.
// With fixed_grains (a fixed packed bed) the grains feel the fluid but are not advanced:
// step 5 is skipped and the drag uses m → ∞ (γ̃ = γ, ṽ = v).
// The one-way mode (two_way = false) skips 1–3: the fluid is given (OneWayField or a fluid
// solved without grains) and the grains only feel it; OneWayCoupling (one_way_field.h) is
// the companion that drives grains in a loaded, replicated, scheduled OneWayField.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "contact_nscd/grain_system.h"
#include "core/point_locator.h"
#include "core/progress.h"
#include "coupling/drag_law.h"
#include "coupling/implicit_drag.h"
#include "coupling/porosity_projection.h"
#include "fluid_fem/fluid_solver.h"

namespace sortflow::coupling {

struct CouplingSettings {
  std::string drag_law = "dallavalle";
  DragParameters drag;             ///< C_d multiplier, β
  double porosity_floor = 0.3;     ///< lowest φ passed to the fluid, (0, 1)
  bool sphere_equivalent = false;  ///< 2D: convert the solid fraction of disks to spheres
  Vec3 gravity = Vec3(0, -9.81, 0);
  bool two_way = true;
  /// Grains held in place (a fixed packed bed): forces are computed as for m → ∞ (no
  /// implicit-drag reduction, predicted velocity = current velocity) and the grain step is
  /// skipped. Default false.
  bool fixed_grains = false;
};

struct CoupledReport {
  fluid::StepReport fluid;
  nscd::StepDiagnostics grains;
  Index n_clamped = 0;    ///< porosity nodes at the floor
  Index n_outside = 0;    ///< grains outside the fluid mesh
  double max_slip = 0.0;  ///< max |u/φ − v| over grains (m/s)
  double min_porosity = 1.0;
};

class CoupledSolver {
 public:
  CoupledSolver(const Mesh& mesh, fluid::FluidSolver& fluid, nscd::GrainSystem& grains,
                CouplingSettings settings, std::vector<GrainShape> shapes = {},
                PhaseTimers* timers = nullptr);

  /// φ⁰ from the initial grains (also sets the fluid's porosity). Call once before step().
  void initialize();
  /// One coupled step; throws RunError on divergence.
  CoupledReport step(double dt);

  double time() const { return time_; }
  long n_steps() const { return n_steps_; }
  const std::vector<double>& porosity() const { return phi_; }
  /// Fluid force on each grain in the last step (pressure + drag, without gravity), N,
  /// indexed like force_ids() (the grain order before the grain step reordered them).
  const std::vector<Vec3>& fluid_force() const { return fluid_force_; }
  const std::vector<Vec3>& drag_force() const { return drag_force_; }
  const std::vector<Index>& force_ids() const { return force_ids_; }
  /// The reaction on the fluid of the last step, nodal density −Σₚ F_drag,ₚ N_i/V_i (N/m³),
  /// spread with the same weights as the porosity (Σ_i V_i f_i = −Σₚ F_drag,ₚ).
  const std::vector<Vec3>& reaction_density() const { return reaction_; }
  /// Volume of grain i (3D sphere, 2D disk area).
  double grain_volume(Index i) const;  ///< a cluster: its shape's union volume
  /// The implicit drag (law, ρ, μ, dimension, porosity floor, shapes) of this coupling.
  const ImplicitDrag& drag() const { return drag_; }
  /// Checkpoints (core/checkpoint.h): φ of the last step (the next step's φⁿ), the drag and
  /// force fields, the porosity projections' located cells, time and step count. The fluid
  /// and the grains save their own state (FluidSolver / GrainSystem::save_state).
  void save_state(CheckpointWriter& ck, const std::string& prefix) const;
  void restore_state(const CheckpointReader& ck, const std::string& prefix);

 private:
  void compute_porosity();
  /// φ from the clusters' member spheres (each with its share of the body's volume).
  void compute_cluster_porosity();
  void compute_drag_field(double dt);
  void solve_fluid(double dt, CoupledReport& report);
  void compute_grain_forces(double dt, CoupledReport& report);
  void advance_grains(double dt, CoupledReport& report);
  void check_finite(const char* where) const;
  /// Grain p as the drag sees it; a cluster's crosswise sphericity along the slip `slip`.
  DragGrain drag_grain(Index p, double inv_mass, const Vec3& slip) const;

  const Mesh& mesh_;
  fluid::FluidSolver& fluid_;
  nscd::GrainSystem& grains_;
  CouplingSettings settings_;
  PhaseTimers* timers_;
  PhaseTimers own_timers_;
  PointLocator locator_;
  PorosityProjection projection_;  ///< the grains' centres (drag, forces, φ of spheres)
  std::unique_ptr<PorosityProjection> members_;  ///< clusters' members (φ of a cluster system)
  ImplicitDrag drag_;
  std::vector<double> phi_, phi_old_;
  std::vector<double> gamma_eff_;  ///< γ̃ per grain
  std::vector<Vec3> v_pred_;       ///< ṽ per grain
  std::vector<Vec3> fluid_force_, drag_force_, reaction_;
  std::vector<Index> force_ids_;
  double time_ = 0.0;
  long n_steps_ = 0;
};

}  // namespace sortflow::coupling
