// The [jet] section of a case file: an air jet whose exit is computed from the valve's supply
// pressure (fluid_fem/nozzle_exit.h, docs/MODEL.md "Nozzle exit conditions"), imposed on the
// incompressible fluid solver as its equivalent exit:
//
//   [jet]
//   nozzle = "isentropic"            # the exit model; without it the case has no jet
//   supply_pressure = 1.0e5          # Pa, gauge (over ambient_pressure); 1 bar = 1e5 Pa
//   exit_diameter = 2.0e-3           # m, the real nozzle's exit diameter d_e
//   stagnation_temperature = 293.15  # K (default)
//   ambient_pressure = 101325.0      # Pa (default)
//   ambient_temperature = 293.15     # K (default)
//   exit_group = "exit"              # the inflow group that gets u_in = U_eq (default "exit")
//   diameter_parameter = "d"         # the .geo parameter that gets d_eq (default "d"; "": none)
//   exit_profile = "top_hat"         # or "rounded" (default top_hat)
//   exit_edge = 0.05                 # rounded: edge width δ in d_eq, in (0, 0.5] (default 0.05)
//
// Exit profiles. top_hat: u_in = U_eq on the whole exit group, also at the lip node it shares
// with the plate, so the weakly imposed P1 velocity falls from U_eq to the plate's 0 within
// one element (a datum discontinuous at the lip: the strain there grows as U_eq/h and the lip's
// discrete momentum flux, wiggles and k–ε production change with h). rounded: a top hat whose
// edge falls to 0 at the lip over a stated width δ = exit_edge · d_eq (the exit's boundary
// layer, resolved by the mesh instead of by one element),
//     u_in(r) = U_c f(s),  f(s) = s (2 − s),  s = min(1, (R − r)/δ),  R = d_eq/2,
// r the distance from the x axis (the exit centred on it, as meshes/nozzle_jet*.geo), and the
// centre speed U_c = U_eq / ⟨f²⟩^½ (⟨·⟩ the mean over the exit disk) so that the exit's
// momentum flux ρ∫u_in² dA is the notional nozzle's ρ U_eq² A_eq (the far field of a jet
// depends on J and ρ_a, docs/MODEL.md §1.4); its volume flux is then ⟨f⟩/⟨f²⟩^½ of U_eq A_eq
// (0.9805 for δ = 0.05 d_eq, where U_c = 1.0487 U_eq).
//
// A user gives the supply pressure; the run builds the mesh for d_eq (mesh.parameters.<d> must
// not be given too), imposes U_eq as [boundary.<exit_group>] normal_velocity (the group must be
// an inflow without its own normal_velocity), and fills fluid.density = ρ_a and
// fluid.viscosity = μ_a (Sutherland) unless the case gives them (a given density must agree
// with ρ_a within 1 %). Each check fails with the key, value and file:line (exit 2).
//
// A runner with a fluid uses it as
//
//   const std::optional<JetSettings> jet = jet_from_case(c);  // before the mesh
//   MeshSource src = mesh_source_from_case(c, smoke);
//   if (jet) apply_jet(*jet, src);                            // d_eq into the .geo
//   const Mesh mesh = load_mesh(src);
//   FluidProblem pb = fluid_problem_from_case(c, mesh.dim());
//   if (jet) apply_jet(*jet, pb);                             // U_eq, rho_a, mu_a
//   if (jet && root) std::printf("%s", describe(jet->exit).c_str());
//
// and declares the keys with declare_jet_keys(schema).
#pragma once

#include <optional>
#include <string>

#include "core/case_file.h"
#include "core/case_schema.h"
#include "core/mesh.h"
#include "fluid_fem/fluid_problem.h"
#include "fluid_fem/nozzle_exit.h"

namespace sortflow::fluid {

/// Declare the [jet] keys (all gated by jet.nozzle).
void declare_jet_keys(CaseSchema& schema);

/// A case's jet: its supply, its exit and where the exit goes.
struct JetSettings {
  NozzleSupply supply;
  NozzleExit exit;
  std::string exit_group;           ///< inflow group given u_in = U_eq
  std::string diameter_parameter;   ///< .geo parameter given d_eq; empty: none
  std::optional<double> density;    ///< ρ_a, when the case does not give fluid.density
  std::optional<double> viscosity;  ///< μ_a, when the case does not give fluid.viscosity
  bool rounded = false;             ///< exit_profile = "rounded" (else top_hat)
  double edge_width = 0.05;         ///< rounded: δ / d_eq, in (0, 0.5]
};

/// The rounded exit profile of a diameter (m), an edge width (δ/d) and the top hat's speed
/// U_eq (m/s): R, δ (m), the centre speed U_c (m/s) that keeps the momentum flux, and the
/// volume flux over U_eq A_eq.
struct RoundedExit {
  double radius = 0.0, edge = 0.0, centre_velocity = 0.0, volume_flux_ratio = 1.0;
};
RoundedExit rounded_exit(double diameter, double edge_width, double velocity);
/// One line naming the rounded profile's U_c and volume flux ("" for top_hat).
std::string describe_exit_profile(const JetSettings& jet);

/// The jet of the case, or none when jet.nozzle is not given. Checks the exit group (a
/// [boundary.<g>] of kind inflow without normal_velocity / normal_velocity_table), the mesh
/// parameter (not also in [mesh.parameters]) and a given fluid.density (within 1 % of ρ_a);
/// throws InputError listing every problem, each naming key, value and file:line.
std::optional<JetSettings> jet_from_case(const Case& c);

/// The mesh for the jet: parameters[diameter_parameter] = d_eq (nothing if it is empty).
void apply_jet(const JetSettings& jet, MeshSource& mesh);

/// The jet in the fluid problem: u_in = U_eq on the exit group (top_hat; rounded: the profile
/// above),
/// ρ_a and μ_a into the properties unless the case gave them. Throws std::invalid_argument if
/// the problem has no such inflow group (jet_from_case has checked the case already).
void apply_jet(const JetSettings& jet, FluidProblem& problem);

}  // namespace sortflow::fluid
