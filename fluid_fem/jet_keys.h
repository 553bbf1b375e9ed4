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
};

/// The jet of the case, or none when jet.nozzle is not given. Checks the exit group (a
/// [boundary.<g>] of kind inflow without normal_velocity / normal_velocity_table), the mesh
/// parameter (not also in [mesh.parameters]) and a given fluid.density (within 1 % of ρ_a);
/// throws InputError listing every problem, each naming key, value and file:line.
std::optional<JetSettings> jet_from_case(const Case& c);

/// The mesh for the jet: parameters[diameter_parameter] = d_eq (nothing if it is empty).
void apply_jet(const JetSettings& jet, MeshSource& mesh);

/// The jet in the fluid problem: u_in = U_eq on the exit group (spatially uniform, constant),
/// ρ_a and μ_a into the properties unless the case gave them. Throws std::invalid_argument if
/// the problem has no such inflow group (jet_from_case has checked the case already).
void apply_jet(const JetSettings& jet, FluidProblem& problem);

}  // namespace sortflow::fluid
