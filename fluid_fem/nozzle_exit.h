// Nozzle exit conditions from the supply pressure (docs/MODEL.md, "Nozzle exit conditions"):
// the compressible exit of a valve's air nozzle and the incompressible jet the fluid solver
// computes in its place.
//
// Isentropic flow of air (perfect gas, γ = 1.4, R = 287 J/(kg K)) from the stagnation state
// p₀ = p_a + p_s (p_s the supply gauge pressure over ambient p_a), T₀, through a convergent
// nozzle of exit diameter d_e (area A_e = π d_e²/4) into ambient air at p_a, T_a:
//
//   critical pressure ratio  (p₀/p)* = ((γ+1)/2)^(γ/(γ−1)) = 1.8929
//   subsonic, p₀/p_a < 1.8929: exit at p_e = p_a, with
//       M_e² = 2/(γ−1) [ (p₀/p_a)^((γ−1)/γ) − 1 ],    T_e = T₀ / (1 + (γ−1)/2 M_e²)
//   choked, p₀/p_a ≥ 1.8929: M_e = 1, T_e = 2 T₀/(γ+1), p_e = p₀ / 1.8929 > p_a
//       (under-expanded: the jet expands to p_a in a shock cell structure past the exit)
//   then ρ_e = p_e/(R T_e), U_e = M_e √(γ R T_e), ṁ = ρ_e U_e A_e,
//        J = ρ_e U_e² A_e + (p_e − p_a) A_e   (momentum flux, the thrust of the nozzle).
//
// Notional nozzle (the "pseudo-diameter" of Birch et al.; the mass- and momentum-conserving
// form of Birch, Hughes & Swaffield 1987; Birch et al. 1984 conserve the mass only): a nozzle at
// ambient pressure with the same ṁ and J. The incompressible solver fills it with ambient air
// ρ_a = p_a/(R T_a):
//
//   U_eq = J / ṁ,   A_eq = ṁ / (ρ_a U_eq),   d_eq = √(4 A_eq/π),   so that ρ_a U_eq² A_eq = J.
//
// For a subsonic exit (p_e = p_a) U_eq = U_e and d_eq = d_e √(ρ_e/ρ_a): the equivalent diameter of
// Thring & Newby (1953) that makes the far field of a jet of density ρ_e into ρ_a collapse on
// that of a jet of the ambient fluid (the far field depends on J and ρ_a only). Both branches
// give the same state at p₀/p_a = 1.8929 (continuous in p_s).
//
// References: A. H. Shapiro, The Dynamics and Thermodynamics of Compressible Fluid Flow (1953),
// ch. 4 (isentropic nozzle flow, the tables of M(p/p₀)); M. W. Thring, M. P. Newby, 4th Symp.
// (Int.) on Combustion (1953) 789–796; A. D. Birch, D. R. Brown, M. G. Dodson, F. Swaffield,
// Combust. Sci. Technol. 36 (1984) 249–261; A. D. Birch, D. J. Hughes, F. Swaffield, Combust.
// Sci. Technol. 52 (1987) 161–171.
//
// Ambient viscosity: Sutherland's law for air, μ = μ_r (T/T_r)^1.5 (T_r + S)/(T + S) with
// μ_r = 1.716e-5 Pa s, T_r = 273.15 K, S = 110.4 K (1.813e-5 Pa s at 293.15 K).
#pragma once

#include <string>

namespace sortflow::fluid {

/// Air as a perfect gas.
inline constexpr double air_gamma = 1.4;           ///< ratio of specific heats γ
inline constexpr double air_gas_constant = 287.0;  ///< specific gas constant R, J/(kg K)

/// p₀/p at Mach 1: ((γ+1)/2)^(γ/(γ−1)) = 1.8929 for γ = 1.4.
double critical_pressure_ratio();

/// Dynamic viscosity of air at temperature T (K), Sutherland's law (Pa s); T > 0.
double air_viscosity(double temperature);

/// The supply of one nozzle. Units: Pa, m, K.
struct NozzleSupply {
  double supply_pressure = 1e5;            ///< gauge p_s = p₀ − p_a, Pa, > 0
  double exit_diameter = 2e-3;             ///< d_e, m, > 0
  double stagnation_temperature = 293.15;  ///< T₀, K, > 0
  double ambient_pressure = 101325.0;      ///< p_a, Pa, > 0
  double ambient_temperature = 293.15;     ///< T_a, K, > 0
};

/// The exit state and its incompressible equivalent. Units SI: Pa, K, kg/m³, m/s, m², kg/s, N.
struct NozzleExit {
  bool choked = false;
  double pressure_ratio = 1.0;       ///< p₀/p_a
  double mach = 0.0;                 ///< M_e
  double temperature = 0.0;          ///< T_e
  double pressure = 0.0;             ///< p_e (= p_a when subsonic)
  double density = 0.0;              ///< ρ_e
  double velocity = 0.0;             ///< U_e
  double area = 0.0;                 ///< A_e = π d_e²/4
  double mass_flow = 0.0;            ///< ṁ = ρ_e U_e A_e
  double momentum_flux = 0.0;        ///< J = ρ_e U_e² A_e + (p_e − p_a) A_e
  double ambient_density = 0.0;      ///< ρ_a = p_a/(R T_a)
  double ambient_viscosity = 0.0;    ///< μ_a (Sutherland)
  double equivalent_velocity = 0.0;  ///< U_eq = J/ṁ
  double equivalent_area = 0.0;      ///< A_eq = ṁ/(ρ_a U_eq)
  double equivalent_diameter = 0.0;  ///< d_eq = √(4 A_eq/π)
  /// Reynolds number of the equivalent jet, ρ_a U_eq d_eq / μ_a.
  double reynolds() const {
    return ambient_density * equivalent_velocity * equivalent_diameter / ambient_viscosity;
  }
};

/// The exit of `supply` (relations above). Throws std::invalid_argument on a non-positive input.
NozzleExit nozzle_exit(const NozzleSupply& supply);

/// Several lines "jet: ..." with U_e, ρ_e, Mach, T_e, p_e, ṁ, J, U_eq, d_eq, Re (for the run log).
std::string describe(const NozzleExit& exit);

}  // namespace sortflow::fluid
