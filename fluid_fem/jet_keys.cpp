#include "fluid_fem/jet_keys.h"

#include <algorithm>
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
  s.add("jet.exit_profile")
      .string()
      .def_str("top_hat")
      .choices({"top_hat", "rounded"})
      .when("nozzle", jet)
      .doc(
          "exit velocity profile: top_hat (U_eq up to the lip) or rounded (a top hat whose edge "
          "falls to 0 at the lip over exit_edge, centre speed raised to keep the momentum flux)");
  s.add("jet.exit_edge")
      .real()
      .def(0.05)
      .min(0.0, true)
      .max(0.5)
      .when("nozzle", jet)
      .unit("d_eq")
      .doc("rounded profile: width of the edge ramp, in equivalent exit diameters");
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
  jet.rounded = c.string("jet.exit_profile") == "rounded";
  jet.edge_width = c.real("jet.exit_edge");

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

RoundedExit rounded_exit(double diameter, double edge_width, double velocity) {
  // the means of f and f² over the exit disk (weight 2r/R² dr), midpoint rule on 20,000 rings:
  // f is piecewise quadratic, so the rule's error is O(1e-9), far below every use
  const double R = 0.5 * diameter, delta = edge_width * diameter;
  const int n = 20000;
  double m1 = 0.0, m2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double r = (i + 0.5) * R / n, w = 2.0 * r / (R * R) * (R / n);
    const double s = std::min(1.0, (R - r) / delta), f = s * (2.0 - s);
    m1 += w * f;
    m2 += w * f * f;
  }
  RoundedExit out;
  out.radius = R;
  out.edge = delta;
  out.centre_velocity = velocity / std::sqrt(m2);
  out.volume_flux_ratio = m1 / std::sqrt(m2);
  return out;
}

std::string describe_exit_profile(const JetSettings& jet) {
  if (!jet.rounded) return "";
  const RoundedExit re =
      rounded_exit(jet.exit.equivalent_diameter, jet.edge_width, jet.exit.equivalent_velocity);
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "jet: rounded exit profile, edge %.3g d_eq = %.4g mm: centre speed U_c = %.2f m/s "
                "(momentum flux of U_eq over A_eq), volume flux %.4f U_eq A_eq\n",
                jet.edge_width, 1e3 * re.edge, re.centre_velocity, re.volume_flux_ratio);
  return buf;
}

void apply_jet(const JetSettings& jet, FluidProblem& pb) {
  BoundaryCondition* exit = nullptr;
  for (auto& bc : pb.boundaries)
    if (bc.group == jet.exit_group) exit = &bc;
  if (!exit || exit->kind != BoundaryKind::inflow)
    throw std::invalid_argument("apply_jet: no inflow group '" + jet.exit_group + "'");
  exit->normal_velocity = Expression(jet.exit.equivalent_velocity);
  if (jet.rounded) {
    const RoundedExit re =
        rounded_exit(jet.exit.equivalent_diameter, jet.edge_width, jet.exit.equivalent_velocity);
    // r: the distance from the x axis (axisymmetric: y = r; 3D: the exit centred on the x axis)
    const std::string r = pb.geometry == FlowGeometry::axisymmetric ? "y" : "sqrt(y^2+z^2)";
    const std::string s = "min(1,max(0," + number(re.radius, "%.17g") + "-" + r + ")/" +
                          number(re.edge, "%.17g") + ")";
    exit->normal_velocity = Expression(number(re.centre_velocity, "%.17g") + "*" + s + "*(2-" + s + ")",
                                       "jet.exit_profile", SourcePos{"[jet]", 0});
  }
  exit->normal_velocity_table = TimeTable{};
  if (jet.density) pb.properties.density = *jet.density;
  if (jet.viscosity) pb.properties.viscosity = *jet.viscosity;
}

}  // namespace sortflow::fluid
