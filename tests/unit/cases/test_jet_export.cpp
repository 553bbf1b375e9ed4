// The nozzle frame of a jet run (cases/fluid/jet_export.h) on meshes whose exit is known:
//  * axisymmetric: the exit segment x = 0, 0 <= y <= 0.5 of a 2D box mesh: the frame's
//    origin on the axis (not the segment's centroid at y = 0.25), its axis +x;
//  * 3D: the face x = 0 of a box [0, 1] × [0, 0.6] × [0, 0.4] (outward normal −x): origin the
//    face's centroid (0, 0.3, 0.2), axis +x; and an exit on the face y = 0.6 (outward +y):
//    axis −y;
//  * the exit, the air and the geometry copied from the jet and the problem.
#include <catch2/catch.hpp>

#include "cases/fluid/jet_export.h"
#include "core/input_error.h"

using namespace sortflow;

namespace {

fluid::JetSettings jet_on(const std::string& group) {
  fluid::JetSettings j;
  j.exit_group = group;
  j.supply.exit_diameter = 2e-3;
  j.exit = fluid::nozzle_exit(j.supply);
  return j;
}

}  // namespace

TEST_CASE("the nozzle frame of an axisymmetric jet run is on the axis, along +x", "[jet_export]") {
  const Mesh mesh = make_box_mesh(2, {4, 3, 0}, Vec3(1.0, 0.5, 0.0));  // the exit: "left", x = 0
  fluid::FluidProblem pb;
  pb.geometry = fluid::FlowGeometry::axisymmetric;
  pb.properties.density = 1.2043;
  pb.properties.viscosity = 1.8133e-5;
  const fluid::JetSettings jet = jet_on("left");
  const coupling::JetFrame f = cases::jet_frame(mesh, pb, jet);
  CHECK(f.axisymmetric);
  CHECK(f.origin == Vec3::Zero());
  CHECK(f.axis == Vec3::UnitX());
  CHECK(f.exit_diameter == jet.exit.equivalent_diameter);
  CHECK(f.exit_velocity == jet.exit.equivalent_velocity);
  CHECK(f.nozzle_diameter == 2e-3);
  CHECK(f.density == 1.2043);
  CHECK(f.viscosity == 1.8133e-5);
  CHECK_THROWS_AS(cases::jet_frame(mesh, pb, jet_on("top")), RunError);  // not normal to the axis
  CHECK_THROWS_AS(cases::jet_frame(mesh, pb, jet_on("nowhere")), RunError);  // no such group
}

TEST_CASE("the nozzle frame of a 3D jet run: the exit's centroid, minus its outward normal",
          "[jet_export]") {
  const Mesh mesh = make_box_mesh(3, {4, 3, 2}, Vec3(1.0, 0.6, 0.4));
  fluid::FluidProblem pb;
  const coupling::JetFrame left = cases::jet_frame(mesh, pb, jet_on("left"));
  CHECK(!left.axisymmetric);
  CHECK((left.origin - Vec3(0.0, 0.3, 0.2)).norm() < 1e-14);
  CHECK((left.axis - Vec3::UnitX()).norm() < 1e-14);
  const coupling::JetFrame top = cases::jet_frame(mesh, pb, jet_on("top"));
  CHECK((top.origin - Vec3(0.5, 0.6, 0.2)).norm() < 1e-14);
  CHECK((top.axis + Vec3::UnitY()).norm() < 1e-14);
}
