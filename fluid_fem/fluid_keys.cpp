#include "fluid_fem/fluid_keys.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/case_mesh.h"
#include "core/input_error.h"

namespace sortflow::fluid {

namespace {

/// [fluid]: the fluid's properties and initial state.
void declare_fluid_properties(CaseSchema& s) {
  s.add("fluid.density").real().positive().def(1000.0).unit("kg/m^3").doc("fluid density rho");
  s.add("fluid.viscosity").real().positive().def(1e-3).unit("Pa s").doc("dynamic viscosity mu");
  s.add("fluid.gravity")
      .reals()
      .lengths({2, 3})
      .def("[0.0, -9.81, 0.0]")
      .unit("m/s^2")
      .doc("gravity vector g");
  s.add("fluid.initial_velocity")
      .expressions()
      .lengths({2, 3})
      .def("[0.0, 0.0, 0.0]")
      .unit("m/s")
      .doc("initial superficial velocity u(x, y, z, 0)");
  s.add("fluid.initial_pressure").expression().def(0.0).unit("Pa").doc("initial pressure");
  s.add("fluid.geometry")
      .string()
      .choices({"planar", "axisymmetric"})
      .def_str("planar")
      .doc(
          "planar, or axisymmetric (2D mesh: x the axis, y = r >= 0, swirl-free; fluxes and forces "
          "of the full revolution)");
  s.add("fluid.turbulence")
      .string()
      .choices({"none", "uniform", "k_epsilon"})
      .def_str("none")
      .doc(
          "RANS closure (docs/MODEL.md 1.3): none (laminar), uniform (fluid.eddy_viscosity), "
          "k_epsilon");
  s.add("fluid.eddy_viscosity")
      .expression()
      .def(0.0)
      .when("turbulence", {"uniform"})
      .unit("m^2/s")
      .doc(
          "uniform closure: kinematic eddy viscosity nu_T(x, y, z, t) >= 0; mu_eff = mu + rho "
          "nu_T");
}

/// [boundary.<group>]: the condition of each physical group, by kind (docs/MODEL.md §1.1).
void declare_boundary_keys(CaseSchema& s) {
  const std::vector<std::string> nitsche = {"wall", "slip", "inflow"};
  s.add("boundary.*.kind")
      .string()
      .required()
      .choices({"wall", "slip", "inflow", "pressure"})
      .doc("boundary condition of the physical group (docs/MODEL.md 1.1)");
  s.add("boundary.*.penalty")
      .real()
      .positive()
      .def(100.0)
      .when("kind", nitsche)
      .doc(
          "Nitsche coefficient C in C mu/h_n, h_n = d|K|/|F| the height of the facet's cell "
          "normal to the facet (wall: the jig's penalisation, 1..1e6)");
  s.add("boundary.*.normal_penalty")
      .real()
      .positive()
      .when("kind", nitsche)
      .doc(
          "C_n for the normal component (default: wall 2 penalty with penalty_form = paper, "
          "else penalty); not together with penalty_form");
  s.add("boundary.*.penalty_form")
      .string()
      .choices({"paper", "isotropic"})
      .def_str("paper")
      .when("kind", {"wall"})
      .doc(
          "paper: C mu/h_n on u - u_w plus the same on its normal part (normal held with 2C, "
          "tangential with C, the jig paper's form); isotropic: both with C");
  s.add("boundary.*.symmetric")
      .boolean()
      .def_bool(false)
      .when("kind", {"wall", "inflow"})
      .doc("add the symmetric Nitsche term");
  s.add("boundary.*.velocity")
      .expressions()
      .lengths({2, 3})
      .def("[0.0, 0.0, 0.0]")
      .when("kind", {"wall"})
      .unit("m/s")
      .doc("wall velocity v_w(x, y, z, t) (a belt)");
  s.add("boundary.*.normal_velocity")
      .expression()
      .def(0.0)
      .when("kind", {"inflow"})
      .unit("m/s")
      .doc("superficial velocity into the domain u_in(x, y, z, t); u.n = -u_in");
  s.add("boundary.*.normal_velocity_table")
      .string()
      .when("kind", {"inflow"})
      .doc(
          "file of (t, u_in) rows, linear interpolation; replaces normal_velocity (a measured pump "
          "law)");
  s.add("boundary.*.table_period")
      .real()
      .non_negative()
      .def(0.0)
      .when("kind", {"inflow"})
      .unit("s")
      .doc("repeat the table with this period (0: hold the end values)");
  s.add("boundary.*.tangential_velocity")
      .expressions()
      .lengths({2, 3})
      .def("[0.0, 0.0, 0.0]")
      .when("kind", {"inflow"})
      .unit("m/s")
      .doc("tangential velocity (normal part removed)");
  s.add("boundary.*.pressure")
      .expression()
      .def(0.0)
      .when("kind", {"pressure"})
      .unit("Pa")
      .doc("p_ref(x, y, z, t)");
}

/// [solver]: Newton, PETSc and the stabilisation.
void declare_solver_keys(CaseSchema& s) {
  s.add("solver.newton")
      .string()
      .choices({"converged", "one_step"})
      .def_str("converged")
      .doc("Newton to convergence, or one Newton step per time step (linearised implicit Euler)");
  s.add("solver.newton_max_iterations").integer().min(1).def_int(15).doc("Newton iterations");
  s.add("solver.newton_rtol").real().positive().def(1e-8).doc("relative residual tolerance");
  s.add("solver.newton_atol").real().positive().def(1e-10).doc("absolute residual tolerance");
  s.add("solver.line_search").boolean().def_bool(true).doc("backtracking when the residual grows");
  s.add("solver.max_step_reductions")
      .integer()
      .non_negative()
      .def_int(4)
      .doc("halvings of a failed step");
  s.add("solver.petsc_options")
      .string()
      .def_str("")
      .doc("PETSc options, prefix fluid_ added: \"-ksp_type gmres -pc_type asm\"");
  s.add("solver.pspg").boolean().def_bool(true).doc("PSPG stabilisation");
  s.add("solver.supg").boolean().def_bool(true).doc("SUPG stabilisation");
  s.add("solver.lsic").boolean().def_bool(true).doc("LSIC (grad-div) stabilisation");
  s.add("solver.drag_in_tau").boolean().def_bool(false).doc("drag coefficient in tau");
  s.add("solver.element_size")
      .string()
      .choices({"equivalent_diameter", "longest_edge"})
      .def_str("equivalent_diameter")
      .doc("h in tau: ball of the cell volume, or longest edge");
}

}  // namespace

void declare_fluid_keys(CaseSchema& s) {
  declare_mesh_keys(s, true);
  declare_fluid_properties(s);
  declare_boundary_keys(s);
  declare_solver_keys(s);
}

namespace {

VectorExpression vector_expr(const Case& c, const std::string& key) {
  VectorExpression v = c.expressions(key);
  while (v.size() < 3) v.emplace_back(0.0);
  return v;
}

/// A wall's normal coefficient comes from normal_penalty or from penalty_form, not both
/// (prefix k = "boundary.<g>.").
void check_penalty_form(const Case& c, const std::string& k) {
  if (c.given(k + "normal_penalty") && c.given(k + "penalty_form"))
    c.fail(k + "penalty_form",
           "cannot be combined with " + k +
               "normal_penalty, which sets the normal coefficient itself (give one of them)");
}

}  // namespace

void check_fluid_boundaries(const Case& c, const Mesh& mesh) {
  std::vector<std::string> errors;
  const auto named = c.children("boundary");
  for (const auto& g : named)
    if (c.has("boundary." + g + ".kind") && c.string("boundary." + g + ".kind") == "wall") {
      try {
        check_penalty_form(c, "boundary." + g + ".");
      } catch (const InputError& e) {
        errors.insert(errors.end(), e.messages().begin(), e.messages().end());
      }
    }
  std::string groups;
  for (const auto& g : mesh.boundary_names()) groups += (groups.empty() ? "" : ", ") + g;
  for (const auto& g : named)
    if (!mesh.boundary(g)) {
      try {
        c.fail("boundary." + g + ".kind", "names physical group '" + g + "', which mesh " +
                                              c.string("mesh.file") +
                                              " does not have (groups: " + groups + ")");
      } catch (const InputError& e) {
        errors.insert(errors.end(), e.messages().begin(), e.messages().end());
      }
    }
  for (const auto& g : mesh.boundary_names())
    if (std::find(named.begin(), named.end(), g) == named.end())
      errors.push_back("boundary." + g + ".kind missing: mesh group '" + g + "' of " +
                       c.describe("mesh.file") + " needs a boundary condition");
  if (!errors.empty()) throw InputError(errors);
}

FluidProblem fluid_problem_from_case(const Case& c, int dim) {
  FluidProblem pb;
  pb.properties.density = c.real("fluid.density");
  pb.properties.viscosity = c.real("fluid.viscosity");
  const auto g = c.reals("fluid.gravity");
  pb.properties.gravity = Vec3(g[0], g[1], g.size() > 2 && dim == 3 ? g[2] : 0.0);
  if (c.string("fluid.geometry") == "axisymmetric") {
    if (dim != 2)
      c.fail("fluid.geometry", "\"axisymmetric\" needs a 2D mesh (x the axis, y = r >= 0); " +
                                   c.describe("mesh.file") + " is " + std::to_string(dim) + "D");
    if (pb.properties.gravity[1] != 0.0)
      c.fail("fluid.gravity",
             "must lie along the axis x with fluid.geometry = \"axisymmetric\" "
             "(set [g_x, 0.0])");
    pb.geometry = FlowGeometry::axisymmetric;
  }
  const std::string turbulence = c.string("fluid.turbulence");
  if (turbulence == "uniform") {
    pb.turbulence = Turbulence::uniform;
    pb.eddy_viscosity = c.expression("fluid.eddy_viscosity");
    if (pb.eddy_viscosity.is_constant() && !(pb.eddy_viscosity(0, 0, 0, 0) >= 0.0))
      c.fail("fluid.eddy_viscosity", "must be >= 0 (m^2/s)");
    // (an expression is checked at every node by the solver)
  }
  // k_epsilon: the runner drives the transport (turbulence_k_epsilon.h) and sets ν_T
  if (turbulence == "k_epsilon") pb.turbulence = Turbulence::k_epsilon;
  for (const auto& name : c.children("boundary")) {
    const std::string k = "boundary." + name + ".";
    BoundaryCondition bc;
    bc.group = name;
    const std::string kind = c.string(k + "kind");
    if (kind == "wall") bc.kind = BoundaryKind::wall;
    if (kind == "slip") bc.kind = BoundaryKind::slip;
    if (kind == "inflow") bc.kind = BoundaryKind::inflow;
    if (kind == "pressure") bc.kind = BoundaryKind::pressure;
    if (bc.kind != BoundaryKind::pressure) {
      bc.penalty = c.real(k + "penalty");
      if (c.has(k + "normal_penalty")) bc.normal_penalty = c.real(k + "normal_penalty");
    }
    if (bc.kind == BoundaryKind::wall) {
      check_penalty_form(c, k);
      bc.penalty_form = c.string(k + "penalty_form") == "isotropic" ? WallPenaltyForm::isotropic
                                                                     : WallPenaltyForm::paper;
    }
    if (bc.kind == BoundaryKind::wall || bc.kind == BoundaryKind::inflow)
      bc.symmetric = c.boolean(k + "symmetric");
    if (bc.kind == BoundaryKind::wall) bc.wall_velocity = vector_expr(c, k + "velocity");
    if (bc.kind == BoundaryKind::inflow) {
      bc.normal_velocity = c.expression(k + "normal_velocity");
      if (c.has(k + "normal_velocity_table"))
        bc.normal_velocity_table =
            TimeTable::load(c.file_path(k + "normal_velocity_table").string(),
                            k + "normal_velocity_table", c.real(k + "table_period"));
      bc.tangential_velocity = vector_expr(c, k + "tangential_velocity");
    }
    if (bc.kind == BoundaryKind::pressure) bc.pressure = c.expression(k + "pressure");
    pb.boundaries.push_back(std::move(bc));
  }
  if (c.has("time.scheme") && c.string("time.scheme") == "bdf2") pb.scheme = TimeScheme::bdf2;
  pb.newton.one_step = c.string("solver.newton") == "one_step";
  pb.newton.max_iterations = static_cast<int>(c.integer("solver.newton_max_iterations"));
  pb.newton.rtol = c.real("solver.newton_rtol");
  pb.newton.atol = c.real("solver.newton_atol");
  pb.newton.line_search = c.boolean("solver.line_search");
  pb.newton.max_step_reductions = static_cast<int>(c.integer("solver.max_step_reductions"));
  pb.petsc_options = c.string("solver.petsc_options");
  pb.stabilisation.pspg = c.boolean("solver.pspg");
  pb.stabilisation.supg = c.boolean("solver.supg");
  pb.stabilisation.lsic = c.boolean("solver.lsic");
  pb.stabilisation.drag_in_tau = c.boolean("solver.drag_in_tau");
  pb.stabilisation.element_size = c.string("solver.element_size") == "longest_edge"
                                      ? ElementSize::longest_edge
                                      : ElementSize::equivalent_diameter;
  return pb;
}


void declare_probe_keys(CaseSchema& s) {
  s.add("probes.*.x").reals().lengths({2, 3}).required().unit("m").doc("probe point");
  s.add("probes.*.name").string().def_str("").doc("column prefix in probes.csv");
}

std::vector<Probe> probes_from_case(const Case& c) {
  std::vector<Probe> out;
  for (std::size_t i = 0; i < c.size("probes"); ++i) {
    const std::string k = "probes." + std::to_string(i) + ".";
    const auto x = c.reals(k + "x");
    out.push_back({c.string(k + "name"), Vec3(x[0], x[1], x.size() > 2 ? x[2] : 0.0)});
  }
  return out;
}

void set_initial_state(const Case& c, const Mesh& mesh, FluidSolver& fluid) {
  const VectorExpression u0 = vector_expr(c, "fluid.initial_velocity");
  const Expression p0 = c.expression("fluid.initial_pressure");
  std::vector<Vec3> u(mesh.n_nodes());
  std::vector<double> p(mesh.n_nodes());
  for (std::size_t i = 0; i < u.size(); ++i) {
    const Vec3& x = mesh.node(static_cast<Index>(i));
    for (int k = 0; k < 3; ++k) u[i][k] = u0[k](x[0], x[1], x[2], 0.0);
    p[i] = p0(x[0], x[1], x[2], 0.0);
  }
  fluid.set_state(u, p);
}

void refuse_fluid_options(const Case& c, const std::string& runner, bool axisymmetric, bool k_epsilon) {
  if (!axisymmetric && c.string("fluid.geometry") == "axisymmetric")
    c.fail("fluid.geometry", "\"axisymmetric\" is for fluid cases: a " + runner + " case is planar");
  if (!k_epsilon && c.string("fluid.turbulence") == "k_epsilon")
    c.fail("fluid.turbulence", "\"k_epsilon\" is driven by the fluid runner only; a " + runner +
                                   " case takes \"none\" or \"uniform\"");
}

}  // namespace sortflow::fluid
