#include "fluid_fem/turbulence_keys.h"

#include "core/input_error.h"

namespace sortflow::fluid {

void declare_k_epsilon_keys(CaseSchema& s) {
  s.add("turbulence.intensity")
      .real()
      .min(0.0, true)
      .max(1.0)
      .def(0.05)
      .doc("inflow turbulence intensity I = u'/U: k = 1.5 (I U)^2");
  s.add("turbulence.length_scale")
      .real()
      .positive()
      .unit("m")
      .doc(
          "inflow turbulence length scale l: eps = C_mu^0.75 k^1.5 / l (e.g. 0.07 d); required "
          "with an inflow group unless inflow_k and inflow_epsilon are given");
  s.add("turbulence.reference_velocity")
      .real()
      .positive()
      .unit("m/s")
      .doc("U in k = 1.5 (I U)^2 (default: each inflow group's bulk normal speed)");
  s.add("turbulence.inflow_k")
      .real()
      .positive()
      .unit("m^2/s^2")
      .doc("inflow k, instead of intensity and length_scale (with inflow_epsilon)");
  s.add("turbulence.inflow_epsilon")
      .real()
      .positive()
      .unit("m^2/s^3")
      .doc("inflow epsilon, instead of intensity and length_scale (with inflow_k)");
  s.add("turbulence.ambient_k")
      .real()
      .positive()
      .def(1e-6)
      .unit("m^2/s^2")
      .doc("ambient k: initial state, backflow value at open boundaries, sustained level");
  s.add("turbulence.ambient_epsilon")
      .real()
      .positive()
      .def(1e-6)
      .unit("m^2/s^3")
      .doc("ambient epsilon (default pair: nu_T = 9e-8 m^2/s, time scale 1 s)");
  s.add("turbulence.sustain_ambient")
      .boolean()
      .def_bool(true)
      .doc("Spalart-Rumsey sustaining terms: still air keeps (ambient_k, ambient_epsilon)");
  s.add("turbulence.pope_correction")
      .boolean()
      .def_bool(false)
      .doc("Pope's (1978) round-jet vortex-stretching term C3 chi eps^2/k");
  s.add("turbulence.pope_c3").real().positive().def(0.79).doc("C3 of Pope's correction");
  s.add("turbulence.pope_chi_max")
      .real()
      .positive()
      .def(1.0)
      .doc("bound on |chi| in Pope's term (chi ~ 0.1 in a jet, huge where k/eps is ambient)");
  s.add("turbulence.wall")
      .string()
      .choices({"zero_flux"})
      .def_str("zero_flux")
      .doc("k, eps at walls: zero flux (a free jet's nozzle plate; no wall functions)");
  s.add("turbulence.bound_fraction")
      .real()
      .min(0.0, true)
      .max(1.0, true)
      .def(0.5)
      .doc("theta in phi = max(phi_SUPG, theta phi_monotone): the positivity bound");
  s.add("turbulence.steady_tolerance")
      .real()
      .positive()
      .def(1e-6)
      .doc("steady runs: relative change of k and eps per pseudo-time step");
  s.add("turbulence.local_time_scale")
      .real()
      .min(0.0)
      .def(0.0)
      .doc(
          "steady: local pseudo-time step, 1/dt_loc = max(1/dt, eps/(c k)) with c this value "
          "(0: off), docs/MODEL.md 1.3");
  s.add("turbulence.picard_iterations")
      .integer()
      .min(1)
      .def_int(1)
      .doc("re-linearisations of k, eps per time step");
  s.add("turbulence.petsc_options")
      .string()
      .def_str("")
      .doc("PETSc options of the k, eps solves, prefix turbulence_ added");
}

KEpsilonSettings read_k_epsilon_options(const Case& c, bool axisymmetric) {
  KEpsilonSettings out;
  KEpsilonOptions& o = out.options;
  o.density = c.real("fluid.density");
  o.viscosity = c.real("fluid.viscosity");
  o.axisymmetric = axisymmetric;
  o.pope_correction = c.boolean("turbulence.pope_correction");
  o.constants.c3 = c.real("turbulence.pope_c3");
  o.pope_chi_max = c.real("turbulence.pope_chi_max");
  o.ambient_k = c.real("turbulence.ambient_k");
  o.ambient_epsilon = c.real("turbulence.ambient_epsilon");
  o.sustain_ambient = c.boolean("turbulence.sustain_ambient");
  o.bound_fraction = c.real("turbulence.bound_fraction");
  o.local_time_scale = c.real("turbulence.local_time_scale");
  o.petsc_options = c.string("turbulence.petsc_options");
  out.steady_tolerance = c.real("turbulence.steady_tolerance");
  out.picard_iterations = static_cast<int>(c.integer("turbulence.picard_iterations"));
  const bool given_k = c.has("turbulence.inflow_k"), given_e = c.has("turbulence.inflow_epsilon");
  if (given_k != given_e)
    c.fail(given_k ? "turbulence.inflow_k" : "turbulence.inflow_epsilon",
           "needs its partner (turbulence.inflow_k and turbulence.inflow_epsilon go together)");
  for (const auto& name : c.children("boundary")) {
    const std::string kind = c.string("boundary." + name + ".kind");
    KEpsilonBoundary bc;
    bc.group = name;
    if (kind == "wall") bc.kind = KEpsilonBoundaryKind::wall;
    if (kind == "slip") bc.kind = KEpsilonBoundaryKind::symmetry;
    if (kind == "pressure") bc.kind = KEpsilonBoundaryKind::open;
    if (kind == "inflow") {
      bc.kind = KEpsilonBoundaryKind::inflow;
      bc.intensity = c.real("turbulence.intensity");
      if (c.has("turbulence.reference_velocity"))
        bc.reference_velocity = c.real("turbulence.reference_velocity");
      if (given_k) {
        bc.k = c.real("turbulence.inflow_k");
        bc.epsilon = c.real("turbulence.inflow_epsilon");
      } else if (c.has("turbulence.length_scale")) {
        bc.length_scale = c.real("turbulence.length_scale");
      } else {
        throw InputError("turbulence.length_scale missing: inflow group '" + name + "' (" +
                         c.describe("boundary." + name + ".kind") +
                         ") needs it, or turbulence.inflow_k and turbulence.inflow_epsilon");
      }
    }
    o.boundaries.push_back(bc);
  }
  return out;
}

}  // namespace sortflow::fluid
