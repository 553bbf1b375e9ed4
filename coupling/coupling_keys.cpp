#include "coupling/coupling_keys.h"

#include <cstdio>
#include <optional>

#include "contact_nscd/grain_scene.h"
#include "core/input_error.h"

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

namespace sortflow::coupling {

namespace {

const char* kDefaultLaw = "dallavalle";

std::string copy_key(std::size_t i, const std::string& k) { return "one_way.copies." + std::to_string(i) + "." + k; }

/// The schedule of copy i: the on/off lists as intervals.
std::vector<Interval> copy_schedule(const Case& c, std::size_t i) {
  const std::vector<double> on = c.has(copy_key(i, "on")) ? c.reals(copy_key(i, "on")) : std::vector<double>{};
  const std::vector<double> off = c.has(copy_key(i, "off")) ? c.reals(copy_key(i, "off")) : std::vector<double>{};
  if (on.size() != off.size())
    c.fail(copy_key(i, "off"), "must have one value per on time (" + std::to_string(on.size()) + ")");
  std::vector<Interval> s;
  for (std::size_t k = 0; k < on.size(); ++k) {
    if (!(on[k] <= off[k])) c.fail(copy_key(i, "off"), "each off must be at least its on");
    s.push_back({on[k], off[k]});
  }
  return s;
}

void add_case_copy(const Case& c, std::size_t i, int dim, OneWayField& f) {
  if (!c.has(copy_key(i, "origin")))
    c.fail("one_way.copies." + std::to_string(i), "needs an origin (the nozzle exit centre or the offset, m)");
  const Vec3 origin = nscd::vec3(c.reals(copy_key(i, "origin")));
  std::vector<Interval> schedule = copy_schedule(c, i);
  if (!c.has(copy_key(i, "axis"))) {
    if (f.jet_frame() && f.jet_frame()->axisymmetric)
      c.fail(copy_key(i, "origin"), "is a translation copy of an axisymmetric (x-r) jet field: give its axis");
    if (f.mesh().dim() != dim)
      c.fail(copy_key(i, "origin"), "is a translation copy of a " + std::to_string(f.mesh().dim()) +
                                        "D field for " + std::to_string(dim) + "D grains");
    f.add_copy(origin, std::move(schedule));
    return;
  }
  const Vec3 axis = nscd::vec3(c.reals(copy_key(i, "axis")));
  if (!f.jet_frame()) c.fail(copy_key(i, "axis"), "needs a jet field (a file with a /jet frame, jet_field.h5)");
  if (dim != 3) c.fail(copy_key(i, "axis"), "jet copies need 3D grains");
  if (!(axis.norm() > 0.0)) c.fail(copy_key(i, "axis"), "must not be zero");
  if (i > 0 && !c.has(copy_key(0, "axis")))
    c.fail(copy_key(i, "axis"), "copies are all jets (with axis) or all translations");
  f.add_copy(origin, axis, std::move(schedule));
}

}  // namespace

void declare_one_way_keys(CaseSchema& s) {
  s.add("one_way.field").string().doc(
      "HDF5 air field the grains feel but do not change (jet_field.h5 of a fluid run with a [jet]); absent: none");
  s.add("one_way.step").integer().doc("its output step (default -1: the last)");
  s.add("one_way.drag_law").string().choices(drag_laws().names()).doc("drag law (default dallavalle)");
  s.add("one_way.drag_multiplier").real().positive().doc("C_d (default 1)");
  s.add("one_way.beta").real().range(0, 10).doc("dallavalle porosity exponent (default 1.8)");
  s.add("one_way.density").real().positive().unit("kg/m^3").doc("air density (default: the field's, else 1.225)");
  s.add("one_way.viscosity").real().positive().unit("Pa s").doc("air viscosity (default: the field's, else 1.79e-5)");
  s.add("one_way.buoyancy").boolean().doc("add -rho V g (default true)");
  // origin is required, checked when read (a required key would create an empty [one_way.copies])
  s.add("one_way.copies.*.origin").reals().lengths({2, 3}).unit("m").doc(
      "a jet copy's nozzle exit centre (with axis), else a translation offset (required)");
  s.add("one_way.copies.*.axis").reals().lengths({2, 3}).doc("a jet copy's direction (needs the field's /jet frame)");
  s.add("one_way.copies.*.on").reals().unit("s").doc("the copy's on times (with off; none: always on)");
  s.add("one_way.copies.*.off").reals().unit("s").doc("the copy's off times, one per on time");
}

std::optional<OneWayField> one_way_field_from_case(const Case& c, int dim) {
  if (!c.has("one_way.field")) return std::nullopt;
  const int step = c.has("one_way.step") ? static_cast<int>(c.integer("one_way.step")) : -1;
  std::optional<OneWayField> f;
  try {
    f.emplace(OneWayField::load(c.file_path("one_way.field"), step));
  } catch (const InputError& e) {
    c.fail("one_way.field", e.what());
  }
  for (std::size_t i = 0; i < c.size("one_way.copies"); ++i) add_case_copy(c, i, dim, *f);
  if (c.size("one_way.copies") == 0 && f->mesh().dim() != dim)
    c.fail("one_way.field", "is a " + std::to_string(f->mesh().dim()) + "D field for " + std::to_string(dim) +
                                "D grains: place it with [[one_way.copies]] origin and axis");
  return f;
}

std::unique_ptr<OneWayRun> one_way_from_case(const Case& c, nscd::GrainSystem& grains, const Vec3& gravity) {
  std::optional<OneWayField> f = one_way_field_from_case(c, grains.dim());
  if (!f) return nullptr;
  const std::optional<JetFrame>& frame = f->jet_frame();
  OneWaySettings s;
  s.drag_law = c.has("one_way.drag_law") ? c.string("one_way.drag_law") : kDefaultLaw;
  if (c.has("one_way.drag_multiplier")) s.drag.multiplier = c.real("one_way.drag_multiplier");
  if (c.has("one_way.beta")) s.drag.beta = c.real("one_way.beta");
  if (frame) {
    s.density = frame->density;
    s.viscosity = frame->viscosity;
  }
  if (c.has("one_way.density")) s.density = c.real("one_way.density");
  if (c.has("one_way.viscosity")) s.viscosity = c.real("one_way.viscosity");
  if (c.has("one_way.buoyancy")) s.buoyancy = c.boolean("one_way.buoyancy");
  s.gravity = gravity;
  return std::make_unique<OneWayRun>(std::move(*f), grains, std::move(s));
}

std::string describe(const OneWayRun& run, const Case& c) {
  const std::optional<JetFrame>& frame = run.field.jet_frame();
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "one-way air field %s: %s%zu nodes, %d cop%s, air rho %.5g kg/m^3 mu %.4g Pa s, drag %s",
                c.string("one_way.field").c_str(),
                frame ? (frame->axisymmetric ? "axisymmetric jet, " : "3D jet, ") : "", run.field.mesh().n_nodes(),
                run.field.n_copies(), run.field.n_copies() == 1 ? "y" : "ies", run.coupling.drag().settings().density,
                run.coupling.drag().settings().viscosity,
                c.has("one_way.drag_law") ? c.string("one_way.drag_law").c_str() : kDefaultLaw);
  return buf;
}

}  // namespace sortflow::coupling
