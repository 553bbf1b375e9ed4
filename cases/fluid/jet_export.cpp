#include "cases/fluid/jet_export.h"

#include <cmath>
#include <cstdio>
#include <string>

#include "core/input_error.h"
#include "core/output.h"

namespace sortflow::cases {

void declare_jet_export_keys(CaseSchema& s) {
  s.add("output.jet_field")
      .boolean()
      .def_bool(true)
      .doc(
          "runs with a [jet]: write jet_field.h5, the field and its nozzle frame for the one-way "
          "coupling");
}

coupling::JetFrame jet_frame(const Mesh& mesh, const fluid::FluidProblem& problem,
                             const fluid::JetSettings& jet) {
  const BoundaryGroup* exit = mesh.boundary(jet.exit_group);
  if (!exit || exit->facet_measure.empty())
    throw RunError("jet field: the exit group '" + jet.exit_group + "' has no facets");
  const int d = mesh.dim();
  double area = 0.0;
  Vec3 centre = Vec3::Zero(), normal = Vec3::Zero();
  for (std::size_t f = 0; f < exit->facet_measure.size(); ++f) {
    Vec3 mid = Vec3::Zero();
    for (int a = 0; a < d; ++a) mid += mesh.node(exit->facet_nodes[d * f + a]) / d;
    area += exit->facet_measure[f];
    centre += exit->facet_measure[f] * mid;
    normal += exit->facet_measure[f] * exit->facet_normal[f];
  }
  coupling::JetFrame frame;
  frame.axisymmetric = problem.geometry == fluid::FlowGeometry::axisymmetric;
  frame.origin = centre / area;
  frame.axis = -normal.normalized();
  if (frame.axisymmetric) {
    if (std::abs(frame.axis.x() - 1.0) > 1e-9)
      throw RunError("jet field: the axisymmetric exit group '" + jet.exit_group +
                     "' is not normal to the axis (its inflow direction is not +x)");
    frame.axis = Vec3::UnitX();
    frame.origin = Vec3(frame.origin.x(), 0.0, 0.0);
  }
  frame.exit_diameter = jet.exit.equivalent_diameter;
  frame.nozzle_diameter = jet.supply.exit_diameter;
  frame.exit_velocity = jet.exit.equivalent_velocity;
  frame.density = problem.properties.density;
  frame.viscosity = problem.properties.viscosity;
  return frame;
}

void export_jet_field(const std::filesystem::path& dir, const Mesh& mesh,
                      const fluid::FluidSolver& fluid, const fluid::JetSettings& jet,
                      const fluid::KEpsilon* ke) {
  if (fluid.problem().geometry != fluid::FlowGeometry::axisymmetric && mesh.dim() != 3) {
    std::printf("jet field: a planar 2D jet is not a nozzle of the valve bar: no jet_field.h5\n");
    return;
  }
  const coupling::JetFrame frame = jet_frame(mesh, fluid.problem(), jet);
  {
    XdmfFieldWriter out(dir, "jet_field", mesh);
    std::vector<double> u(3 * mesh.n_nodes());
    const std::vector<Vec3> v = fluid.velocities();
    for (std::size_t i = 0; i < v.size(); ++i)
      for (int k = 0; k < 3; ++k) u[3 * i + k] = v[i][k];
    const std::vector<double> p = fluid.pressures();
    std::vector<FieldView> fields{{"velocity", 3, u.data()}, {"pressure", 1, p.data()}};
    if (ke) {
      fields.push_back({"k", 1, ke->k().data()});
      fields.push_back({"epsilon", 1, ke->epsilon().data()});
      fields.push_back({"eddy_viscosity", 1, ke->nu_t().data()});
    }
    out.write(fluid.time(), fields);
  }
  // The frame goes into a copy, renamed over jet_field.h5 once whole: HDF5 changes metadata in
  // place, so a kill while it wrote into the file itself could damage the field (core/step_files.h).
  const std::filesystem::path h5 = dir / "jet_field.h5", tmp = dir / "jet_field.h5.tmp";
  std::filesystem::copy_file(h5, tmp, std::filesystem::copy_options::overwrite_existing);
  coupling::write_jet_frame(tmp, frame);
  std::filesystem::rename(tmp, h5);
  std::printf(
      "jet field: %s (%s), nozzle exit at (%.6g, %.6g, %.6g) m, axis (%.4g, %.4g, %.4g), d %.6g m, "
      "U %.6g m/s\n",
      (dir / "jet_field.h5").string().c_str(), frame.axisymmetric ? "axisymmetric x-r" : "3D",
      frame.origin.x(), frame.origin.y(), frame.origin.z(), frame.axis.x(), frame.axis.y(),
      frame.axis.z(), frame.exit_diameter, frame.exit_velocity);
}

}  // namespace sortflow::cases
