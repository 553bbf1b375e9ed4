// Drag laws: the fluid force on one grain, F_drag = γ w, as a coefficient γ (kg/s) of the
// intrinsic slip velocity w = u/φ − v_p (u superficial fluid velocity at the grain, v_p the
// grain velocity). Chosen by name from the case file through drag_laws(), each with a
// multiplier C_d (the jig study sweeps it). docs/MODEL.md §3.2.
//
// Common inputs (SI): fluid density ρ (kg/m³), viscosity μ (Pa s), porosity φ ∈ (0, 1] at
// the grain, volume-equivalent diameter d (m), |w| (m/s), and for non-spherical grains the
// sphericity φ_s and crosswise sphericity φ_⊥ (both in (0, 1], 1 for a sphere).
//
//  * dallavalle (Dallavalle 1943 C_D with a Richardson–Zaki/Wen–Yu voidage exponent; the jig
//    paper and MigFlow):
//        γ = φ^(−β) (π d²/4) (ρ/2) (0.63 √|w| + 4.8 √(μ/(ρ d φ)))²,   β = 1.8 by default.
//    Equivalently γ = φ^(−β) ½ ρ A C_D(Re) |w| with C_D = (0.63 + 4.8/√Re)², Re = φ ρ d |w|/μ.
//  * difelice (Di Felice 1994), as docs/MODEL.md writes it for the sorter papers:
//        F = ½ ρ C_D(Re) A |w| w φ^(1−χ),  C_D = (0.63 + 4.8/√Re)²,  Re = φ ρ d |w| / μ,
//        χ = 3.7 − 0.65 exp(−(1.5 − log₁₀ Re)²/2),  A = π d²/4,
//    with w the INTRINSIC slip (so Re is the Reynolds number of the superficial slip φ|w|).
//    Note: Di Felice's paper writes ε^(2−χ) for the intrinsic slip; docs/MODEL.md's φ^(1−χ) is used
//    here (identical for the dilute sorter flows, φ → 1).
//  * holzer_sommerfeld (Hölzer & Sommerfeld 2008) C_D for non-spherical grains:
//        C_D = 8/(Re √φ_⊥) + 16/(Re √φ_s) + 3/(√Re φ_s^(3/4)) + 0.42·10^(0.4 (−log₁₀ φ_s)^0.2)/φ_⊥,
//    with the crosswise projected area A = π d²/(4 φ_⊥) and the Di Felice voidage correction
//    φ^(1−χ) as above.
// All laws return γ ≥ 0 and are finite for |w| = 0 (the Stokes limit).
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "core/registry.h"

namespace sortflow::coupling {

struct DragInput {
  double density = 1000.0;   ///< ρ, kg/m³
  double viscosity = 1e-3;   ///< μ, Pa s
  double porosity = 1.0;     ///< φ at the grain
  double diameter = 0.01;    ///< d, m
  double slip = 0.0;         ///< |w|, intrinsic slip speed, m/s
  double sphericity = 1.0;   ///< φ_s
  double crosswise_sphericity = 1.0;  ///< φ_⊥
};

class DragLaw {
 public:
  virtual ~DragLaw() = default;
  /// γ (kg/s) such that F_drag = γ w.
  virtual double gamma(const DragInput& in) const = 0;
  virtual std::string name() const = 0;
};

struct DragParameters {
  double multiplier = 1.0;  ///< C_d, > 0
  double beta = 1.8;        ///< dallavalle voidage exponent β
};

using DragFactory = std::function<std::unique_ptr<DragLaw>(const DragParameters&)>;
/// The registry: "dallavalle", "difelice", "holzer_sommerfeld".
Registry<DragFactory>& drag_laws();

/// Reynolds number Re = φ ρ d |w| / μ.
double particle_reynolds(const DragInput& in);
/// Di Felice's exponent χ(Re).
double difelice_chi(double re);
/// Hölzer–Sommerfeld C_D(Re, φ_s, φ_⊥).
double holzer_sommerfeld_cd(double re, double sphericity, double crosswise);

}  // namespace sortflow::coupling
