#include "cases/belt_sorter/vibrating_feed.h"

#include <cmath>
#include <string>

namespace sortflow::belt_sorter {

void declare_vibrating_feed_keys(CaseSchema& s) {
  s.add("feeder.back_x").real().def(-0.2).unit("m").doc("vibrating feeder: the plate's back end");
  s.add("feeder.end_x")
      .real()
      .def(-0.08)
      .unit("m")
      .doc("vibrating feeder: the plate's discharge edge (over the slide)");
  s.add("feeder.height")
      .real()
      .def(0.15)
      .unit("m")
      .doc("vibrating feeder: the plate's height above the belt");
  s.add("feeder.wall_height")
      .real()
      .positive()
      .def(0.03)
      .unit("m")
      .doc("vibrating feeder: side and back walls");
  s.add("feeder.angle")
      .real()
      .range(0, 90)
      .def(25.0)
      .unit("deg")
      .doc("vibration angle from the plate (in +x)");
  s.add("feeder.frequency").real().positive().def(50.0).unit("Hz").doc("vibration frequency");
  s.add("feeder.amplitude")
      .real()
      .non_negative()
      .def(3e-4)
      .unit("m")
      .doc("vibration amplitude (uniform)");
  s.add("feeder.corner_amplitudes")
      .reals()
      .lengths({4})
      .non_negative()
      .unit("m")
      .doc(
          "amplitudes at the plate's corners [back -y, front -y, back +y, front +y] (replaces "
          "amplitude)");
  s.add("feeder.material").string().def_str("steel").doc("material of the feeder plate and walls");
  s.add("container.back_x").real().def(-0.19).unit("m").doc("batch container: back wall");
  s.add("container.front_x").real().def(-0.13).unit("m").doc("batch container: front wall");
  s.add("container.height")
      .real()
      .positive()
      .def(0.1)
      .unit("m")
      .doc("batch container: wall height");
  s.add("container.gap")
      .real()
      .positive()
      .def(0.001)
      .unit("m")
      .doc("batch container: above the plate at rest");
  s.add("container.lift_speed")
      .real()
      .non_negative()
      .def(0.01)
      .unit("m/s")
      .doc("batch container: lifting speed");
  s.add("container.lift_start")
      .real()
      .non_negative()
      .def(0.3)
      .unit("s")
      .doc("batch container: lifting starts");
  s.add("container.lift_height")
      .real()
      .non_negative()
      .def(0.02)
      .unit("m")
      .doc("batch container: lifted this far");
  s.add("container.batch_mass")
      .real()
      .positive()
      .def(50.0)
      .unit("g")
      .doc("the batch in the container");
  s.add("container.material").string().def_str("steel").doc("material of the container");
}

double feeder_top(const Case& c) {
  return c.real("feeder.height") + c.real("container.gap") + c.real("container.height") +
         c.real("container.lift_height");
}

double feeder_back(const Case& c) {
  return c.real("feeder.back_x");
}

FeederGeometry read_feeder(const Case& c, const BeltMachine& m) {
  FeederGeometry f;
  f.back_x = c.real("feeder.back_x");
  f.end_x = c.real("feeder.end_x");
  f.z = c.real("feeder.height");
  f.width = m.width;
  f.wall_height = c.real("feeder.wall_height");
  f.angle = c.real("feeder.angle");
  f.frequency = c.real("feeder.frequency");
  f.amplitude = c.real("feeder.amplitude");
  f.corners = c.has("feeder.corner_amplitudes");
  if (f.corners) {
    const auto a = c.reals("feeder.corner_amplitudes");
    f.corner_amplitudes = {a[0], a[1], a[2], a[3]};
  }
  f.material = c.string("feeder.material");
  f.container_x0 = c.real("container.back_x");
  f.container_x1 = c.real("container.front_x");
  f.height = c.real("container.height");
  f.gap = c.real("container.gap");
  f.lift_speed = c.real("container.lift_speed");
  f.lift_start = c.real("container.lift_start");
  f.lift_end = f.lift_speed > 0 ? f.lift_start + c.real("container.lift_height") / f.lift_speed
                                : f.lift_start;
  f.container_material = c.string("container.material");
  if (f.end_x <= f.back_x) c.fail("feeder.end_x", "must be after feeder.back_x");
  if (f.end_x < m.slide_top_x() || f.end_x > m.slide_end_x)
    c.fail("feeder.end_x", "must put the discharge edge over the slide (x in [" +
                               std::to_string(m.slide_top_x()) + ", " +
                               std::to_string(m.slide_end_x) + "] m)");
  if (f.z <= m.slide_surface(f.end_x))
    c.fail("feeder.height", "puts the plate below the slide at its discharge edge");
  if (f.container_x0 < f.back_x || f.container_x1 > f.end_x || f.container_x1 <= f.container_x0)
    c.fail("container.back_x",
           "and container.front_x must lie on the plate (feeder.back_x to feeder.end_x), in order");
  for (const char* k : {"feeder.material", "container.material"})
    if (!c.has("materials." + c.string(k) + ".density"))
      c.fail(k, "names no [materials." + c.string(k) + "] table");
  return f;
}

FeedInlet batch_inlet(const Case& c, const FeederGeometry& f) {
  FeedInlet in;
  const double hw = 0.5 * f.width - 0.002;
  in.lo = Vec3(f.container_x0 + 0.001, -hw, f.z + f.gap);
  in.hi = Vec3(f.container_x1 - 0.001, hw, f.z + f.gap + f.height);
  in.rate = 1e-3 * c.real("container.batch_mass");  // the whole batch is due at t = 1 s
  in.t_start = 0.0;
  in.t_end = 1.0;
  in.attempts = 2000;
  return in;
}

}  // namespace sortflow::belt_sorter
