#include "coupling/coupling_keys.h"

namespace sortflow::coupling {

void declare_coupling_keys(CaseSchema& s, bool two_d_keys) {
  s.add("coupling.drag_law").string().choices(drag_laws().names()).def_str("dallavalle").doc("drag law");
  s.add("coupling.drag_multiplier").real().positive().def(1.0).doc("C_d");
  s.add("coupling.beta").real().range(0, 10).def(1.8).doc("dallavalle porosity exponent");
  s.add("coupling.porosity_floor").real().range(0.05, 0.95).def(0.3).doc("lowest porosity");
  if (two_d_keys)
    s.add("coupling.sphere_equivalent").boolean().def_bool(false).doc(
        "2D: convert the disk solid fraction to the sphere one");
}

CouplingSettings coupling_settings(const Case& c, const Vec3& gravity, bool two_d_keys) {
  CouplingSettings cs;
  cs.drag_law = c.string("coupling.drag_law");
  cs.drag.multiplier = c.real("coupling.drag_multiplier");
  cs.drag.beta = c.real("coupling.beta");
  cs.porosity_floor = c.real("coupling.porosity_floor");
  if (two_d_keys) cs.sphere_equivalent = c.boolean("coupling.sphere_equivalent");
  cs.gravity = gravity;
  return cs;
}

}  // namespace sortflow::coupling
