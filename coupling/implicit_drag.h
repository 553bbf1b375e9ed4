// The implicit drag on one grain (docs/MODEL.md §3.3), shared by the two-way coupled step
// (CoupledSolver) and the one-way coupling (OneWayCoupling): one place for the drag law's
// inputs, the 2D disk scaling, the shapes per material and the implicit reduction.
//
// For a grain p of radius rₚ (m), material mₐₜ, inverse mass 1/mₚ (1/kg; 0 for a grain held
// in place, m → ∞), at a point of porosity φ with the drag-free slip w̃ = u/φ − ṽₚ (m/s; ṽₚ
// the grain velocity predicted over the step without the drag, computed by the caller), over
// a step Δt (s):
//
//   γ(s)  = C_d · law(ρ, μ, φ_c, dₚ = 2 rₚ, |w| = s, φ_s, φ_⊥)          (kg/s; drag_law.h)
//           × 3/(4 rₚ) in 2D (the sphere coefficient per unit disk thickness: a disk of area
//           π r² then settles like the sphere, (π r²)/(4/3 π r³) = 3/(4r));
//   φ_c   = max(φ, porosity_floor);
//   γ     = fixed point of γ ← γ(|w̃|/(1 + γ Δt/mₚ)), n_passes = 5 evaluations from
//           γ ← γ(|w̃|): the law evaluated at the end-of-step slip, as the implicit grain
//           velocity vₚⁿ⁺¹ = ṽₚ + Δt γ̃ w̃ /mₚ gives u/φ − vₚⁿ⁺¹ = w̃/(1 + γ Δt/mₚ) (evaluating
//           it at w̃ itself would bias terminal velocities by O(Δt) for Reynolds-dependent
//           laws);
//   γ̃     = γ/(1 + γ Δt/mₚ)      (the scalar form of γ (I + γ Δt M⁻¹)⁻¹: unconditionally
//           stable, γ̃ → mₚ/Δt for stiff drag, γ̃ = γ for m → ∞);
//   F_drag = γ̃ w                 (N; w the slip at which the caller applies the force).
//
// The two-way step spreads γ̃ to the fluid nodes so the fluid sees −γ̃ (u/φ − ṽ) implicitly
// in u (docs/MODEL.md §3.4); both paths apply F_drag with w from the fluid at the end of the
// step.
//
// Parameters (ImplicitDragSettings):
//   law             drag law name from drag_laws() (dallavalle, difelice, holzer_sommerfeld);
//   drag            C_d > 0 (default 1), β (dallavalle's voidage exponent, default 1.8);
//   density         fluid ρ > 0, kg/m³ (default 1000);
//   viscosity       fluid μ > 0, Pa s (default 1e-3);
//   dim             2 (disks, per unit thickness) or 3 (spheres), default 3;
//   porosity_floor  lowest φ passed to the law, in (0, 1], default 0.3;
//   shapes          GrainShape per material index (sphericity φ_s and crosswise sphericity
//                   φ_⊥, both in (0, 1]); materials beyond the list are spheres (1, 1). Only
//                   holzer_sommerfeld reads them.
// The floating-point operations are exactly those of the two former paths
// (CoupledSolver::drag_gamma and OneWayCoupling::gamma), so answers did not change.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "contact_nscd/grain_system.h"
#include "core/types.h"
#include "coupling/drag_law.h"

namespace sortflow::coupling {

/// Shape of the grains of one material, for the drag law (1, 1 for spheres).
struct GrainShape {
  double sphericity = 1.0;            ///< φ_s, (0, 1]
  double crosswise_sphericity = 1.0;  ///< φ_⊥, (0, 1]
};

struct ImplicitDragSettings {
  std::string law = "dallavalle";
  DragParameters drag;             ///< C_d multiplier, β
  double density = 1000.0;         ///< ρ, kg/m³
  double viscosity = 1e-3;         ///< μ, Pa s
  int dim = 3;                     ///< 2: disks (3/(4r) scaling), 3: spheres
  double porosity_floor = 0.3;     ///< lowest φ passed to the law
  std::vector<GrainShape> shapes;  ///< per material index
};

/// The grain as the drag sees it.
struct DragGrain {
  double radius = 0.0;    ///< r, m (volume-equivalent)
  int material = -1;      ///< index into the shapes (out of range: a sphere)
  double inv_mass = 0.0;  ///< 1/m, 1/kg; 0 for a grain held in place (m → ∞)
  /// A rigid cluster's own shape (sphericity > 0): its Wadell sphericity and the crosswise
  /// sphericity of its projection normal to the slip; replaces the material's. Zero: none.
  GrainShape shape{0.0, 0.0};
};

class ImplicitDrag {
 public:
  /// Law evaluations of the fixed point (the first at the drag-free slip).
  static constexpr int n_passes = 5;

  /// Throws std::out_of_range (from the registry, naming the valid ones) for an unknown law.
  explicit ImplicitDrag(ImplicitDragSettings settings);

  /// The law's γ (kg/s; per unit thickness in 2D) at slip speed |w| = slip (m/s) and
  /// porosity phi (floored).
  double law_gamma(const DragGrain& grain, double slip, double phi) const;
  /// γ̃ = γ/(1 + γ Δt/m), γ from the fixed point at the end-of-step slip, for the drag-free
  /// slip speed slip_free = |w̃| (m/s), porosity phi and step dt (s).
  double coefficient(const DragGrain& grain, double slip_free, double phi, double dt) const;
  /// F_drag = γ̃ w (N) for a γ̃ from coefficient().
  static Vec3 force(double gamma_tilde, const Vec3& w) { return gamma_tilde * w; }
  /// F_drag = γ̃ w with γ̃ = coefficient(grain, |w|, phi, dt): the one-way form, where the
  /// drag-free slip is also the slip the force is applied at.
  Vec3 force(const DragGrain& grain, const Vec3& w, double phi, double dt) const {
    return force(coefficient(grain, w.norm(), phi, dt), w);
  }

  const ImplicitDragSettings& settings() const { return settings_; }
  const DragLaw& law() const { return *law_; }

 private:
  ImplicitDragSettings settings_;
  std::unique_ptr<DragLaw> law_;
};

/// The volume of grain p (m³): a sphere's 4/3 π r³ (a disk's π r² in 2D), a cluster's union.
double grain_volume(const nscd::GrainSystem& grains, Index p);
/// Grain p as the drag sees it, with inverse mass `inv_mass`: a sphere by its radius and
/// material; a rigid cluster by its volume-equivalent radius d_eq/2, its sphericity and the
/// crosswise sphericity of its projection normal to the slip `slip` (world frame; the body
/// frame direction q⁻¹ slip; a zero slip: seen from below).
DragGrain drag_grain(const nscd::GrainSystem& grains, Index p, double inv_mass, const Vec3& slip);

}  // namespace sortflow::coupling
