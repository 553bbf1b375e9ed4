#include "fluid_fem/jet_keys.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "core/input_error.h"

namespace sortflow::fluid {

void declare_jet_keys(CaseSchema& s) {
  const std::vector<std::string> jet = {"isentropic"};
  s.add("jet.nozzle")
      .string()
      .choices(jet)
      .doc(
          "exit model of the air jet (docs/MODEL.md, nozzle exit conditions): isentropic air, "
          "subsonic or choked with the notional nozzle; absent: no jet");
  s.add("jet.supply_pressure")
      .real()
      .required()
      .range(100.0, 1e7)
      .when("nozzle", jet)
      .unit("Pa")
      .doc("supply gauge pressure p_s over ambient_pressure, in Pa (1 bar = 1e5 Pa)");
  s.add("jet.exit_diameter")
      .real()
      .required()
      .min(0.0, true)
      .max(1.0)
      .when("nozzle", jet)
      .unit("m")
      .doc("exit diameter d_e of the nozzle");
  s.add("jet.stagnation_temperature")
      .real()
      .def(293.15)
      .range(100.0, 1000.0)
      .when("nozzle", jet)
      .unit("K")
      .doc("stagnation temperature T0 of the supply");
  s.add("jet.ambient_pressure")
      .real()
      .def(101325.0)
      .range(1e3, 1e7)
      .when("nozzle", jet)
      .unit("Pa")
      .doc("ambient (absolute) pressure p_a");
  s.add("jet.ambient_temperature")
      .real()
      .def(293.15)
      .range(100.0, 1000.0)
      .when("nozzle", jet)
      .unit("K")
      .doc("ambient temperature T_a (rho_a = p_a/(R T_a), mu_a by Sutherland)");
  s.add("jet.exit_group")
      .string()
      .def_str("exit")
      .when("nozzle", jet)
      .doc("inflow group given the equivalent exit velocity U_eq");
  s.add("jet.diameter_parameter")
      .string()
      .def_str("d")
      .when("nozzle", jet)
      .doc("[mesh.parameters] name given the equivalent exit diameter d_eq (\"\": none)");
}

namespace {

/// Runs `check`, appending the messages of an InputError it throws.
template <class F>
void collect(std::vector<std::string>& errors, F&& check) {
  try {
    check();
  } catch (const InputError& e) {
    errors.insert(errors.end(), e.messages().begin(), e.messages().end());
  }
}

std::string number(double v, const char* fmt = "%.6g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

}  // namespace

std::optional<JetSettings> jet_from_case(const Case& c) {
  if (!c.has("jet.nozzle")) return std::nullopt;
  JetSettings jet;
  jet.supply.supply_pressure = c.real("jet.supply_pressure");
  jet.supply.exit_diameter = c.real("jet.exit_diameter");
  jet.supply.stagnation_temperature = c.real("jet.stagnation_temperature");
  jet.supply.ambient_pressure = c.real("jet.ambient_pressure");
  jet.supply.ambient_temperature = c.real("jet.ambient_temperature");
  jet.exit_group = c.string("jet.exit_group");
  jet.diameter_parameter = c.string("jet.diameter_parameter");
  jet.exit = nozzle_exit(jet.supply);

  std::vector<std::string> errors;
  const std::string b = "boundary." + jet.exit_group + ".";
  collect(errors, [&] {
    if (!c.has(b + "kind") || c.string(b + "kind") != "inflow")
      c.fail("jet.exit_group", "must name a [boundary.<group>] with kind = \"inflow\" (" +
                                   (c.has(b + "kind") ? c.describe(b + "kind")
                                                      : "no [" + b.substr(0, b.size() - 1) + "]") +
                                   ")");
  });
  for (const char* key : {"normal_velocity", "normal_velocity_table"})
    collect(errors, [&] {
      if (c.given(b + key))
        c.fail(b + key, "is set by [jet] (U_eq = " + number(jet.exit.equivalent_velocity) +
                            " m/s): remove it");
    });
  collect(errors, [&] {
    const std::string p = "mesh.parameters." + jet.diameter_parameter;
    if (!jet.diameter_parameter.empty() && c.given(p))
      c.fail(p, "is set by [jet] (d_eq = " + number(jet.exit.equivalent_diameter) +
                    " m, jet.diameter_parameter): remove it");
  });
  if (c.given("fluid.density")) {
    const double rho_a = jet.exit.ambient_density;
    collect(errors, [&] {
      if (std::abs(c.real("fluid.density") - rho_a) > 1e-2 * rho_a)
        c.fail("fluid.density",
               "must be the ambient air density of [jet], p_a/(R T_a) = " + number(rho_a, "%.5g") +
                   " kg/m^3, within 1 % (leave it out to use it)");
    });
  } else {
    jet.density = jet.exit.ambient_density;
  }
  if (!c.given("fluid.viscosity")) jet.viscosity = jet.exit.ambient_viscosity;
  if (!errors.empty()) throw InputError(errors);
  return jet;
}

void apply_jet(const JetSettings& jet, MeshSource& mesh) {
  if (!jet.diameter_parameter.empty())
    mesh.parameters[jet.diameter_parameter] = jet.exit.equivalent_diameter;
}

void apply_jet(const JetSettings& jet, FluidProblem& pb) {
  BoundaryCondition* exit = nullptr;
  for (auto& bc : pb.boundaries)
    if (bc.group == jet.exit_group) exit = &bc;
  if (!exit || exit->kind != BoundaryKind::inflow)
    throw std::invalid_argument("apply_jet: no inflow group '" + jet.exit_group + "'");
  exit->normal_velocity = Expression(jet.exit.equivalent_velocity);
  exit->normal_velocity_table = TimeTable{};
  if (jet.density) pb.properties.density = *jet.density;
  if (jet.viscosity) pb.properties.viscosity = *jet.viscosity;
}

}  // namespace sortflow::fluid
